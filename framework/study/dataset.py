"""Study Dataset: the results of the variants as one xarray Dataset on a ``variant`` dimension, and back.

The coordinates are the varied keys, dots replaced by ``_`` (``method.name`` ->
``method_name``); :func:`unstack` gives method x solver x resolution.
"""

from __future__ import annotations

import json
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

from framework.config import ConfigError
from framework.study.config import StudyConfig, Variant, coord_name, format_value

FIELDS = ("density", "velocity", "pressure")
PROFILE_FIELDS = ("density", "velocity", "pressure", "internal_energy")
NORMS = ("L1", "L2", "Linf")
NONE = "none"  # coordinate value of a key that does not apply to a variant (strings)

_METRICS = {
    "wall_time": ("s", "wall time of the measured run (setup + steps), compilation excluded"),
    "startup_time": ("s", "setup and first step of the measured run (loops already compiled)"),
    "loop_time": ("s", "time of the steps after the first, without start-up and compilation (median over "
                  "the repeats): the cost axis"),
    "loop_time_min": ("s", "shortest loop_time of the repeats"),
    "loop_time_max": ("s", "longest loop_time of the repeats"),
    "repeats": ("1", "measured runs of the variant (timings are medians over them, metrics the first run's)"),
    "compile_time": ("s", "one-step warm-up that compiled or loaded the numba loops; 0 when an "
                     "earlier variant in the same process had already done so"),
    "total_time": ("s", "compile_time + wall_time"),
    "task_time": ("s", "the variant's whole task: warm-up, every repeat and the reductions"),
    "steps": ("1", "time steps taken"),
    "final_time": ("code time", "simulated time reached"),
    "t_end": ("code time", "requested end time"),
    "particle_steps_per_second": ("1/s", "particle updates per second of loop_time"),
    "numba_threads": ("1", "numba threads the run used"),
    "jit_compiles": ("1", "numba compilations during the measured run (0: cost free of compilation)"),
    "jit_compiles_warmup": ("1", "numba compilations during the warm-up (0: loaded from the disk cache)"),
    "mass_drift": ("1", "relative change of total mass"),
    "energy_drift": ("1", "relative change of total energy"),
    "momentum_drift": ("code mass velocity", "largest change of a total momentum component"),
    "shock_lo": ("code length", "lower end of the shock window"),
    "shock_hi": ("code length", "upper end of the shock window"),
}
_INT_METRICS = ("steps", "numba_threads", "jit_compiles", "jit_compiles_warmup", "repeats")
#: the Pareto front stored in the Dataset (variable ``pareto``): this error against this cost
PARETO_ERROR, PARETO_COST = "L1_density_weighted", "loop_time"


def error_names() -> list[str]:
    """Names of every error variable: ``{L1,L2,Linf}_{field}[_shock][_weighted]``."""
    return [f"{n}_{f}{region}{w}" for region in ("", "_shock") for w in ("", "_weighted")
            for n in NORMS for f in FIELDS]


def _error_attrs(name: str) -> dict:
    norm, field = name.split("_")[:2]
    where = "in the shock window" if "_shock" in name else "over the whole domain"
    how = "volume-weighted (m/rho) mean" if name.endswith("_weighted") else "per-particle mean"
    what = {"L1": f"{how} of |error|", "L2": f"root of the {how} of error^2", "Linf": "max |error|"}[norm]
    units = {"density": "code mass / code length^d", "velocity": "code velocity", "pressure": "code pressure"}[field]
    return {"units": units, "long_name": f"{norm} error of {field} against the exact solution {where}: {what}"}


def pareto_front(cost: np.ndarray, error: np.ndarray) -> np.ndarray:
    """Indices of the points that no other point beats in both cost and error, by cost."""
    ok = np.flatnonzero(np.isfinite(cost) & np.isfinite(error) & (cost > 0) & (error > 0))
    order = ok[np.lexsort((error[ok], cost[ok]))]
    front, best = [], np.inf
    for i in order:
        if error[i] < best:
            front.append(i)
            best = error[i]
    return np.array(front, int)


def pareto_mask(cost, error, status) -> np.ndarray:
    """Per variant: on the Pareto front of ``error`` against ``cost`` among the completed ones."""
    completed = np.asarray(status).astype(str) == "completed"
    mask = np.zeros(completed.size, bool)
    mask[pareto_front(np.where(completed, np.asarray(cost, float), np.nan), np.asarray(error, float))] = True
    return mask


def assemble(study: StudyConfig, variants: list[Variant], results: list[dict], executor: str = "in-process",
             wall_time: float = float("nan"), interrupted: bool = False, message: str = "",
             serial_time: float = float("nan"), resumed: int = 0):
    """Results of :func:`run_variant` (in variant order) -> the study Dataset.

    ``serial_time`` is the sum of the task times of the variants run by this call of
    :func:`compare` (``resumed`` others came from disk): ``speedup = serial_time / wall_time``.
    """
    import xarray as xr  # noqa: PLC0415

    from framework.output import _netcdf_attrs  # noqa: PLC0415

    finals = [r["final"] for r in results]
    completed = np.array([r["status"] == "completed" for r in results])
    dimension = variants[0].config.instantiate("problem").dimension if variants else 1
    coords = _variant_coords(study, variants)
    data = {**_run_vars(variants, results), **_metric_vars(results, completed)}
    n_fluid = np.array([len(f["density"]) if f else 0 for f in finals], np.int64)
    data["n_fluid"] = ("variant", n_fluid, {"units": "1", "long_name": "fluid particles in the final state"})
    data["pareto"] = ("variant", pareto_mask(data[PARETO_COST][1], data[PARETO_ERROR][1], data["status"][1]),
                      {"long_name": f"on the Pareto front of {PARETO_ERROR} against {PARETO_COST}: no completed "
                       "variant is both cheaper and more accurate", "error": PARETO_ERROR, "cost": PARETO_COST})
    if study.study.grid > 0:
        grid = _grid(finals, completed, study.study.grid)
        coords["x"] = ("x", grid, {"units": "code length", "long_name": "common grid of the profiles"})
        data.update(_profile_vars(variants, finals, grid))
        if study.study.snapshots:
            data.update(_snapshot_vars([r["snapshots"] or [] for r in results], grid))
    if study.study.particles:
        data.update(_particle_vars(finals, int(n_fluid.max()) if variants else 0, dimension))
        coords["axis"] = ("axis", list("xyz"[:dimension]), {"long_name": "Cartesian axis"})
    attrs = _study_attrs(study, results, executor, wall_time, interrupted, dimension)
    attrs.update(message=message, serial_time=serial_time, n_resumed=resumed,
                 speedup=serial_time / wall_time if wall_time > 0 else float("nan"))
    return xr.Dataset(data, coords=coords, attrs=_netcdf_attrs(attrs))


def _variant_coords(study: StudyConfig, variants: list[Variant]) -> dict[str, Any]:
    """``variant``, one coordinate per varied key, and the variant labels."""
    coords: dict[str, Any] = {"variant": ("variant", np.arange(len(variants)), {"long_name": "variant number"})}
    for key in study.varied():
        coords[coord_name(key)] = ("variant", _coord_values([v.values[key] for v in variants]),
                                   {"long_name": f"config key {key}", "key": key})
    coords["label"] = ("variant", np.array([v.label for v in variants], dtype=object),
                       {"long_name": "varied keys of the variant"})
    return coords


def _run_vars(variants: list[Variant], results: list[dict]) -> dict[str, Any]:
    """Status, message, resolved config and worker of each variant."""
    def strings(values):
        return np.array(values, dtype=object)

    return {
        "status": ("variant", strings([r["status"] for r in results]),
                   {"long_name": "completed | failed | interrupted"}),
        "message": ("variant", strings([r["message"] or "" for r in results]),
                    {"long_name": "why a variant did not complete"}),
        "config": ("variant", strings([v.config.to_json() for v in variants]),
                   {"long_name": "resolved RunConfig of the variant (JSON)"}),
        "worker": ("variant", strings([r.get("worker", "") for r in results]),
                   {"long_name": "host:pid of the process that ran the variant"}),
    }


def _metric_vars(results: list[dict], completed: np.ndarray) -> dict[str, Any]:
    """Cost and conservation metrics, then the errors (NaN where a variant did not complete)."""
    data: dict[str, Any] = {}
    for name, (units, long_name) in _METRICS.items():
        values = [r["metrics"].get(name, np.nan) for r in results]
        if name in _INT_METRICS:
            arr = np.array([int(x) if x is not None and np.isfinite(x) else -1 for x in values], np.int64)
        else:
            arr = np.array([float(x) if x is not None else np.nan for x in values], float)
        data[name] = ("variant", arr, {"units": units, "long_name": long_name})
    for name in error_names():
        arr = np.array([float(r["metrics"].get(name, np.nan)) for r in results], float)
        arr[~completed] = np.nan  # the error of a blown-up state is not a comparable number
        data[name] = ("variant", arr, _error_attrs(name))
    return data


def _profile_vars(variants: list[Variant], finals: list, grid: np.ndarray) -> dict[str, Any]:
    """Final profiles on the common grid, and the exact solution at each variant's final time."""
    data: dict[str, Any] = {}
    for field in PROFILE_FIELDS:
        arr = np.full((len(finals), grid.size), np.nan)
        for i, f in enumerate(finals):
            if f is not None and len(f["density"]):
                arr[i] = _profile(f, field, grid)
        data[field] = (("variant", "x"), arr, _profile_attrs(field, "final"))
    for field in FIELDS:
        arr = np.full((len(finals), grid.size), np.nan)
        for i, (v, f) in enumerate(zip(variants, finals)):
            if f is not None:
                exact = v.config.instantiate("problem").exact(f["time"], grid.reshape(-1, 1))
                if exact is not None:
                    arr[i] = exact[field]
        data[f"exact_{field}"] = (("variant", "x"), arr, {**_profile_attrs(field, "exact"),
                                  "long_name": f"exact {field} at the variant's final time"})
    return data


def _snapshot_vars(snaps: list[list[dict]], grid: np.ndarray) -> dict[str, Any]:
    """Snapshot times and profiles, NaN-padded to the variant with the most snapshots."""
    n_s = max((len(s) for s in snaps), default=0)
    times = np.full((len(snaps), n_s), np.nan)
    for i, s in enumerate(snaps):
        times[i, :len(s)] = [x["time"] for x in s]
    data: dict[str, Any] = {"snapshot_time": (("variant", "snapshot"), times,
                                              {"units": "code time", "long_name": "time of the snapshot"})}
    for field in PROFILE_FIELDS:
        arr = np.full((len(snaps), n_s, grid.size), np.nan)
        for i, s in enumerate(snaps):
            for j, snap in enumerate(s):
                if len(snap["density"]):
                    arr[i, j] = _profile(snap, field, grid)
        data[f"snapshot_{field}"] = (("variant", "snapshot", "x"), arr, _profile_attrs(field, "snapshot"))
    return data


def _particle_vars(finals: list, n_p: int, dimension: int) -> dict[str, Any]:
    """Final fluid particles of each variant, NaN-padded to ``n_p``."""
    from framework.particles import FIELDS as PFIELDS  # noqa: PLC0415

    data: dict[str, Any] = {}
    for name in ("position", "velocity", "density", "pressure", "internal_energy", "smoothing_length"):
        vector = name in ("position", "velocity")
        arr = np.full((len(finals), n_p, dimension) if vector else (len(finals), n_p), np.nan)
        for i, f in enumerate(finals):
            if f is not None:
                arr[i, :len(f[name])] = f[name]
        dims = ("variant", "particle", "axis") if vector else ("variant", "particle")
        data[f"particle_{name}"] = (dims, arr, {"units": PFIELDS[name][2], "long_name":
                                    f"final {PFIELDS[name][3]} of the fluid particles, sorted by id, NaN-padded"})
    return data


def _study_attrs(study: StudyConfig, results: list[dict], executor: str, wall_time: float, interrupted: bool,
                 dimension: int) -> dict[str, Any]:
    """The study's name, config, varied keys, counts, executor and package versions."""
    from framework.output import package_versions  # noqa: PLC0415

    names = [coord_name(k) for k in study.varied()]
    attrs = {
        "title": f"gsph study: {study.study.name}", "study": study.study.name,
        "description": study.study.description, "study_config": study.model_dump_json(),
        "varied": json.dumps(names), "varied_keys": json.dumps(dict(zip(names, study.varied()))),
        "n_variants": len(results), "n_completed": sum(r["status"] == "completed" for r in results),
        "n_failed": sum(r["status"] == "failed" for r in results),
        "status": "interrupted" if interrupted else "completed", "executor": executor, "wall_time": wall_time,
        "created": datetime.now(UTC).isoformat(),
        "profiles": ("final fields linearly interpolated in x onto the common grid `x` (1D; in multi-D "
                     "bin means along x, empty bins interpolated), NaN outside each variant's particles"),
        "dimension": dimension,
    }
    attrs.update({f"version_{k}": v for k, v in package_versions().items()})
    return attrs


def _coord_values(values: list) -> np.ndarray:
    """One dtype per coordinate; a key that does not apply is ``"none"`` (strings) or NaN."""
    present = [v for v in values if v is not None]
    if all(isinstance(v, bool) for v in present) or any(isinstance(v, (list, dict)) for v in present):
        return np.array([NONE if v is None else format_value(v) for v in values], dtype=object)
    if all(isinstance(v, str) for v in present):
        return np.array([NONE if v is None else v for v in values], dtype=object)
    if all(isinstance(v, int) for v in present) and len(present) == len(values):
        return np.array(values, np.int64)
    if all(isinstance(v, (int, float)) for v in present):
        return np.array([np.nan if v is None else float(v) for v in values], float)
    return np.array([NONE if v is None else format_value(v) for v in values], dtype=object)


def _grid(finals, completed, points: int) -> np.ndarray:
    chosen = [f for f, ok in zip(finals, completed) if ok and f is not None and len(f["density"])]
    chosen = chosen or [f for f in finals if f is not None and len(f["density"])]
    if not chosen:
        return np.linspace(0.0, 1.0, points)
    lo = min(float(np.min(f["position"][:, 0])) for f in chosen)
    hi = max(float(np.max(f["position"][:, 0])) for f in chosen)
    if not (np.isfinite(lo) and np.isfinite(hi)) or hi <= lo:
        lo, hi = (lo - 0.5, lo + 0.5) if np.isfinite(lo) else (0.0, 1.0)
    return np.linspace(lo, hi, points)


def _profile(snap: dict, field: str, grid: np.ndarray) -> np.ndarray:
    x = snap["position"][:, 0]
    values = snap["velocity"][:, 0] if field == "velocity" else snap[field]
    ok = np.isfinite(x) & np.isfinite(values)
    x, values = x[ok], values[ok]
    if x.size == 0:
        return np.full(grid.size, np.nan)
    if snap["position"].shape[1] == 1:
        order = np.argsort(x, kind="stable")
        return np.interp(grid, x[order], values[order], left=np.nan, right=np.nan)
    edges = np.concatenate([[grid[0] - 0.5 * (grid[1] - grid[0])], 0.5 * (grid[1:] + grid[:-1]),
                            [grid[-1] + 0.5 * (grid[-1] - grid[-2])]])
    total, _ = np.histogram(x, bins=edges, weights=values)
    count, _ = np.histogram(x, bins=edges)
    full = count > 0
    if not full.any():
        return np.full(grid.size, np.nan)
    means = total[full] / count[full]
    # a bin finer than the local spacing is empty: interpolate it from its neighbours
    return np.interp(grid, grid[full], means, left=np.nan, right=np.nan)


def _profile_attrs(field: str, which: str) -> dict:
    from framework.particles import FIELDS as PFIELDS  # noqa: PLC0415

    name = "velocity" if field == "velocity" else field
    units = PFIELDS[name][2]
    label = PFIELDS[name][3] + (" along x" if field == "velocity" else "")
    return {"units": units, "long_name": f"{which} {label} on the common grid"}


# -- reading a study back ---------------------------------------------------------------------
def varied(ds) -> list[str]:
    """Coordinate names of the varied keys of a study Dataset."""
    return json.loads(ds.attrs.get("varied", "[]"))


def unstack(ds, dims: list[str] | None = None):
    """``variant`` -> one dimension per varied key (method x solver x resolution ...).

    Missing combinations (excluded, collapsed) are NaN; ``"none"`` marks a key that
    does not apply (e.g. the solver of av-sph).
    """
    dims = dims or varied(ds)
    return ds.set_index(variant=dims).unstack("variant")


def load(path: str | Path):
    """Open a study netCDF file (loaded into memory) and check that it is one."""
    import xarray as xr  # noqa: PLC0415

    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"study output not found: {path}")
    try:
        with xr.open_dataset(path, engine="netcdf4") as ds:
            ds = ds.load()
    except (OSError, ValueError) as exc:
        raise ConfigError(f"cannot read {path} as netCDF: {exc}") from None
    if "variant" not in ds.dims or "status" not in ds:
        raise ConfigError(f"{path} is not a study output (no `variant` dimension): "
                          "write one with `gsph compare STUDY.toml`")
    return ds
