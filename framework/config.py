"""Run configuration: one TOML file validated by :class:`RunConfig`.

Each component section (``[problem]``, ``[method]``, ``[riemann]``, ``[kernel]``,
``[integrator]``) holds ``name`` plus that component's parameters, validated by the
component's own ``Params`` model; ``[run]`` holds the time-loop settings. The resolved
config (every default filled in) is what a run stores in its output.
"""

from __future__ import annotations

import json
import tomllib
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from framework.components import NumbersOnly
from framework.registry import UnknownComponentError, get_component

#: component used when a config names none (kernel and integrator: the method's
#: ``default_kernel`` and ``default_integrator``)
DEFAULTS = {"method": "gsph-method2", "riemann": "hllc"}


class ConfigError(ValueError):
    """A config that cannot be read or validated; the message is one line."""


class RunSection(NumbersOnly):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)  # TOML has inf and nan literals

    t_end: float | None = Field(None, gt=0, description="end time (default: the problem's)")
    cfl: float = Field(0.3, gt=0, le=1, description="Courant factor a of (19), (34), (42)")
    dt: float | None = Field(None, gt=0, description="fixed time step; overrides cfl")
    snapshots: int | list[float] = Field(11, description="count (evenly spaced, 0 and t_end "
                                         "included) or explicit times")
    output: str | None = Field(None, description="netCDF path written by `gsph run`")
    overwrite: bool = Field(False, description="let `gsph run` replace an existing output (a netCDF file)")
    max_steps: int = Field(10_000_000, gt=0, description="stop with status failed beyond this")
    progress: bool | None = Field(None, description="progress bar; default: on a terminal only")
    threads: int | None = Field(None, ge=1, description="numba threads; default: 1 below "
                                "`parallel_threshold` particles (a parallel launch costs more than "
                                "it saves there), else all. Results are identical for any count")
    parallel_threshold: int = Field(5000, ge=0, description="particle count from which the default "
                                    "uses every thread")
    on_instability: Literal["stop", "floor"] = Field(
        "stop", description="stop with NumericalInstabilityError, or floor density/pressure and count")
    density_floor: float = Field(1e-12, gt=0, description="density floor of policy 'floor'")
    pressure_floor: float = Field(1e-14, gt=0, description="pressure floor of policy 'floor'")
    dt_min_fraction: float = Field(1e-6, gt=0, lt=1, description="fail when dt falls below this "
                                   "fraction of the first step")

    @field_validator("snapshots")
    @classmethod
    def _snapshots(cls, v):
        if isinstance(v, int) and v < 1:
            raise ValueError("snapshots must be >= 1 (a count) or a list of times")
        if isinstance(v, list) and (not v or any(t < 0 for t in v)):
            raise ValueError("snapshot times must be a non-empty list of times >= 0")
        return v


def _component_section(kind: str, value: Any) -> dict:
    if value is None:
        value = {}
    if isinstance(value, str):
        value = {"name": value}
    if not isinstance(value, dict):
        raise ValueError(f"[{kind}] must be a table with a `name`, got {type(value).__name__}")
    value = dict(value)
    name = value.pop("name", DEFAULTS.get(kind))
    if name is None:
        raise ValueError(f"[{kind}] needs a `name`")
    if not isinstance(name, str):
        raise ValueError(f"[{kind}] name must be a string, got {type(name).__name__} {name!r}")
    try:
        cls = get_component(kind, name)
    except UnknownComponentError as exc:
        raise ValueError(str(exc)) from None
    params = cls.Params.model_validate(value)
    return {"name": name, **params.model_dump(mode="json")}


class RunConfig(BaseModel):
    """A whole run: which components, their parameters, and the time loop."""

    model_config = ConfigDict(extra="forbid", validate_default=True)

    problem: dict
    method: dict = Field(default_factory=lambda: {"name": DEFAULTS["method"]})
    riemann: dict | None = None
    kernel: dict = Field(default_factory=dict)
    integrator: dict = Field(default_factory=dict)
    run: RunSection = Field(default_factory=RunSection)

    @field_validator("problem", "method", "riemann", "kernel", "integrator", mode="before")
    @classmethod
    def _section(cls, value, info):
        if value is None and info.field_name == "riemann":
            return None
        return _component_section(info.field_name, value)

    @model_validator(mode="before")
    @classmethod
    def _method_defaults(cls, data):
        """The Riemann section only for methods that use one; the method's default integrator."""
        if not isinstance(data, dict):
            return data
        method = data.get("method", {"name": DEFAULTS["method"]})
        if method is not None and not isinstance(method, (str, dict)):
            return data  # not a table: reported by the method validator
        name = method if isinstance(method, str) else (method or {}).get("name")
        if name is not None and not isinstance(name, str):
            return data  # reported by the method validator
        try:
            method_cls = get_component("method", name or DEFAULTS["method"])
        except UnknownComponentError:
            return data  # reported by the method validator
        uses = "riemann" in method_cls.requires
        data = dict(data)
        for kind in ("integrator", "kernel"):
            section, default = data.get(kind), getattr(method_cls, f"default_{kind}")
            if section is None:
                data[kind] = {"name": default}
            elif isinstance(section, dict) and "name" not in section:
                data[kind] = {"name": default, **section}
        if uses:  # an absent section means the default solver; `false`, 0, [] are errors
            data["riemann"] = {} if data.get("riemann") is None else data["riemann"]
        elif data.get("riemann") is not None:
            raise ValueError(f"method {name!r} uses no Riemann solver: remove the [riemann] section")
        return data

    @model_validator(mode="after")
    def _compose(self):
        problem = get_component("problem", self.problem["name"])
        d = problem.dimension
        for kind in ("method", "kernel"):
            cls = get_component(kind, getattr(self, kind)["name"])
            dims = getattr(cls, "dimensions", (1, 2, 3))
            if d not in dims:
                raise ValueError(f"{kind} {cls.name!r} supports dimensions {dims}, "
                                 f"problem {problem.name!r} is {d}D")
        self._resolve_eta(get_component("kernel", self.kernel["name"]), d)
        if self.run.t_end is None:
            self.run.t_end = float(self.instantiate("problem").default_run()["t_end"])
        if isinstance(self.run.snapshots, list) and max(self.run.snapshots) > self.run.t_end:
            raise ValueError(f"snapshot time {max(self.run.snapshots)} is after t_end = {self.run.t_end}")
        return self

    def _resolve_eta(self, kernel, dimension: int) -> None:
        """``method.eta`` unset: the kernel's recommendation for the dimension; set: within its ``eta_range``."""
        if "eta" not in self.method:
            return
        eta, (lo, hi) = self.method["eta"], kernel.eta_range
        if eta is None:
            self.method["eta"] = kernel.eta[dimension]
        elif not lo <= eta <= hi:
            raise ValueError(f"method.eta = {eta:g} is outside the eta_range [{lo:g}, {hi:g}] of "
                             f"kernel {kernel.name!r}")

    def instantiate(self, kind: str):
        section = getattr(self, kind)
        if section is None:
            return None
        params = {k: v for k, v in section.items() if k != "name"}
        cls = get_component(kind, section["name"])
        return cls(cls.Params.model_validate(params))

    def resolved(self) -> dict:
        return self.model_dump(mode="json", exclude_none=False)

    def to_json(self) -> str:
        return json.dumps(self.resolved(), sort_keys=True)

    @classmethod
    def load(cls, source: RunConfig | dict | str | Path, overrides: list[str] | None = None) -> RunConfig:
        """Validate a RunConfig, a dict, or a TOML path, then apply ``key.sub=value`` overrides.

        Raises :class:`ConfigError` for unreadable files and ``pydantic.ValidationError``
        for invalid content.
        """
        if isinstance(source, RunConfig):
            data = source.resolved() if overrides else None
            if not overrides:
                return source
        elif isinstance(source, dict):
            data = json.loads(json.dumps(source))
        else:
            data = read_toml(source)
        apply_overrides(data, overrides or [])
        return cls.model_validate(data)


def read_toml(path: str | Path) -> dict:
    path = Path(path)
    try:
        text = path.read_bytes().decode("utf-8")  # no newline translation: TOML decides about a lone CR
    except FileNotFoundError:
        raise ConfigError(f"config file not found: {path}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"cannot read config file {path}: {exc}") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path} is not valid TOML: {exc}") from None


def parse_value(raw: str):
    """An override's value: ``raw`` parsed as a TOML value, else the string itself."""
    try:
        return tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        return raw


def set_key(data: dict, dotted: str, value) -> None:
    """Set ``data[a][b]...[z] = value`` for ``dotted = "a.b...z"``.

    Missing tables (and ``None`` ones) are created, and a ``method = "av-sph"``
    shorthand becomes ``{"name": "av-sph"}``; a part that holds another value raises
    :class:`ConfigError`.
    """
    parts = dotted.split(".")
    node = data
    for part in parts[:-1]:
        child = node.get(part)
        if child is None:
            child = node[part] = {}
        elif isinstance(child, str):
            child = node[part] = {"name": child}
        if not isinstance(child, dict):
            raise ConfigError(f"{part!r} is not a section")
        node = child
    node[parts[-1]] = value


def apply_overrides(data: dict, overrides: list[str]) -> None:
    """Apply ``section.key=value`` strings (value parsed as TOML, else a string)."""
    for item in overrides:
        key, sep, raw = item.partition("=")
        if not sep or not key.strip():
            raise ConfigError(f"override {item!r} must look like section.key=value")
        try:
            set_key(data, key.strip(), parse_value(raw))
        except ConfigError as exc:
            raise ConfigError(f"override {item!r}: {exc}") from None


def describe_validation_error(exc: ValidationError) -> str:
    """One line naming the first offending field (and how many more there are)."""
    errors = exc.errors()
    first = errors[0]
    loc = ".".join(str(p) for p in first["loc"]) or "config"
    msg = first["msg"].removeprefix("Value error, ")
    if first["type"] == "extra_forbidden":
        msg = "unknown key"
    elif first["type"] == "missing":
        msg = "missing required field"
    more = f" (+{len(errors) - 1} more)" if len(errors) > 1 else ""
    got = first.get("input")
    shown = "" if first["type"] in ("missing",) or isinstance(got, dict) else f" (got {got!r})"
    return f"invalid config: {loc}: {msg}{shown}{more}"
