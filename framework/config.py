"""Run configuration: one TOML file validated by :class:`RunConfig`.

Each component section (``[problem]``, ``[method]``, ``[riemann]``, ``[kernel]``,
``[integrator]``) holds ``name`` plus that component's parameters, validated by the
component's own ``Params`` model; ``[run]`` holds the time-loop settings. The resolved
config (every default filled in) is what a run stores in its output.
"""

from __future__ import annotations

import difflib
import json
import tomllib
import typing
import warnings
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from framework.components import NumbersOnly
from framework.registry import UnknownComponentError, get_component

#: component used when a config names none (kernel and integrator: the method's
#: ``default_kernel`` and ``default_integrator``)
DEFAULTS = {"method": "gsph-method2", "riemann": "hllc"}
COMPONENTS = ("problem", "method", "riemann", "kernel", "integrator")
#: invalid fields listed by :func:`describe_validation_error` before "(+N more)"
MAX_LISTED = 8


class ConfigError(ValueError):
    """A config that cannot be read or validated; the message is one line."""


class ConfigWarning(UserWarning):
    """A config was adjusted, e.g. parameters dropped when an override switched a component."""


class RunSection(NumbersOnly):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)  # TOML has inf and nan literals

    t_end: float | None = Field(None, gt=0, description="end time (default: the problem's)")
    cfl: float = Field(0.3, gt=0, le=1, description="Courant factor a of (19), (34), (42)")
    dt: float | None = Field(None, gt=0, description="fixed time step; overrides cfl")
    snapshots: int | list[float] = Field(11, description="count (evenly spaced, 0 and t_end "
                                         "included) or explicit times, strictly increasing in "
                                         "[0, t_end]; the state at t_end is always stored")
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
        if isinstance(v, list) and any(b <= a for a, b in zip(v, v[1:])):
            raise ValueError("snapshot times must be strictly increasing")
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
    try:
        params = cls.Params.model_validate(value)
    except ValidationError as exc:  # name the valid keys of this component for the unknown ones
        errors = [{k: v for k, v in e.items() if k not in ("msg", "url")} for e in exc.errors()]
        for e in errors:
            if e["type"] == "extra_forbidden":
                e["ctx"] = {"valid": _keys_at(cls.Params, e["loc"][:-1])}
        raise ValidationError.from_exception_data(exc.title, errors) from None
    return {"name": name, **params.model_dump(mode="json")}


def _problem_class(data: dict):
    """The problem class a raw config names, or None (its errors are the problem validator's)."""
    section = data.get("problem")
    name = section if isinstance(section, str) else (section or {}).get("name") if isinstance(section, dict) else None
    try:
        return get_component("problem", name) if isinstance(name, str) else None
    except UnknownComponentError:
        return None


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
        """The Riemann section only for methods that use one; the default integrator and kernel:
        the problem's (``Problem.default_kernel``) or else the method's."""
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
            section, default = data.get(kind), getattr(_problem_class(data), f"default_{kind}", None)
            default = default or getattr(method_cls, f"default_{kind}")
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
        problem = self.instantiate("problem")
        d = problem.dimension  # of the instance: a problem may take it as a parameter
        for kind in ("method", "kernel"):
            cls = get_component(kind, getattr(self, kind)["name"])
            dims = getattr(cls, "dimensions", (1, 2, 3))
            if d not in dims:
                raise ValueError(f"{kind} {cls.name!r} supports dimensions {dims}, "
                                 f"problem {problem.name!r} is {d}D")
        kernel = get_component("kernel", self.kernel["name"])
        if kernel.support > problem.max_kernel_support:
            raise ValueError(f"kernel {kernel.name!r} has a support of {kernel.support:g} h; problem "
                             f"{problem.name!r} is sized for at most {problem.max_kernel_support:g} h")
        self._resolve_eta(kernel, d)
        self.method.update({key: value for key, value in problem.method_defaults.items()
                            if key in self.method and self.method[key] is None})
        self.method.update(get_component("method", self.method["name"]).dimension_defaults(d, self.method))
        if self.run.t_end is None:
            self.run.t_end = float(problem.default_run()["t_end"])
        if isinstance(self.run.snapshots, list) and self.run.snapshots[-1] > self.run.t_end:
            raise ValueError(f"run.snapshots: time {self.run.snapshots[-1]:g} is after run.t_end = "
                             f"{self.run.t_end:g}")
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
        before = {kind: section_name(data, kind) for kind in COMPONENTS}
        apply_overrides(data, overrides or [])
        _drop_switched(data, before)
        return cls.model_validate(data)


def _drop_switched(data: dict, before: dict[str, str | None]) -> None:
    """An override that switched a component drops the parameters of the one it replaced
    (with a :class:`ConfigWarning` naming them); a parameter neither has is kept, so that
    validation reports it."""
    switched = {kind: name for kind, name in before.items()
                if name is not None and section_name(data, kind) != name}
    if not switched:
        return
    known = {kind: _params(kind, name) | _params(kind, section_name(data, kind)) for kind, name in switched.items()}
    dropped = drop_inapplicable(data, known, riemann="method" in switched)
    if dropped:
        change = ", ".join(f"{kind} {name!r} -> {section_name(data, kind)!r}" for kind, name in switched.items())
        warnings.warn(f"{change}: dropped {', '.join(dropped)} (not taken by the new component)",
                      ConfigWarning, stacklevel=3)


def _params(kind: str, name) -> set[str]:
    if not isinstance(name, str):  # reported by validation
        return set()
    try:
        return set(get_component(kind, name).Params.model_fields)
    except UnknownComponentError:  # reported by validation
        return set()


# -- which keys apply to the components a config names (shared with studies) -------------------
def section_name(data: dict, section: str) -> str | None:
    """The component a raw config names for ``section`` (a table's ``name`` or a string),
    else the default of :data:`DEFAULTS`, else None."""
    value = data.get(section)
    if isinstance(value, str):
        return value
    if isinstance(value, dict) and value.get("name") is not None:
        return value["name"]
    return DEFAULTS.get(section)


def uses_riemann(data: dict) -> bool:
    """Whether the method named in a raw config takes a Riemann solver."""
    name = section_name(data, "method")
    try:
        return "riemann" in get_component("method", name).requires
    except UnknownComponentError:
        return True


def applies(data: dict, key: str) -> bool:
    """Does the dotted ``key`` mean something for the components named in ``data``?"""
    section, param = key.split(".")[0], key.split(".")[1]
    if section == "riemann" and not uses_riemann(data):
        return False
    if section == "run" or param == "name":
        return True
    try:
        cls = get_component(section, section_name(data, section))
    except UnknownComponentError:
        return True  # reported by RunConfig validation
    return param in cls.Params.model_fields


def drop_inapplicable(data: dict, known: dict[str, set[str]], riemann: bool = True) -> list[str]:
    """Remove from a raw config (``riemann``: the [riemann] section where the method uses
    none, and) the parameters that belong to another component of their section, one
    listed in ``known[section]``; a parameter no known component has is kept, so that
    validation reports it as the typo it is. Returns the dotted keys removed."""
    dropped = []
    if riemann and not uses_riemann(data) and data.get("riemann") is not None:
        data.pop("riemann")
        dropped.append("riemann")
    for section in COMPONENTS:
        table = data.get(section)
        if not isinstance(table, dict):
            continue
        for param in [p for p in table if p != "name"]:
            if param in known.get(section, ()) and not applies(data, f"{section}.{param}"):
                del table[param]
                dropped.append(f"{section}.{param}")
    return dropped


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


def did_you_mean(word: str, valid) -> str:
    """", did you mean 'x'?" naming the names of ``valid`` closest to ``word`` (difflib), else ""."""
    close = difflib.get_close_matches(str(word), [str(v) for v in valid], n=3, cutoff=0.6)
    return f", did you mean {' or '.join(repr(c) for c in close)}?" if close else ""


def _keys_at(model: type[BaseModel], path) -> list[str]:
    """The field names of the (nested) model reached from ``model`` along ``path``; [] where
    the path leaves the pydantic models (a component section is a plain dict)."""
    for part in path:
        info = model.model_fields.get(part) if isinstance(part, str) else None
        if info is None:
            return []
        annotation = info.annotation
        subs = [a for a in (typing.get_args(annotation) or (annotation,))
                if isinstance(a, type) and issubclass(a, BaseModel)]
        if not subs:
            return []
        model = subs[0]
    return list(model.model_fields)


def _describe(error: dict, model: type[BaseModel]) -> str:
    loc = ".".join(str(p) for p in error["loc"])
    kind, got = error["type"], error.get("input")
    if kind == "extra_forbidden":
        valid = (error.get("ctx") or {}).get("valid") or _keys_at(model, error["loc"][:-1])
        msg = "unknown key" + (did_you_mean(error["loc"][-1], valid) or (f" (valid: {', '.join(valid)})"
                                                                          if valid else ""))
    elif kind == "missing":
        msg = "missing required field"
    else:
        msg = error["msg"].removeprefix("Value error, ")
    shown = "" if kind == "missing" or isinstance(got, dict) else f" (got {got!r})"
    return f"{loc}: {msg}{shown}" if loc else msg


def describe_validation_error(exc: ValidationError, model: type[BaseModel] = RunConfig) -> str:
    """One line naming every offending field (up to :data:`MAX_LISTED`, then how many more);
    an unknown key comes with the closest valid names of ``model`` or of its component."""
    errors = exc.errors()
    listed = "; ".join(_describe(e, model) for e in errors[:MAX_LISTED])
    more = f" (+{len(errors) - MAX_LISTED} more)" if len(errors) > MAX_LISTED else ""
    return f"invalid config: {listed}{more}"
