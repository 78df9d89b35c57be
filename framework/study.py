"""Method-comparison studies: a base run, a matrix of variants, one xarray Dataset.

A study is one TOML file validated by :class:`StudyConfig`::

    [study]
    name = "sod-methods"
    [base]                      # a whole RunConfig: [base.problem], [base.method], ...
    problem = { name = "sod", preset = "paper" }
    [matrix]                    # dotted config keys -> values; `method` means `method.name`
    method = ["av-sph", "gsph-method1"]
    riemann = ["exact", "hllc"]
    "problem.n_particles" = [200, 400]
    [[exclude]]                 # drop matrix combinations matching every key given
    method = "gsph-method1"
    riemann = "exact"
    [[include]]                 # add variants (a list value is a small matrix of its own)
    method = "gsph-method2"
    "method.axes" = "eigen"
    "problem.n_particles" = [200, 400]

Expansion (:meth:`StudyConfig.variants`): the matrix product in file order (first
key slowest), minus ``exclude`` matches, plus ``include`` entries. Keys that do not
apply to a variant are dropped (``inapplicable = "drop"``, the default): a
``riemann.*`` key for a method that uses no Riemann solver, or a ``section.param``
that the variant's component has no parameter for (``method.axes`` for ``av-sph``).
Variants that then resolve to the same RunConfig collapse into the first one. A key
that applies to no variant at all is an error (a typo, not a combination). With
``inapplicable = "error"`` nothing is dropped and such a variant is an invalid
combination. Every variant is validated as a RunConfig before anything runs.

:func:`compare` runs the variants in-process, on a local Dask cluster, or on an
existing Dask scheduler (the same :func:`run_variant` task everywhere), and
:func:`assemble` turns the results into one Dataset on a ``variant`` dimension whose
coordinates are the varied keys, dots replaced by ``_`` (``method.name`` ->
``method_name``, ``problem.n_particles`` -> ``problem_n_particles``); :func:`unstack`
gives method x solver x resolution.

Cost is measured without compilation: before the first variant of a component
combination runs in a process, a one-step warm-up run of it compiles (or loads from
the disk cache) every numba loop it uses; that time is ``compile_time``. The measured
run that follows is timed separately (``wall_time`` = ``startup_time`` +
``loop_time``), and the number of numba compilations during it is recorded
(``jit_compiles``, 0 when the warm-up did its job).
"""

from __future__ import annotations

import itertools
import json
import math
import os
import socket
import sys
import time
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, PrivateAttr, ValidationError, field_validator

from framework.config import (DEFAULTS, ConfigError, RunConfig, RunSection, apply_overrides, describe_validation_error,
                              read_toml)
from framework.components import NumbersOnly
from framework.registry import UnknownComponentError, get_component

COMPONENTS = ("problem", "method", "riemann", "kernel", "integrator")
SECTIONS = COMPONENTS + ("run",)
FIELDS = ("density", "velocity", "pressure")
PROFILE_FIELDS = ("density", "velocity", "pressure", "internal_energy")
NORMS = ("L1", "L2", "Linf")
NONE = "none"  # coordinate value of a key that does not apply to a variant (strings)

STATUS_NOT_RUN = "interrupted"


class StudyError(ConfigError):
    """A study that cannot be expanded into valid variants; the message is one line."""


# -- configuration -------------------------------------------------------------------------
class StudySection(NumbersOnly):
    """``[study]``: what the study is called and what it keeps of each variant."""

    model_config = ConfigDict(extra="forbid")

    name: str = Field("study", description="short name, written into the output")
    description: str = ""
    output: str | None = Field(None, description="netCDF path written by `gsph compare`")
    grid: int = Field(1024, ge=0, description="points of the common x grid for final profiles (0: none)")
    particles: bool = Field(True, description="keep each variant's final particles (NaN-padded)")
    snapshots: bool = Field(False, description="also keep profiles at every snapshot time")
    shock_window: Literal["auto", "none"] | tuple[float, float] = Field(
        "auto", description="x range [lo, hi] of the shock-window errors; 'auto' centres it on the "
        "exact solution's largest pressure jump; 'none': no shock-window errors")
    shock_halfwidth: float = Field(0.05, gt=0, lt=0.5,
                                   description="half-width of the auto window, as a fraction of the domain length")
    inapplicable: Literal["drop", "error"] = Field(
        "drop", description="keys that do not apply to a variant's components: drop them, or reject the variant")

    @field_validator("shock_window")
    @classmethod
    def _window(cls, v):
        if isinstance(v, tuple) and not v[0] < v[1]:
            raise ValueError(f"shock_window must be [lo, hi] with lo < hi, got {list(v)}")
        return v


class StudyConfig(BaseModel):
    """A base run, a matrix over dotted config keys, and exclude/include rules."""

    model_config = ConfigDict(extra="forbid")

    study: StudySection = Field(default_factory=StudySection)
    base: dict
    matrix: dict[str, list] = Field(default_factory=dict)
    exclude: list[dict[str, Any]] = Field(default_factory=list)
    include: list[dict[str, Any]] = Field(default_factory=list)
    _variants: list | None = PrivateAttr(None)

    @field_validator("base", mode="before")
    @classmethod
    def _base(cls, v):
        if not isinstance(v, dict):
            raise ValueError("[base] must be a table holding a run configuration")
        return v

    @field_validator("matrix", mode="before")
    @classmethod
    def _matrix(cls, v):
        if not isinstance(v, dict):
            raise ValueError("[matrix] must be a table of dotted keys -> lists of values")
        flat = _flatten(v, where="matrix")
        for key, values in flat.items():
            if not isinstance(values, list) or not values:
                raise ValueError(f"matrix key {key!r} needs a non-empty list of values, got {values!r}")
            seen = [json.dumps(x, sort_keys=True) for x in values]
            if len(set(seen)) != len(seen):
                raise ValueError(f"matrix key {key!r} lists a value twice: {values!r}")
        return flat

    @field_validator("exclude", "include", mode="before")
    @classmethod
    def _rules(cls, v, info):
        if isinstance(v, dict):
            v = [v]
        if not isinstance(v, list) or not all(isinstance(x, dict) for x in v):
            raise ValueError(f"{info.field_name} must be a list of tables ([[{info.field_name}]])")
        out = []
        for i, entry in enumerate(v):
            flat = _flatten(entry, where=f"{info.field_name}[{i}]")
            if not flat:
                raise ValueError(f"{info.field_name}[{i}] is empty")
            for key, value in flat.items():
                if isinstance(value, list) and not value:
                    raise ValueError(f"{info.field_name}[{i}] key {key!r} has an empty list")
            out.append(flat)
        return out

    # -- loading ---------------------------------------------------------------------------
    @classmethod
    def load(cls, source: "StudyConfig | dict | str | Path", overrides: list[str] | None = None) -> "StudyConfig":
        """Validate a StudyConfig, dict or TOML path (plus ``key=value`` overrides) and expand it.

        ``matrix.<dotted key>=[...]`` replaces one matrix entry; other overrides are
        dotted paths into the file (``base.run.cfl=0.2``, ``study.grid=256``).
        Raises :class:`ConfigError`/:class:`StudyError` (one line) for bad input.
        """
        if isinstance(source, StudyConfig):
            if not overrides:
                source.variants()
                return source
            data = source.model_dump(mode="json")
        elif isinstance(source, dict):
            data = json.loads(json.dumps(source))
        else:
            data = read_toml(source)
        for item in overrides or []:
            key, sep, raw = item.partition("=")
            if key.strip().startswith("matrix.") and sep:
                one = {}
                apply_overrides(one, [f"v={raw}"])
                value = one["v"]
                matrix = data.setdefault("matrix", {})
                if not isinstance(matrix, dict):
                    raise ConfigError("override of a matrix key: [matrix] is not a table")
                try:
                    flat = _flatten(matrix, where="matrix")
                    flat[_canonical(key.strip().removeprefix("matrix."))] = value if isinstance(value, list) else [value]
                except ValueError as exc:
                    raise StudyError(f"invalid study: override {item!r}: {exc}") from None
                data["matrix"] = flat
            else:
                apply_overrides(data, [item])
        try:
            study = cls.model_validate(data)
        except ValidationError as exc:
            raise StudyError(describe_validation_error(exc).replace("invalid config", "invalid study", 1)) from None
        study.variants()
        return study

    # -- expansion -------------------------------------------------------------------------
    def variants(self) -> list["Variant"]:
        """Every variant, validated; raises :class:`StudyError` naming an invalid one."""
        if self._variants is None:
            self._variants = _expand(self)
        return self._variants

    def varied(self) -> list[str]:
        """The dotted keys that vary (matrix keys, then include keys), in file order."""
        keys = list(self.matrix)
        for entry in self.include:
            keys += [k for k in entry if k not in keys]
        return keys


@dataclass
class Variant:
    """One run of a study: its position, the values of the varied keys, its config."""

    index: int
    values: dict[str, Any]      # dotted key -> value in the resolved config, or None if not applicable
    config: RunConfig
    label: str

    def payload(self, study: StudyConfig) -> dict:
        """What :func:`run_variant` needs; plain data, so it travels to any Dask worker."""
        return {"index": self.index, "label": self.label, "config": self.config.resolved(),
                "shock_window": _json(study.study.shock_window),
                "shock_halfwidth": study.study.shock_halfwidth,
                "snapshots": study.study.snapshots}


def _json(value):
    return list(value) if isinstance(value, tuple) else value


def _canonical(key: str) -> str:
    """``method`` -> ``method.name``; other keys must be ``section.param[.sub...]``."""
    key = key.strip()
    parts = key.split(".")
    if parts[0] not in SECTIONS:
        raise ConfigError(f"key {key!r} must start with one of {', '.join(SECTIONS)}")
    if len(parts) == 1:
        if key == "run":
            raise ConfigError("key 'run' needs a parameter, e.g. run.cfl")
        return f"{key}.name"
    if any(not p for p in parts):
        raise ConfigError(f"key {key!r} has an empty part")
    return key


def _flatten(table: dict, where: str) -> dict[str, Any]:
    """Nested tables -> dotted keys (a leaf is any non-table value)."""
    out: dict[str, Any] = {}

    def walk(node, prefix):
        for key, value in node.items():
            dotted = f"{prefix}.{key}" if prefix else str(key)
            if isinstance(value, dict) and len(dotted.split(".")) < 2:
                walk(value, dotted)
                continue
            try:
                canon = _canonical(dotted)
            except ConfigError as exc:
                raise ValueError(f"{where}: {exc}") from None
            if canon in out:
                raise ValueError(f"{where}: key {canon!r} is given twice")
            out[canon] = value

    walk(table, "")
    return out


def _product(table: dict[str, Any]) -> list[dict[str, Any]]:
    """Cartesian product over the list-valued keys of ``table`` (scalars are fixed)."""
    keys = list(table)
    pools = [table[k] if isinstance(table[k], list) else [table[k]] for k in keys]
    return [dict(zip(keys, combo)) for combo in itertools.product(*pools)]


def _matches(assignment: dict[str, Any], rule: dict[str, Any]) -> bool:
    for key, want in rule.items():
        have = assignment.get(key)
        allowed = want if isinstance(want, list) else [want]
        if have not in allowed:
            return False
    return True


def _set(data: dict, dotted: str, value) -> None:
    node = data
    parts = dotted.split(".")
    for part in parts[:-1]:
        child = node.get(part)
        if child is None:
            child = node[part] = {}
        elif isinstance(child, str):  # `method = "av-sph"` shorthand
            child = node[part] = {"name": child}
        node = child
    node[parts[-1]] = json.loads(json.dumps(value))


def _get(data: dict, dotted: str):
    node = data
    for part in dotted.split("."):
        if not isinstance(node, dict) or part not in node:
            return None
        node = node[part]
    return node


def _section_name(data: dict, section: str) -> str | None:
    value = data.get(section)
    if isinstance(value, str):
        return value
    if isinstance(value, dict):
        return value.get("name")
    return None


def _uses_riemann(data: dict) -> bool:
    name = _section_name(data, "method") or DEFAULTS["method"]
    try:
        return "riemann" in get_component("method", name).requires
    except UnknownComponentError:
        return True


def _applies(data: dict, key: str) -> bool:
    """Does the dotted ``key`` mean something for the components named in ``data``?"""
    section, param = key.split(".")[0], key.split(".")[1]
    if section == "riemann" and not _uses_riemann(data):
        return False
    if section == "run" or param == "name":
        return True
    name = _section_name(data, section)
    if name is None:
        name = _default_name(section)
    try:
        cls = get_component(section, name)
    except UnknownComponentError:
        return True  # reported by RunConfig validation
    return param in cls.Params.model_fields


def _default_name(section: str) -> str | None:
    return DEFAULTS.get(section)


def _study_names(study: "StudyConfig") -> dict[str, set[str]]:
    """Per section: the component names that the study uses there."""
    names = {s: {_section_name(study.base, s) or _default_name(s)} - {None} for s in COMPONENTS}
    for table in [study.matrix, *study.include]:
        for key, values in table.items():
            section, param = key.split(".")[:2]
            if section in COMPONENTS and param == "name":
                names[section] |= {v for v in (values if isinstance(values, list) else [values])
                                   if isinstance(v, str)}
    return names


def _known_params(study: "StudyConfig") -> dict[str, set[str]]:
    """Per section: the parameters of every component that the study names there."""
    known: dict[str, set[str]] = {}
    for section, found in _study_names(study).items():
        known[section] = set()
        for name in found:
            try:
                known[section] |= set(get_component(section, name).Params.model_fields)
            except UnknownComponentError:
                pass
    return known


def _drop_inapplicable(data: dict, known: dict[str, set[str]]) -> None:
    """Remove [riemann] where the method uses none, and parameters that belong to another
    component of the same section in this study (a parameter no component has is kept,
    so that validation reports it as the typo it is)."""
    if not _uses_riemann(data):
        data.pop("riemann", None)
    for section in COMPONENTS:
        table = data.get(section)
        if not isinstance(table, dict):
            continue
        for param in [p for p in table if p != "name"]:
            if param in known[section] and not _applies(data, f"{section}.{param}"):
                del table[param]


def _label(values: dict[str, Any]) -> str:
    parts = [f"{_short(k)}={_fmt(v)}" for k, v in values.items() if v is not None]
    return ", ".join(parts) or "base"


def _fmt(value) -> str:
    return value if isinstance(value, str) else json.dumps(value)


def coord_name(key: str) -> str:
    """Coordinate name of a dotted key: dots become ``_`` (``method.name`` -> ``method_name``),
    so every coordinate is a Python identifier usable in ``.sel(method_name=...)``."""
    return key.replace(".", "_")


def _short(key: str) -> str:
    return key.removesuffix(".name")


def _expand(study: StudyConfig) -> list[Variant]:
    drop = study.study.inapplicable == "drop"
    keys = study.varied()
    for key in keys:
        if key.split(".")[0] == "run" and key.split(".")[1] not in RunSection.model_fields:
            valid = ", ".join(RunSection.model_fields)
            raise StudyError(f"invalid study: {key!r} is not a [run] setting; valid: {valid}")
    for i, rule in enumerate(study.exclude):
        unknown = [k for k in rule if k not in study.matrix]
        if unknown:
            raise StudyError(f"invalid study: exclude[{i}] key {unknown[0]!r} is not a matrix key "
                             f"({', '.join(study.matrix) or 'the matrix is empty'})")
    assignments = [a for a in _product(study.matrix) if not any(_matches(a, r) for r in study.exclude)]
    for entry in study.include:
        assignments += _product(entry)
    if not assignments:
        raise StudyError("invalid study: the matrix and include rules leave no variant to run")
    names = [coord_name(k) for k in keys]
    if len(set(names)) != len(names):
        dup = next(n for n in names if names.count(n) > 1)
        raise StudyError(f"invalid study: two varied keys share the coordinate name {dup!r}")

    known = _known_params(study)
    applied: dict[str, bool] = {k: False for k in keys}
    built: list[tuple[dict, RunConfig, dict]] = []
    invalid: list[str] = []
    for assignment in assignments:
        data = json.loads(json.dumps(study.base))
        for key, value in assignment.items():
            _set(data, key, value)
        if drop:
            _drop_inapplicable(data, known)
        for key in assignment:
            applied[key] |= _applies(data, key)
        try:
            cfg = RunConfig.model_validate(data)
        except ValidationError as exc:
            what = describe_validation_error(exc).removeprefix("invalid config: ").removeprefix("config: ")
            invalid.append(f"{_label(assignment)}: {what}")
            continue
        except (ConfigError, ValueError, UnknownComponentError) as exc:
            invalid.append(f"{_label(assignment)}: {exc}")
            continue
        built.append((assignment, cfg, data))
    # a key no variant could use because no component of the study has that parameter is a
    # typo; one that exists elsewhere (or riemann.* with no Riemann method left) just drops
    unused = [k for k, ok in applied.items() if not ok and k.split(".")[0] in COMPONENTS
              and k.split(".")[1] != "name" and k.split(".")[1] not in known[k.split(".")[0]]]
    if unused and drop:
        key = unused[0]
        section = key.split(".")[0]
        raise StudyError(f"invalid study: key {key!r} applies to no variant: no {section} in this study "
                         f"has a parameter {key.split('.')[1]!r} ({_params_hint(study, section)})")
    if invalid:
        more = f" (+{len(invalid) - 1} more)" if len(invalid) > 1 else ""
        raise StudyError(f"invalid study: {len(invalid)} of {len(assignments)} variants are invalid "
                         f"combinations; first: {invalid[0]}{more}")

    variants: list[Variant] = []
    seen: set[str] = set()
    for assignment, cfg, _ in built:
        key = cfg.to_json()
        if key in seen:
            continue
        seen.add(key)
        resolved = cfg.resolved()
        values = {}
        for k in keys:
            present = _applies(resolved, k) and (k.split(".")[0] != "riemann" or resolved.get("riemann"))
            values[k] = _get(resolved, k) if present else None
        variants.append(Variant(len(variants), values, cfg, _label(values)))
    return variants


def _params_hint(study: StudyConfig, section: str) -> str:
    if section == "riemann":
        return "or no method of the study uses a Riemann solver"
    names = sorted(_study_names(study)[section])
    hints = []
    for name in names:
        try:
            params = [p for p in get_component(section, name).Params.model_fields]
        except UnknownComponentError:
            continue
        hints.append(f"{name}: {', '.join(params) or 'no parameters'}")
    return "; ".join(hints) or "no such component"


# -- running one variant (the task every executor runs) ---------------------------------------
_WARMED: set[str] = set()


def _warm_key(cfg: dict) -> str:
    """What selects compiled code: the components and their parameters, not sizes or times."""
    parts = {k: cfg.get(k) for k in ("method", "riemann", "kernel", "integrator")}
    parts["problem"] = cfg["problem"]["name"]
    parts["fixed_dt"] = cfg["run"].get("dt") is not None
    return json.dumps(parts, sort_keys=True)


class _CompileCounter:
    """Counts numba compilations (not cache loads) while installed."""

    def __init__(self):
        from numba.core import event  # noqa: PLC0415

        class Listener(event.Listener):
            def on_start(inner, ev):  # noqa: N805
                self.count += 1

            def on_end(inner, ev):  # noqa: N805
                pass

        self.count = 0
        self._cm = event.install_listener("numba:compile", Listener())

    def __enter__(self):
        self._cm.__enter__()
        return self

    def __exit__(self, *exc):
        return self._cm.__exit__(*exc)


def _warm_up(cfg: dict) -> tuple[float, int]:
    """Run one step of ``cfg`` so every loop it needs is compiled or loaded; (seconds, compiles)."""
    from framework.scheduler import Simulation  # noqa: PLC0415

    warm = json.loads(json.dumps(cfg))
    warm["run"].update(max_steps=1, snapshots=1, progress=False, output=None)
    t0 = time.perf_counter()
    with _CompileCounter() as counter:
        try:
            ds = Simulation(warm).run(progress=False)
            if ds.attrs.get("status") == "interrupted":
                raise KeyboardInterrupt
        except KeyboardInterrupt:
            raise
        except Exception:  # noqa: BLE001 - the measured run reports the failure
            pass
    return time.perf_counter() - t0, counter.count


def run_variant(payload: dict) -> dict:
    """Run one variant and reduce it to metrics and final particle states (plain data).

    Never raises for a failing run: the status and message are part of the result.
    Importable by reference, so Dask workers run exactly this function.
    """
    index, cfg = payload["index"], payload["config"]
    result: dict[str, Any] = {"index": index, "status": "failed", "message": "", "metrics": {},
                              "final": None, "snapshots": None, "worker": f"{socket.gethostname()}:{os.getpid()}"}
    try:
        key = _warm_key(cfg)
        compile_time, warm_compiles = 0.0, 0
        if key not in _WARMED:
            compile_time, warm_compiles = _warm_up(cfg)
            _WARMED.add(key)
        from framework.scheduler import Simulation  # noqa: PLC0415

        sim = Simulation(cfg)
        with _CompileCounter() as counter:
            ds = sim.run(progress=False)
        result.update(status=ds.attrs["status"], message=ds.attrs["message"])
        m = result["metrics"]
        for name in ("wall_time", "startup_time", "loop_time", "steps", "final_time", "numba_threads",
                     "particle_steps_per_second", "mass_drift", "energy_drift", "momentum_drift"):
            m[name] = ds.attrs.get(name, np.nan)
        m.update(compile_time=compile_time, jit_compiles_warmup=warm_compiles, jit_compiles=counter.count,
                 total_time=compile_time + m["wall_time"], t_end=float(sim.t_end))
        for norm in NORMS:
            for field in FIELDS:
                for suffix in ("", "_weighted"):
                    m[f"{norm}_{field}{suffix}"] = ds.attrs.get(f"{norm}_{field}{suffix}", np.nan)
        if ds.sizes.get("time", 0):  # a run that failed before its first snapshot has none
            problem = sim.problem
            window = _shock_window(problem, float(ds["time"].values[-1]), payload)
            if window is not None:
                from framework.metrics import run_errors  # noqa: PLC0415

                m["shock_lo"], m["shock_hi"] = window
                for name, value in run_errors(ds, problem, window=window).items():
                    weighted = name.endswith("_weighted")
                    m[name.removesuffix("_weighted") + ("_shock_weighted" if weighted else "_shock")] = value
            keep = ~ds["boundary"].values.astype(bool)
            result["final"] = _particles(ds.isel(time=-1), keep)
            if payload.get("snapshots"):
                result["snapshots"] = [_particles(ds.isel(time=i), keep) for i in range(ds.sizes["time"])]
        if result["status"] == "interrupted":
            result["message"] = result["message"] or "interrupted"
    except KeyboardInterrupt:
        result.update(status="interrupted", message="interrupted")
    except Exception as exc:  # noqa: BLE001 - a broken variant must not abort the study
        result.update(status="failed", message=f"{type(exc).__name__}: {exc}")
    return result


def _particles(snap, keep) -> dict:
    out = {"time": float(snap["time"]), "position": snap["position"].values[keep],
           "velocity": snap["velocity"].values[keep]}
    for name in ("density", "pressure", "internal_energy", "smoothing_length"):
        out[name] = snap[name].values[keep]
    finite = np.isfinite(out["density"])
    return {k: (v[finite] if isinstance(v, np.ndarray) else v) for k, v in out.items()}


def _extent(problem) -> tuple[float, float]:
    """The problem's x range: its ``domain`` parameter, else the initial fluid particles'
    extent (so that the window does not move with resolution where a domain is given)."""
    domain = getattr(problem.params, "domain", None)
    if isinstance(domain, (tuple, list)) and len(domain) == 2 and all(isinstance(v, (int, float)) for v in domain):
        return float(domain[0]), float(domain[1])
    init = problem.initial_particles()
    x = init.position[~init.fixed, 0]
    return float(np.min(x)), float(np.max(x))


def _shock_window(problem, t: float, payload: dict):
    """The window of the shock-front errors: given, or around the largest exact pressure jump."""
    window = payload.get("shock_window")
    if window is None or window == "none":
        return None
    if window != "auto":
        return (float(window[0]), float(window[1]))
    if t <= 0:
        return None
    lo, hi = _extent(problem)
    fine = np.linspace(lo, hi, 8193)
    exact = problem.exact(t, fine.reshape(-1, 1))
    if exact is None:
        return None
    jump = np.abs(np.diff(np.asarray(exact["pressure"], float)))
    if not np.any(jump > 0):
        return None
    k = int(np.argmax(jump))
    centre = 0.5 * (fine[k] + fine[k + 1])
    half = payload["shock_halfwidth"] * (hi - lo)
    return (centre - half, centre + half)


# -- executors --------------------------------------------------------------------------------
def compare(study, workers: int | None = None, scheduler: str | None = None, progress: bool | None = None,
            overrides: list[str] | None = None):
    """Run every variant of ``study`` (StudyConfig, dict or TOML path) -> one xarray.Dataset.

    ``workers=N`` runs the variants on a local Dask cluster of N single-threaded worker
    processes on loopback; ``scheduler="tcp://host:port"`` submits them to an existing
    Dask scheduler; neither runs them in this process. Failed variants are kept with
    their status and message. Ctrl-C stops the study: what ran is returned, the rest
    has status ``interrupted``.
    """
    study = StudyConfig.load(study, overrides)
    variants = study.variants()
    if workers is not None and scheduler is not None:
        raise ValueError("give workers (a local cluster) or scheduler (an existing one), not both")
    if workers is not None and (not isinstance(workers, int) or workers < 1):
        raise ValueError(f"workers must be a positive integer, got {workers!r}")
    t0 = time.perf_counter()
    results: dict[int, dict] = {}
    bar = _variant_bar(len(variants), study.study.name, progress)
    interrupted = False
    try:
        if workers is None and scheduler is None:
            executor = "in-process"
            interrupted = _run_in_process(study, variants, results, bar)
        else:
            executor, interrupted = _run_dask(study, variants, results, bar, workers, scheduler)
    finally:
        if bar is not None:
            bar.close()
    for v in variants:
        if v.index not in results:
            results[v.index] = {"index": v.index, "status": STATUS_NOT_RUN, "message": "study interrupted before "
                                "this variant finished", "metrics": {}, "final": None, "snapshots": None, "worker": ""}
    return assemble(study, variants, [results[v.index] for v in variants], executor=executor,
                    wall_time=time.perf_counter() - t0, interrupted=interrupted)


def _variant_bar(total: int, name: str, enabled: bool | None):
    if enabled is None:
        enabled = sys.stderr.isatty()
    if not enabled:
        return None
    from tqdm import tqdm  # noqa: PLC0415

    return tqdm(total=total, desc=name, unit="variant", dynamic_ncols=True)


def _tick(bar, result: dict, label: str) -> None:
    if bar is not None:
        bar.set_postfix_str(f"{result['status']}: {label}"[:60], refresh=False)
        bar.update(1)


def _run_in_process(study, variants, results, bar) -> bool:
    try:
        for v in variants:
            result = run_variant(v.payload(study))
            if result["status"] == "interrupted":
                return True
            results[v.index] = result
            _tick(bar, result, v.label)
    except KeyboardInterrupt:
        return True
    return False


def _run_dask(study, variants, results, bar, workers, scheduler) -> tuple[str, bool]:
    try:
        from distributed import Client, LocalCluster, as_completed  # noqa: PLC0415
    except ImportError:
        raise ConfigError("running on Dask needs dask[distributed]: pip install 'gsph[dist]'") from None
    import logging  # noqa: PLC0415

    cluster = None
    if scheduler is None:
        env = {k: v for k, v in os.environ.items() if k.startswith(("GSPH_", "NUMBA_"))}
        # N single-threaded worker processes share the cores: cap each one's numba pool
        env.setdefault("NUMBA_NUM_THREADS", str(max(1, (os.cpu_count() or 1) // workers)))
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                               dashboard_address=None, silence_logs=logging.ERROR, env=env)
        client = Client(cluster)
        executor = f"dask LocalCluster ({workers} worker processes on loopback)"
    else:
        try:
            client = Client(scheduler, timeout="20s")
        except (OSError, TimeoutError) as exc:
            raise ConfigError(f"cannot connect to the Dask scheduler {scheduler!r}: {exc}") from None
        executor = f"dask scheduler {scheduler}"
    futures = {}
    try:
        for v in variants:
            fut = client.submit(run_variant, v.payload(study), pure=False,
                                key=f"gsph-variant-{v.index}-{os.getpid()}-{time.time_ns()}")
            futures[fut] = v
        for fut in as_completed(list(futures)):
            v = futures[fut]
            try:
                result = fut.result()
            except Exception as exc:  # noqa: BLE001 - e.g. a worker that died running it
                result = {"index": v.index, "status": "failed", "message": f"{type(exc).__name__}: {exc}",
                          "metrics": {}, "final": None, "snapshots": None, "worker": ""}
            results[v.index] = result
            _tick(bar, result, v.label)
        return executor, False
    except KeyboardInterrupt:
        for fut in futures:
            fut.cancel()
        return executor, True
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


# -- the Dataset ------------------------------------------------------------------------------
_METRICS = {
    "wall_time": ("s", "wall time of the measured run (setup + steps), compilation excluded"),
    "startup_time": ("s", "setup and first step of the measured run (loops already compiled)"),
    "loop_time": ("s", "time of the steps after the first"),
    "compile_time": ("s", "one-step warm-up that compiled or loaded the numba loops; 0 when an "
                     "earlier variant in the same process had already done so"),
    "total_time": ("s", "compile_time + wall_time"),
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
_INT_METRICS = ("steps", "numba_threads", "jit_compiles", "jit_compiles_warmup")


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


def assemble(study: StudyConfig, variants: list[Variant], results: list[dict], executor: str = "in-process",
             wall_time: float = float("nan"), interrupted: bool = False):
    """Results of :func:`run_variant` (in variant order) -> the study Dataset."""
    import xarray as xr  # noqa: PLC0415

    from framework.output import _netcdf_attrs, package_versions  # noqa: PLC0415

    n = len(variants)
    keys = study.varied()
    coords: dict[str, Any] = {"variant": ("variant", np.arange(n), {"long_name": "variant number"})}
    for key in keys:
        coords[coord_name(key)] = ("variant", _coord_values([v.values[key] for v in variants]),
                                   {"long_name": f"config key {key}", "key": key})
    coords["label"] = ("variant", np.array([v.label for v in variants], dtype=object),
                       {"long_name": "varied keys of the variant"})
    data: dict[str, Any] = {
        "status": ("variant", np.array([r["status"] for r in results], dtype=object),
                   {"long_name": "completed | failed | interrupted"}),
        "message": ("variant", np.array([r["message"] or "" for r in results], dtype=object),
                    {"long_name": "why a variant did not complete"}),
        "config": ("variant", np.array([v.config.to_json() for v in variants], dtype=object),
                   {"long_name": "resolved RunConfig of the variant (JSON)"}),
        "worker": ("variant", np.array([r.get("worker", "") for r in results], dtype=object),
                   {"long_name": "host:pid of the process that ran the variant"}),
    }
    for name, (units, long_name) in _METRICS.items():
        values = [r["metrics"].get(name, np.nan) for r in results]
        if name in _INT_METRICS:
            arr = np.array([int(x) if x is not None and np.isfinite(x) else -1 for x in values], np.int64)
        else:
            arr = np.array([float(x) if x is not None else np.nan for x in values], float)
        data[name] = ("variant", arr, {"units": units, "long_name": long_name})
    completed = np.array([r["status"] == "completed" for r in results])
    for name in error_names():
        arr = np.array([float(r["metrics"].get(name, np.nan)) for r in results], float)
        arr[~completed] = np.nan  # the error of a blown-up state is not a comparable number
        data[name] = ("variant", arr, _error_attrs(name))
    finals = [r["final"] for r in results]
    n_fluid = np.array([len(f["density"]) if f else 0 for f in finals], np.int64)
    data["n_fluid"] = ("variant", n_fluid, {"units": "1", "long_name": "fluid particles in the final state"})

    dimension = variants[0].config.instantiate("problem").dimension if variants else 1
    if study.study.grid > 0:
        grid = _grid(finals, completed, study.study.grid)
        coords["x"] = ("x", grid, {"units": "code length", "long_name": "common grid of the profiles"})
        for field in PROFILE_FIELDS:
            arr = np.full((n, grid.size), np.nan)
            for i, f in enumerate(finals):
                if f is not None and len(f["density"]):
                    arr[i] = _profile(f, field, grid)
            data[field] = (("variant", "x"), arr, _profile_attrs(field, "final"))
        for field in FIELDS:
            arr = np.full((n, grid.size), np.nan)
            for i, (v, f) in enumerate(zip(variants, finals)):
                if f is not None:
                    exact = v.config.instantiate("problem").exact(f["time"], grid.reshape(-1, 1))
                    if exact is not None:
                        arr[i] = exact[field]
            data[f"exact_{field}"] = (("variant", "x"), arr, {**_profile_attrs(field, "exact"),
                                      "long_name": f"exact {field} at the variant's final time"})
        if study.study.snapshots:
            snaps = [r["snapshots"] or [] for r in results]
            n_s = max((len(s) for s in snaps), default=0)
            times = np.full((n, n_s), np.nan)
            for i, s in enumerate(snaps):
                times[i, :len(s)] = [x["time"] for x in s]
            data["snapshot_time"] = (("variant", "snapshot"), times, {"units": "code time",
                                     "long_name": "time of the snapshot"})
            for field in PROFILE_FIELDS:
                arr = np.full((n, n_s, grid.size), np.nan)
                for i, s in enumerate(snaps):
                    for j, snap in enumerate(s):
                        if len(snap["density"]):
                            arr[i, j] = _profile(snap, field, grid)
                data[f"snapshot_{field}"] = (("variant", "snapshot", "x"), arr, _profile_attrs(field, "snapshot"))
    if study.study.particles:
        n_p = int(n_fluid.max()) if n else 0
        from framework.particles import FIELDS as PFIELDS  # noqa: PLC0415

        for name in ("position", "velocity", "density", "pressure", "internal_energy", "smoothing_length"):
            vector = name in ("position", "velocity")
            arr = np.full((n, n_p, dimension) if vector else (n, n_p), np.nan)
            for i, f in enumerate(finals):
                if f is not None:
                    arr[i, :len(f[name])] = f[name]
            dims = ("variant", "particle", "axis") if vector else ("variant", "particle")
            data[f"particle_{name}"] = (dims, arr, {"units": PFIELDS[name][2], "long_name":
                                        f"final {PFIELDS[name][3]} of the fluid particles, sorted by id, NaN-padded"})
        coords["axis"] = ("axis", list("xyz"[:dimension]), {"long_name": "Cartesian axis"})
    attrs = {
        "title": f"gsph study: {study.study.name}", "study": study.study.name,
        "description": study.study.description, "study_config": study.model_dump_json(),
        "varied": json.dumps([coord_name(k) for k in keys]),
        "varied_keys": json.dumps({coord_name(k): k for k in keys}),
        "n_variants": n, "n_completed": int(completed.sum()),
        "n_failed": int(sum(r["status"] == "failed" for r in results)),
        "status": "interrupted" if interrupted else "completed", "executor": executor, "wall_time": wall_time,
        "created": datetime.now(timezone.utc).isoformat(),
        "profiles": ("final fields linearly interpolated in x onto the common grid `x` (1D; in multi-D "
                     "bin means along x, empty bins interpolated), NaN outside each variant's particles"),
        "dimension": dimension,
    }
    attrs.update({f"version_{k}": v for k, v in package_versions().items()})
    return xr.Dataset(data, coords=coords, attrs=_netcdf_attrs(attrs))


def _coord_values(values: list) -> np.ndarray:
    """One dtype per coordinate; a key that does not apply is ``"none"`` (strings) or NaN."""
    present = [v for v in values if v is not None]
    if all(isinstance(v, bool) for v in present) or any(isinstance(v, (list, dict)) for v in present):
        return np.array([NONE if v is None else _fmt(v) for v in values], dtype=object)
    if all(isinstance(v, str) for v in present):
        return np.array([NONE if v is None else v for v in values], dtype=object)
    if all(isinstance(v, int) for v in present) and len(present) == len(values):
        return np.array(values, np.int64)
    if all(isinstance(v, (int, float)) for v in present):
        return np.array([np.nan if v is None else float(v) for v in values], float)
    return np.array([NONE if v is None else _fmt(v) for v in values], dtype=object)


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


def _component(cfg: dict, section: str) -> str:
    table = cfg.get(section)
    return table["name"] if isinstance(table, dict) else NONE


def describe(ds, index: int) -> dict[str, Any]:
    """Method, solver and N of one variant, read from its resolved config."""
    cfg = json.loads(str(ds["config"].values[index]))
    return {"method": _component(cfg, "method"), "solver": _component(cfg, "riemann"),
            "N": cfg["problem"].get("n_particles", int(ds["n_fluid"].values[index]))}


def table(ds, norm: str = "L1", weighted: bool = True, fmt: Literal["text", "markdown"] = "text") -> str:
    """The study as a table: method, solver, N (+ other varied keys), errors, cost, status."""
    suffix = "_weighted" if weighted and norm != "Linf" else ""
    extra = [c for c in varied(ds) if c not in ("method_name", "riemann_name", "problem_n_particles")]
    header = (["method", "solver", "N"] + extra +
              [f"{norm} rho", f"{norm} v", f"{norm} p", f"{norm} rho shock", "wall s", "compile s",
               "particle-steps/s", "steps", "status"])
    rows = []
    for i in range(ds.sizes["variant"]):
        d = describe(ds, i)
        row = [d["method"], d["solver"], str(d["N"])] + [_cell(ds[c].values[i]) for c in extra]
        for name in (f"{norm}_density{suffix}", f"{norm}_velocity{suffix}", f"{norm}_pressure{suffix}",
                     f"{norm}_density_shock{suffix}"):
            row.append(_num(ds[name].values[i], "{:.3e}"))
        row += [_num(ds["wall_time"].values[i], "{:.3f}"), _num(ds["compile_time"].values[i], "{:.2f}"),
                _num(ds["particle_steps_per_second"].values[i], "{:.3g}"), str(int(ds["steps"].values[i])),
                str(ds["status"].values[i])]
        rows.append(row)
    if fmt == "markdown":
        lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
        lines += ["| " + " | ".join(r) + " |" for r in rows]
    else:
        widths = [max(len(h), *(len(r[k]) for r in rows)) if rows else len(h) for k, h in enumerate(header)]
        lines = ["  ".join(h.ljust(w) for h, w in zip(header, widths))]
        lines += ["  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in rows]
    failed = [(i, str(ds["message"].values[i])) for i in range(ds.sizes["variant"])
              if str(ds["status"].values[i]) != "completed"]
    notes = [f"variant {i} ({ds['label'].values[i]}): {msg}" for i, msg in failed]
    how = "volume-weighted" if suffix else "per-particle" if norm != "Linf" else "max"
    lines.append("")
    lines.append(f"{norm} errors ({how}) at the final time; wall s = measured run without compilation "
                 f"(compile s = one-step warm-up); executor: {ds.attrs.get('executor', '?')}")
    lines += notes
    return "\n".join(lines)


def _cell(value) -> str:
    if isinstance(value, (float, np.floating)):
        return "none" if not np.isfinite(value) else f"{value:g}"
    return str(value)


def _num(value, spec: str) -> str:
    try:
        value = float(value)
    except (TypeError, ValueError):
        return "-"
    return spec.format(value) if math.isfinite(value) else "-"
