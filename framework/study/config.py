"""Study configuration: the study TOML model and its expansion into validated variants.

:meth:`StudyConfig.variants` takes the matrix product in file order (first key
slowest), minus ``exclude`` matches, plus ``include`` entries; keys that do not apply
to a variant's components are dropped or rejected (``inapplicable``), and variants
that resolve to the same RunConfig collapse into the first one.
"""

from __future__ import annotations

import itertools
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, PrivateAttr, ValidationError, field_validator

from framework.components import NumbersOnly
from framework.config import (
    COMPONENTS,
    ConfigError,
    RunConfig,
    RunSection,
    applies,
    apply_overrides,
    describe_validation_error,
    did_you_mean,
    drop_inapplicable,
    parse_value,
    read_toml,
    section_name,
    set_key,
)
from framework.registry import UnknownComponentError, get_component

SECTIONS = COMPONENTS + ("run",)


class StudyError(ConfigError):
    """A study that cannot be expanded into valid variants; the message is one line."""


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
    repeat: int = Field(1, ge=1, description="runs of each variant: the cost is their median loop time, "
                        "the metrics (which must agree bitwise) are the first run's")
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
    def load(cls, source: StudyConfig | dict | str | Path, overrides: list[str] | None = None) -> StudyConfig:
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
                value = parse_value(raw)
                matrix = data.setdefault("matrix", {})
                if not isinstance(matrix, dict):
                    raise ConfigError("override of a matrix key: [matrix] is not a table")
                try:
                    flat = _flatten(matrix, where="matrix")
                    flat[_canonical(key.strip().removeprefix("matrix."))] = (
                        value if isinstance(value, list) else [value])
                except ValueError as exc:
                    raise StudyError(f"invalid study: override {item!r}: {exc}") from None
                data["matrix"] = flat
            else:
                apply_overrides(data, [item])
        try:
            study = cls.model_validate(data)
        except ValidationError as exc:
            raise StudyError(describe_validation_error(exc, StudyConfig).replace("invalid config", "invalid study",
                                                                                 1)) from None
        study.variants()
        return study

    # -- expansion -------------------------------------------------------------------------
    def variants(self) -> list[Variant]:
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
                "snapshots": study.study.snapshots, "repeat": study.study.repeat}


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


def _get(data: dict, dotted: str):
    node = data
    for part in dotted.split("."):
        if not isinstance(node, dict) or part not in node:
            return None
        node = node[part]
    return node


def _study_names(study: StudyConfig) -> dict[str, set[str]]:
    """Per section: the component names that the study uses there."""
    names = {s: {section_name(study.base, s)} - {None} for s in COMPONENTS}
    for table in [study.matrix, *study.include]:
        for key, values in table.items():
            section, param = key.split(".")[:2]
            if section in COMPONENTS and param == "name":
                names[section] |= {v for v in (values if isinstance(values, list) else [values])
                                   if isinstance(v, str)}
    return names


def _known_params(study: StudyConfig) -> dict[str, set[str]]:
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


def _label(values: dict[str, Any]) -> str:
    parts = [f"{_short(k)}={format_value(v)}" for k, v in values.items() if v is not None]
    return ", ".join(parts) or "base"


def format_value(value) -> str:
    """A value in labels and string coordinates: a string as it is, anything else as JSON."""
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
    built: list[RunConfig] = []
    invalid: list[str] = []
    for assignment in assignments:
        data = json.loads(json.dumps(study.base))
        try:
            for key, value in assignment.items():
                set_key(data, key, json.loads(json.dumps(value)))
        except ConfigError as exc:
            invalid.append(f"{_label(assignment)}: key {key!r}: {exc}")
            continue
        if drop:
            drop_inapplicable(data, known)
        for key in assignment:
            applied[key] |= applies(data, key)
        try:
            cfg = RunConfig.model_validate(data)
        except ValidationError as exc:
            what = describe_validation_error(exc).removeprefix("invalid config: ")
            invalid.append(f"{_label(assignment)}: {what}")
            continue
        except (ConfigError, ValueError, UnknownComponentError) as exc:
            invalid.append(f"{_label(assignment)}: {exc}")
            continue
        built.append(cfg)
    # a key no variant could use because no component of the study has that parameter is a
    # typo; one that exists elsewhere (or riemann.* with no Riemann method left) just drops
    unused = [k for k, ok in applied.items() if not ok and k.split(".")[0] in COMPONENTS
              and k.split(".")[1] != "name" and k.split(".")[1] not in known[k.split(".")[0]]]
    if unused and drop:
        key = unused[0]
        section = key.split(".")[0]
        param = key.split(".")[1]
        raise StudyError(f"invalid study: key {key!r} applies to no variant: no {section} in this study "
                         f"has a parameter {param!r}{did_you_mean(param, known[section])} "
                         f"({_params_hint(study, section)})")
    if invalid:
        more = f" (+{len(invalid) - 1} more)" if len(invalid) > 1 else ""
        raise StudyError(f"invalid study: {len(invalid)} of {len(assignments)} variants are invalid "
                         f"combinations; first: {invalid[0]}{more}")

    variants: list[Variant] = []
    seen: set[str] = set()
    for cfg in built:
        key = cfg.to_json()
        if key in seen:
            continue
        seen.add(key)
        resolved = cfg.resolved()
        values = {}
        for k in keys:
            present = applies(resolved, k) and (k.split(".")[0] != "riemann" or resolved.get("riemann"))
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


