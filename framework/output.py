"""Run output as an xarray Dataset (schema: docs/user-guide.md, Output) and its netCDF4 files.

In memory a run is the dense (time, particle) view: a particle absent from a snapshot is
NaN there. On disk a run whose particle set changes is stored as a CF contiguous ragged
array (:func:`to_ragged`: the ``record`` dimension holds each snapshot's live particles,
``row_size`` counts them per snapshot, ``particle_id`` names them); a fixed set keeps the
dense layout. Both are zlib-compressed in whole-snapshot chunks; :func:`open_run` reads
either (and files written before the ragged layout) back as the dense view, and
:func:`snapshot` one snapshot's live particles. Writing the files (ownership, replace
rules, appends) is :mod:`framework.writer`'s job.
"""

from __future__ import annotations

import functools
import json
import os
from importlib import metadata
from pathlib import Path

import numpy as np
import xarray as xr

from framework.particles import FIELDS

AXES = ("x", "y", "z")
#: HDF5 (>= 1.10, read at every open) locks files: a reader of a running run's file
#: (xarray, ncview) holds a shared lock and the next append failed, which stopped the
#: run. Appends here do not lock, unless the user set the variable; a locked file is
#: then retried (framework.writer.APPEND_WAIT).
os.environ.setdefault("HDF5_USE_FILE_LOCKING", "FALSE")
#: output variable -> ParticleSet field (the diagnostic ``total_energy`` is the sum m U)
SNAPSHOT_FIELDS = {"position": "position", "velocity": "velocity", "density": "density",
                   "pressure": "pressure", "internal_energy": "internal_energy",
                   "specific_total_energy": "total_energy", "smoothing_length": "smoothing_length"}
DIAGNOSTICS = {
    "step_time": ("code time", "simulated time after the step"),
    "dt": ("code time", "time step"),
    "total_mass": ("code mass", "total mass of the particles"),
    "total_energy": ("code mass velocity^2", "total energy sum m U"),
    "total_momentum": ("code mass velocity", "total momentum sum m v"),
    "n_active": ("1", "number of particles in the domain"),
    "n_floored": ("1", "particles whose density or pressure was raised to the floor"),
}


def package_versions() -> dict[str, str]:
    """Versions of gsph and its dependencies (read from the package metadata once per process)."""
    return dict(_package_versions())


@functools.cache
def _package_versions() -> dict[str, str]:
    out = {}
    for dist in ("gsph", "numpy", "numba", "scipy", "pluggy", "pydantic", "xarray", "netCDF4"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = "not installed"
    return out


def build_dataset(dimension: int, snapshots: list[dict], diagnostics: dict[str, list],
                  extra: dict | None = None, attrs: dict | None = None) -> xr.Dataset:
    """Assemble snapshots (dicts of arrays keyed by field, with ``ids`` and ``time``).

    The ``particle`` dimension runs over every id up to the largest seen; a particle
    absent from a snapshot (not yet injected, or removed) is NaN there.
    """
    # ids are allocated contiguously, so the particle dimension is simply 0..max id
    max_id = max((int(s["ids"].max()) for s in snapshots if s["ids"].size), default=-1)
    all_ids = np.arange(max_id + 1)
    n_t, n_p = len(snapshots), all_ids.size
    axes = list(AXES[:dimension])
    data_vars = {}
    mass = np.full(n_p, np.nan)
    boundary = np.zeros(n_p, np.int8)
    for name, field in SNAPSHOT_FIELDS.items():
        kind, _, units, long_name = FIELDS[field]
        shape = (n_t, n_p, dimension) if kind == "vector" else (n_t, n_p)
        arr = np.full(shape, np.nan)
        for t, snap in enumerate(snapshots):
            arr[t, snap["ids"]] = snap[field]
        dims = ("time", "particle", "axis") if kind == "vector" else ("time", "particle")
        data_vars[name] = (dims, arr, {"units": units, "long_name": long_name})
    for snap in snapshots:
        mass[snap["ids"]] = snap["mass"]
        boundary[snap["ids"]] = snap["fixed"]
    data_vars["mass"] = ("particle", mass, {"units": FIELDS["mass"][2], "long_name": "particle mass"})
    data_vars["boundary"] = ("particle", boundary, {"units": "1", "long_name": "1 for boundary particles "
                                                    "that keep their state, else 0"})
    for name, values in diagnostics.items():
        units, long_name = DIAGNOSTICS[name]
        arr = np.asarray(values, float)
        dims = ("step", "axis") if name == "total_momentum" else ("step",)
        data_vars[name] = (dims, arr.reshape(len(values), dimension) if name == "total_momentum" else arr,
                           {"units": units, "long_name": long_name})
    for name in (snapshots[0].get("extra", {}) if snapshots else {}):
        dims, _, var_attrs = snapshots[0]["extra"][name]
        per = [np.asarray(s["extra"][name][1]) for s in snapshots]
        if dims and dims[0] == "particle":
            arr = np.full((n_t, n_p) + per[0].shape[1:], np.nan)
            for t, (snap, values) in enumerate(zip(snapshots, per)):
                arr[t, snap["ids"]] = values
        else:
            arr = np.stack(per)
        data_vars[name] = (("time",) + tuple(dims), arr, var_attrs)
    data_vars["snapshot_step"] = ("time", np.array([s["step"] for s in snapshots], np.int64),
                                  {"units": "1", "long_name": "number of steps taken at the snapshot"})
    for name, (dims, arr, var_attrs) in (extra or {}).items():
        data_vars[name] = (dims, arr, var_attrs)
    n_steps = len(diagnostics.get("dt", []))
    coords = {
        "time": ("time", np.array([s["time"] for s in snapshots], float),
                 {"units": "code time", "long_name": "snapshot time"}),
        "particle": ("particle", all_ids.astype(np.int64), {"units": "1", "long_name": "stable particle id"}),
        "axis": ("axis", axes, {"units": "1", "long_name": "Cartesian axis"}),
        "step": ("step", np.arange(1, n_steps + 1),
                 {"units": "1", "long_name": "step number"}),
    }
    return xr.Dataset(data_vars, coords=coords, attrs=_netcdf_attrs(attrs or {}))


#: the ragged layout's record dimension, per-record particle id and per-snapshot count
RECORD, RECORD_ID, ROW_SIZE = "record", "particle_id", "row_size"


def to_ragged(ds: xr.Dataset) -> xr.Dataset:
    """The dense ``ds`` with its (time, particle, ...) variables as records of the particles
    present (finite density) in each snapshot, in time then id order (CF contiguous ragged array)."""
    present = np.isfinite(ds["density"].values)
    out = ds.drop_vars([name for name, var in ds.data_vars.items() if var.dims[:2] == ("time", "particle")])
    for name, var in ds.data_vars.items():
        if var.dims[:2] == ("time", "particle"):
            out[name] = ((RECORD,) + var.dims[2:], var.values[present], var.attrs)
    out[RECORD_ID] = (RECORD, np.nonzero(present)[1].astype(np.int64),
                      {"units": "1", "long_name": "stable particle id of the record"})
    out[ROW_SIZE] = ("time", present.sum(axis=1).astype(np.int64),
                     {"units": "1", "long_name": "particles stored at the snapshot", "sample_dimension": RECORD})
    return out


def is_ragged(ds: xr.Dataset) -> bool:
    return ROW_SIZE in ds.variables and RECORD in ds.dims


def to_dense(ds: xr.Dataset) -> xr.Dataset:
    """The (time, particle) view of a ragged ``ds`` (:func:`to_ragged` inverted, NaN where absent)."""
    if not is_ragged(ds):
        return ds
    rows = np.repeat(np.arange(ds.sizes["time"]), ds[ROW_SIZE].values)
    ids = ds[RECORD_ID].values
    out = ds.drop_vars([name for name, var in ds.variables.items() if RECORD in var.dims or name == ROW_SIZE])
    for name, var in ds.data_vars.items():
        if var.dims[:1] == (RECORD,) and name != RECORD_ID:
            arr = np.full((ds.sizes["time"], ds.sizes["particle"]) + var.shape[1:], np.nan)
            arr[rows, ids] = var.values
            out[name] = (("time", "particle") + var.dims[1:], arr, var.attrs)
    return out


def _open_stored(path: str | Path) -> xr.Dataset:
    """``path`` opened lazily, or ValueError (one line) if it is not the output of a gsph run."""
    try:
        ds = xr.open_dataset(path, engine="netcdf4")
    except (OSError, ValueError, RuntimeError) as exc:
        raise ValueError(f"{path} is not the output of a gsph run (cannot read it as netCDF: {exc})") from None
    if "config" not in ds.attrs or "time" not in ds.dims or "density" not in ds:
        ds.close()
        raise ValueError(f"{path} is not the output of a gsph run (it has no snapshots of a run's 'config')")
    return ds


def open_run(path: str | Path) -> xr.Dataset:
    """The output of one run, loaded into memory, in the (time, particle) view of the schema,
    whatever the layout of the file (ValueError, one line, if it is not the output of a gsph run)."""
    with _open_stored(path) as stored:
        return to_dense(stored.load())


def snapshot(source: xr.Dataset | str | Path, t: float | None = None) -> xr.Dataset:
    """The live particles of the snapshot nearest time ``t`` (default: the last) of a run
    (a Dataset of either layout, or a path: then only that snapshot is read): every
    per-snapshot variable on ``particle`` (the live ids, in id order), with ``mass``,
    ``boundary`` and the snapshot's ``time`` and ``snapshot_step``."""
    if not isinstance(source, xr.Dataset):
        with _open_stored(source) as stored:
            return snapshot(stored, t).load()
    times = source["time"].values
    k = len(times) - 1 if t is None else int(np.argmin(np.abs(times - float(t))))
    keep = [name for name, var in source.data_vars.items()
            if "step" not in var.dims and var.dims[:1] in (("time",), (RECORD,), ("particle",))
            and not name.startswith("failed_")]
    ds = source[keep]
    if is_ragged(source):
        start = int(source[ROW_SIZE].values[:k].sum())
        rec = ds.isel(time=k, record=slice(start, start + int(source[ROW_SIZE].values[k])))
        ids = rec[RECORD_ID].values
        per_record = rec[[n for n, v in rec.data_vars.items() if RECORD in v.dims and n != RECORD_ID]]
        out = per_record.rename({RECORD: "particle"}).assign_coords(particle=ids)
        rest = rec[[n for n, v in rec.data_vars.items() if RECORD not in v.dims and n != ROW_SIZE]]
        return xr.merge([out, rest.sel(particle=ids)], combine_attrs="override")
    snap = ds.isel(time=k)
    return snap.isel(particle=np.flatnonzero(np.isfinite(snap["density"].values)))


def exact_solution(ds: xr.Dataset, t: float | None = None, positions: np.ndarray | None = None
                   ) -> dict[str, np.ndarray] | None:
    """The exact density, velocity (along x) and pressure of a run's output, or None where
    its problem has none: the problem is rebuilt from the stored ``config`` attribute and
    evaluated at time ``t`` (default: the last snapshot) at ``positions`` (n, d) (default:
    the fluid particles of the snapshot nearest ``t``)."""
    from framework.config import RunConfig  # noqa: PLC0415

    problem = RunConfig.load(json.loads(ds.attrs["config"])).instantiate("problem")
    times = ds["time"].values
    t = float(times[-1]) if t is None else float(t)
    if positions is None:
        snap = ds.isel(time=int(np.argmin(np.abs(times - t))))
        keep = ~ds["boundary"].values.astype(bool) & np.isfinite(snap["density"].values)
        positions = snap["position"].values[keep]
    return problem.exact(t, np.asarray(positions, float).reshape(-1, problem.dimension))


def _netcdf_attrs(attrs: dict) -> dict:
    """netCDF attributes must be str or numbers: dicts become JSON, None becomes ''."""
    out = {}
    for key, value in attrs.items():
        if isinstance(value, (dict, list, tuple)):
            value = json.dumps(value, sort_keys=True)
        elif value is None:
            value = ""
        elif isinstance(value, (bool, np.bool_)):
            value = int(value)
        out[key] = value
    return out
