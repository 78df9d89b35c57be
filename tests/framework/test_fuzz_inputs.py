"""Bad input, fuzzed: malformed configs and command lines never run, never write, never trace.

hypothesis generates malformed run configurations (wrong types, missing sections and
keys, unknown keys and components, out-of-range and non-finite values), files that are
not TOML or cannot be read, bad command lines and overrides, and unwritable output
paths. Every case must give exit code 2 with exactly one line on stderr that names the
problem (the dotted key, the file, or the path), no traceback, and leave the directory
exactly as it was (an existing output file keeps its bytes). The API gives a pydantic
``ValidationError`` or a ``ConfigError`` for the same dicts.

The cases run in-process through ``framework.cli.main`` (a subprocess each would take
~1 s; these take ~ms), with ``Simulation.run`` replaced by a function that fails the
test, so a malformed input that slipped through can never start a run. A few real
``gsph run`` subprocesses check the installed entry point end to end.

Read-only output directory: the suite may run as root, for whom a chmod-ed directory
is still writable, so the unwritable case is an output path whose parent is a regular
file (``file.txt/out.nc``: no process can create it, whatever its privileges; no
mount needed). A chmod 0o500 directory is tested too when not running as root.
"""

from __future__ import annotations

import hashlib
import math
import os
import string
import tempfile
import tomllib
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pydantic import ValidationError

import framework
from framework.cli import main
from framework.config import ConfigError, RunConfig, describe_validation_error
from framework.registry import component_names
from problems.sod import PRESETS


def fuzz(examples: int):
    """hypothesis settings of these tests: ``examples`` cases, no deadline (first calls import
    the registry), and the fixtures (capsys, monkeypatch) are shared on purpose."""
    return settings(max_examples=examples, deadline=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])


# -- valid starting points ---------------------------------------------------------------------
BASES = {
    "gsph": {"problem": {"name": "sod", "preset": "standard", "n_particles": 100},
             "method": {"name": "gsph-method2", "axes": "cartesian", "eta": 1.2},
             "riemann": {"name": "hllc", "wave_speeds": "pressure"},
             "kernel": {"name": "cubic-spline"}, "integrator": {"name": "euler"},
             "run": {"cfl": 0.3, "snapshots": 2, "max_steps": 1000}},
    "av": {"problem": {"name": "sod", "preset": "standard", "n_particles": 100,
                       "left": {"density": 1.0, "velocity": 0.0, "pressure": 1.0}},
           "method": {"name": "av-sph", "alpha": 1.0}, "integrator": {"name": "predictor-corrector"},
           "run": {"snapshots": [0.0, 0.1], "on_instability": "stop"}},
    "2d": {"problem": {"name": "sod-2d", "preset": "standard", "n_particles": 50, "rows": 12, "jitter": 0.1},
           "method": {"name": "gsph-method1"}, "run": {"t_end": 0.1, "dt_min_fraction": 1e-6}},
}
SECTIONS = ("problem", "method", "riemann", "kernel", "integrator", "run")

nonfinite = st.sampled_from([math.inf, -math.inf, math.nan])
words = st.text(string.ascii_lowercase, min_size=1, max_size=12).filter(
    lambda w: w not in {"inf", "nan", "infinity", "true", "false", "yes", "no", "on", "off", "t", "f", "y", "n"})
identifiers = st.text(string.ascii_letters + string.digits + "_-", min_size=1, max_size=16)
#: never a number: numbers spelled as strings and booleans too (framework.components.NumbersOnly)
not_a_number = st.one_of(words, st.floats(allow_nan=False).map(repr), st.integers().map(str), st.booleans(),
                         st.lists(st.integers(), min_size=1, max_size=3),
                         st.dictionaries(identifiers, st.integers(), min_size=1, max_size=2))
#: never coerced to a string or a bool by pydantic's lax mode
not_a_string = st.one_of(st.integers(), st.floats(allow_nan=False), st.lists(words, min_size=1, max_size=2),
                         st.dictionaries(identifiers, st.integers(), min_size=1, max_size=2))
not_a_section = st.one_of(st.integers(), st.floats(allow_nan=False), st.booleans(),
                          st.lists(st.integers(), min_size=1, max_size=3))


def below(limit, inclusive=True):
    return st.one_of(st.floats(max_value=limit, exclude_max=not inclusive, allow_nan=False), nonfinite)


def above(limit, inclusive=False):
    return st.one_of(st.floats(min_value=limit, exclude_min=not inclusive, allow_nan=False), nonfinite)


#: (section, key) -> invalid values; expected text in the message defaults to "section.key"
OUT_OF_RANGE = {
    ("run", "cfl"): st.one_of(below(0.0), above(1.0)),
    ("run", "t_end"): below(0.0),
    ("run", "dt"): below(0.0),
    ("run", "snapshots"): st.integers(max_value=0),
    ("run", "max_steps"): st.integers(max_value=0),
    ("run", "dt_min_fraction"): st.one_of(below(0.0), above(1.0, inclusive=True)),
    ("run", "density_floor"): below(0.0),
    ("run", "pressure_floor"): below(0.0),
    ("run", "on_instability"): words.filter(lambda w: w not in ("stop", "floor")),
    ("problem", "n_particles"): st.integers(max_value=1),
    ("problem", "gamma"): below(1.0),
    ("problem", "t_end"): below(0.0),
    ("problem", "boundary_layers"): st.integers(max_value=-1),
    ("problem", "preset"): words.filter(lambda w: w not in PRESETS),
    ("method", "eta"): below(0.0),
    ("method", "density"): words.filter(lambda w: w not in ("summation", "continuity")),
}
#: list items that lax pydantic would read as numbers: "0.01" and true
number_text = st.one_of(st.floats(0.001, 0.01).map(repr), st.booleans())
TYPED = {  # (section, key): strategy of wrong types
    **{k: not_a_number for k in [("run", "cfl"), ("run", "t_end"), ("run", "dt"), ("run", "max_steps"),
                                 ("problem", "n_particles"), ("problem", "gamma"), ("problem", "interface"),
                                 ("method", "eta")]},
    **{k: not_a_string for k in [("problem", "preset"), ("run", "on_instability"), ("run", "output"),
                                 ("problem", "name"), ("method", "name"), ("kernel", "name"),
                                 ("integrator", "name")]},
    ("run", "progress"): st.one_of(st.lists(st.integers(), min_size=1), st.dictionaries(identifiers, st.integers(),
                                                                                       min_size=1)),
    ("run", "snapshots"): st.one_of(words, st.booleans(), st.integers().map(str), st.lists(words, min_size=1, max_size=2),
                                    st.lists(number_text, min_size=1, max_size=2)),
    ("problem", "domain"): st.one_of(words, st.lists(st.floats(allow_nan=False), min_size=3, max_size=4),
                                     st.lists(st.floats(allow_nan=False), max_size=1),
                                     st.tuples(number_text, st.floats(0.6, 2.0))),
}


def valid_keys(base: dict, section: str) -> set[str]:
    from framework.registry import get_component

    if section == "run":
        from framework.config import RunSection

        return set(RunSection.model_fields)
    name = base.get(section, {}).get("name") or {"kernel": "cubic-spline", "integrator": "euler",
                                                 "riemann": "hllc"}[section]
    return {"name"} | set(get_component(section, name).Params.model_fields)


@st.composite
def malformed(draw):
    """(config dict, texts the one-line message must contain)."""
    base_name = draw(st.sampled_from(sorted(BASES)))
    data = {k: dict(v) for k, v in BASES[base_name].items()}
    kind = draw(st.sampled_from(["range", "type", "unknown-key", "unknown-top", "component", "missing",
                                 "section-type", "state", "riemann-for-av", "interface", "snapshot-times"]))
    if kind == "range":
        section, key = draw(st.sampled_from(sorted(OUT_OF_RANGE)))
        data.setdefault(section, {})[key] = draw(OUT_OF_RANGE[(section, key)])
        if (section, key) == ("run", "cfl"):
            data["run"].pop("dt", None)
        return data, [f"{section}.{key}"]
    if kind == "type":
        section, key = draw(st.sampled_from(sorted(TYPED)))
        data.setdefault(section, {})[key] = draw(TYPED[(section, key)])
        return data, [section if key == "name" else f"{section}.{key}"]
    if kind == "unknown-key":
        section = draw(st.sampled_from([s for s in SECTIONS if not (s == "riemann" and base_name == "av")]))
        key = draw(identifiers.filter(lambda k: k not in valid_keys(data, section)))
        data.setdefault(section, {})[key] = draw(st.one_of(st.integers(), words, st.floats(allow_nan=False)))
        return data, [f"{section}.{key}", "unknown key"]
    if kind == "unknown-top":
        key = draw(identifiers.filter(lambda k: k not in SECTIONS))
        data[key] = draw(st.one_of(st.integers(), words, st.dictionaries(identifiers, st.integers(), max_size=2)))
        return data, [key, "unknown key"]
    if kind == "component":
        section = draw(st.sampled_from([s for s in SECTIONS[:-1] if not (s == "riemann" and base_name == "av")]))
        name = draw(identifiers.filter(lambda n: n not in component_names(section)))
        data[section] = {"name": name}
        return data, [section, f"unknown {section}", name]
    if kind == "missing":
        what = draw(st.sampled_from(["problem", "problem.name"]))
        if what == "problem":
            del data["problem"]
        else:
            del data["problem"]["name"]
        return data, ["problem"]
    if kind == "section-type":
        section = draw(st.sampled_from(SECTIONS))
        data[section] = draw(not_a_section)
        if section == "riemann" and base_name == "av":
            return data, ["riemann"]
        return data, [section]
    if kind == "state":
        side = draw(st.sampled_from(["left", "right"]))
        field = draw(st.sampled_from(["density", "pressure"]))
        state = {"density": 1.0, "velocity": 0.0, "pressure": 1.0}
        if draw(st.booleans()):
            state[field] = draw(below(0.0))
        else:
            del state[field]
        data["problem"][side] = state
        return data, [f"problem.{side}.{field}"]
    if kind == "riemann-for-av":
        data = {k: dict(v) for k, v in BASES["av"].items()}
        data["riemann"] = {"name": draw(st.sampled_from(component_names("riemann")))}
        return data, ["riemann", "uses no Riemann solver"]
    if kind == "interface":
        data["problem"]["interface"] = draw(st.one_of(st.floats(min_value=0.5, max_value=1e300),
                                                      st.floats(max_value=-0.5, min_value=-1e300)))
        return data, ["problem", "interface"]
    # snapshot times: negative, or after t_end
    times = draw(st.one_of(st.lists(st.floats(max_value=-1e-9, min_value=-1e300), min_size=1, max_size=3),
                           st.just([]), st.lists(st.floats(min_value=1.0, max_value=1e300), min_size=1, max_size=3)))
    data.setdefault("run", {})["snapshots"] = times
    return data, ["snapshot"]


# -- TOML writing (tomllib reads only) ---------------------------------------------------------
def _key(k: str) -> str:
    return k if k and all(c in string.ascii_letters + string.digits + "_-" for c in k) else _string(k)


def _string(s: str) -> str:
    return '"' + "".join(c if c.isprintable() and c not in '"\\' else f"\\u{ord(c):04x}" for c in s) + '"'


def _value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
    if isinstance(v, int):
        return str(v)
    if isinstance(v, str):
        return _string(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_key(k)} = {_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(type(v))


def to_toml(data: dict) -> str:
    lines = [f"{_key(k)} = {_value(v)}" for k, v in data.items() if not isinstance(v, dict)]
    for name, table in data.items():
        if isinstance(table, dict):
            lines.append(f"[{_key(name)}]")
            lines += [f"{_key(k)} = {_value(v)}" for k, v in table.items()]
    text = "\n".join(lines) + "\n"
    assert tomllib.loads(text) == _comparable(data) or _has_nan(data)
    return text


def _comparable(v):
    """``v`` as tomllib reads it back: tuples become lists, at any depth."""
    if isinstance(v, dict):
        return {k: _comparable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_comparable(x) for x in v]
    return v


def _has_nan(v) -> bool:
    if isinstance(v, float):
        return math.isnan(v)
    if isinstance(v, dict):
        return any(_has_nan(x) for x in v.values())
    if isinstance(v, (list, tuple)):
        return any(_has_nan(x) for x in v)
    return False


# -- checks ----------------------------------------------------------------------------------------
def listing(folder: Path) -> dict[str, str]:
    """Every file below ``folder`` with a hash of its bytes."""
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest() if p.is_file() else "dir"
            for p in sorted(folder.rglob("*"))}


def assert_bad_input(rc: int, out: str, err: str, expected: list[str]) -> str:
    assert rc == 2, f"exit code {rc}; stderr: {err!r}"
    assert "Traceback" not in err and "Traceback" not in out
    lines = err.strip().splitlines()
    assert len(lines) == 1, f"stderr is not one line: {err!r}"
    line = lines[0]
    assert line.startswith("error: "), line
    for text in expected:
        assert text in line, f"{text!r} not named in {line!r}"
    return line


@pytest.fixture
def no_runs(monkeypatch):
    """Fail the test if a malformed input ever reaches the time loop."""
    from framework import scheduler

    def refuse(self, *args, **kwargs):
        raise AssertionError(f"a malformed input started a run: {self.config.to_json()}")

    monkeypatch.setattr(scheduler.Simulation, "run", refuse)


def cli(capsys, argv):
    capsys.readouterr()
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


# -- the fuzz tests ---------------------------------------------------------------------------------
@fuzz(160)
@given(case=malformed(), with_output=st.booleans())
def test_malformed_config_file(case, with_output, capsys, no_runs):
    data, expected = case
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        cfg = tmp / "cfg.toml"
        cfg.write_text(to_toml(data))
        existing = tmp / "existing.nc"
        existing.write_bytes(b"an earlier run, not to be touched")
        before = listing(tmp)
        argv = ["run", cfg] + (["-o", existing] if with_output else [])
        assert_bad_input(*cli(capsys, argv), expected)
        assert listing(tmp) == before


@fuzz(60)
@given(case=malformed())
def test_api_rejects_malformed_dicts(case, no_runs):
    data, expected = case
    with pytest.raises((ValidationError, ConfigError)) as info:
        RunConfig.load(data)
    line = describe_validation_error(info.value) if isinstance(info.value, ValidationError) else str(info.value)
    assert "\n" not in line and all(text in line for text in expected), line
    with pytest.raises((ValidationError, ConfigError)):
        framework.run(data)


BROKEN_TOML = ["[problem", "x = ", "= 1", "a = 1 2", "a = [1, 2", 'a = "\\q"', "a = 'open", "[[run]]",
               "[problem]\nname = \"sod\"", "run.cfl = 0.1\n[run]", "a = {b = 1,}", "a = 1979-13-45",
               "a = 0x", "a = +", "[]", "a.b = 1\na = 2", "a = \"\"\"open"]


@fuzz(45)
@given(content=st.one_of(
    st.tuples(st.just("text"), st.text(max_size=200)),
    st.tuples(st.just("bytes"), st.binary(min_size=1, max_size=200)),
    st.tuples(st.just("broken"), st.tuples(st.sampled_from(BROKEN_TOML), st.booleans()))))
def test_unreadable_or_non_toml_file(content, capsys, no_runs):
    kind, payload = content
    good = to_toml(BASES["gsph"])
    if kind == "broken":  # a valid config made invalid TOML by one bad line, before or after it
        snippet, first = payload
        raw = ((snippet + "\n" + good) if first else (good + snippet + "\n")).encode()
    else:
        raw = payload.encode() if kind == "text" else payload
    try:
        tomllib.loads(raw.decode("utf-8"))
        expected = ["invalid config"]  # readable TOML, but not a run configuration
    except UnicodeDecodeError:
        expected = ["cannot read config file"]
    except tomllib.TOMLDecodeError:
        expected = ["is not valid TOML"]
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        cfg = tmp / "cfg.toml"
        cfg.write_bytes(raw)
        before = listing(tmp)
        line = assert_bad_input(*cli(capsys, ["run", cfg]), expected)
        if expected != ["invalid config"]:
            assert str(cfg) in line
        assert listing(tmp) == before


BAD_OVERRIDES = [  # (override, text the message names)
    ("nonsense", "section.key=value"), ("=1", "section.key=value"), ("run.cfl=abc", "run.cfl"),
    ("run.cfl=2", "run.cfl"), ("run.cfl=-0.1", "run.cfl"), ("run.cfl=0", "run.cfl"), ("run.cfl=nan", "run.cfl"),
    ("run.cfl=inf", "run.cfl"), ("run.t_end=-1", "run.t_end"), ("run.snapshots=0", "run.snapshots"),
    ("problem.n_particles=[1,2]", "problem.n_particles"), ("problem.n_particles=1", "problem.n_particles"),
    ("bogus.key=1", "bogus"), ("run.cfl.x=1", "cfl"), ("method.name=nope", "unknown method"),
    ("riemann.name=nope", "unknown riemann"), ("problem=5", "problem"), ("method.axes=diagonal", "method.axes"),
    ("run.on_instability=explode", "run.on_instability"), ("problem.preset=toro-9", "unknown preset"),
    ("run.extra=1", "run.extra"), ("kernel.name=magic-kernel", "unknown kernel"), ("problem.gamma=1", "problem.gamma"),
    ("problem.left.density=0", "problem.left.density"), ("run.dt_min_fraction=1", "run.dt_min_fraction"),
]


@st.composite
def bad_command_lines(draw, cfg: Path, other: Path):
    """(argv, texts the message must name) for the ``run`` and ``list`` commands."""
    kind = draw(st.sampled_from(["override", "no-command", "unknown-command", "unknown-option", "no-config",
                                 "config-and-resume", "resume-missing", "progress-value", "list-option"]))
    if kind == "override":
        item, named = draw(st.sampled_from(BAD_OVERRIDES))
        good = draw(st.lists(st.sampled_from(["run.cfl=0.2", "method.axes=eigen", "problem.n_particles=50"]),
                             max_size=2))
        return ["run", cfg, *[a for g in good for a in ("--set", g)], "--set", item], [named]
    if kind == "no-command":
        return [], ["required: command"]
    if kind == "unknown-command":
        word = draw(words.filter(lambda w: w not in ("run", "list", "compare", "report", "plot", "export", "bench")))
        return [word], ["invalid choice", word]
    if kind == "unknown-option":
        opt = "--" + draw(identifiers.filter(lambda o: not any(
            full.startswith(o) for full in ("output", "resume", "set", "progress", "no-progress", "help"))))
        return ["run", cfg, opt], ["unrecognized arguments", opt]
    if kind == "no-config":
        return ["run"], ["either CONFIG.toml or --resume"]
    if kind == "config-and-resume":
        return ["run", cfg, "--resume", other], ["either CONFIG.toml or --resume"]
    if kind == "resume-missing":
        name = draw(identifiers) + ".nc"
        return ["run", "--resume", cfg.parent / "missing" / name], ["cannot resume", name]
    if kind == "progress-value":
        return ["run", cfg, f"--progress={draw(words)}"], ["--progress"]
    return ["list", "--" + draw(identifiers.filter(lambda o: not "help".startswith(o)))], ["unrecognized arguments"]


@fuzz(60)
@given(data=st.data())
def test_bad_command_line(data, capsys, no_runs):
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        cfg = tmp / "cfg.toml"
        cfg.write_text(to_toml(BASES["gsph"]))
        other = tmp / "other.nc"
        other.write_bytes(b"not netCDF")
        argv, expected = data.draw(bad_command_lines(cfg, other))
        before = listing(tmp)
        assert_bad_input(*cli(capsys, argv), expected)
        assert listing(tmp) == before


@fuzz(30)
@given(where=st.sampled_from(["missing-dir", "parent-is-file", "is-directory", "config-output"]),
       name=identifiers, base=st.sampled_from(sorted(BASES)))
def test_unwritable_output_path(where, name, base, capsys, no_runs):
    """A valid config with an output that cannot be written: refused before anything runs."""
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        data = {k: dict(v) for k, v in BASES[base].items()}
        blocker = tmp / "file.txt"
        blocker.write_text("a regular file")
        (tmp / "adir").mkdir()
        target, expected = {
            "missing-dir": (tmp / "missing" / name / "out.nc", "does not exist"),
            "parent-is-file": (blocker / f"{name}.nc", "not a directory"),
            "is-directory": (tmp / "adir", "is a directory"),
            "config-output": (tmp / name / "deeper" / "out.nc", "does not exist"),
        }[where]
        argv = ["run", tmp / "cfg.toml"]
        if where == "config-output":
            data["run"]["output"] = str(target)
        else:
            argv += ["-o", target]
        (tmp / "cfg.toml").write_text(to_toml(data))
        before = listing(tmp)
        assert_bad_input(*cli(capsys, argv), [expected])
        assert listing(tmp) == before


@pytest.mark.skipif(hasattr(os, "geteuid") and os.geteuid() == 0, reason="root writes to read-only directories")
def test_read_only_directory_when_not_root(tmp_path, capsys, no_runs):
    ro = tmp_path / "ro"
    ro.mkdir()
    (tmp_path / "cfg.toml").write_text(to_toml(BASES["gsph"]))
    ro.chmod(0o500)
    try:
        assert_bad_input(*cli(capsys, ["run", tmp_path / "cfg.toml", "-o", ro / "out.nc"]), ["not writable"])
        assert list(ro.iterdir()) == []
    finally:
        ro.chmod(0o700)


def test_directory_as_config_file(tmp_path, capsys, no_runs):
    assert_bad_input(*cli(capsys, ["run", tmp_path]), ["cannot read config file", str(tmp_path)])


def test_resume_from_a_file_that_is_not_a_run(tmp_path, capsys, no_runs):
    import xarray as xr

    garbage, plain = tmp_path / "garbage.nc", tmp_path / "plain.nc"
    garbage.write_bytes(b"\x89HDF not really")
    xr.Dataset({"a": ("x", [1.0])}).to_netcdf(plain, engine="netcdf4")
    before = listing(tmp_path)
    assert_bad_input(*cli(capsys, ["run", "--resume", garbage]), ["cannot resume", "garbage.nc"])
    assert_bad_input(*cli(capsys, ["run", "--resume", plain]), ["not the output of a gsph run"])
    assert listing(tmp_path) == before


# -- the cfl range: (0, 1] ----------------------------------------------------------------------
@fuzz(40)
@given(cfl=st.one_of(st.floats(min_value=0.0, max_value=1.0, exclude_min=True), st.just(1.0),
                     st.floats(max_value=0.0, allow_nan=False), st.floats(min_value=1.0, exclude_min=True),
                     nonfinite))
def test_cfl_accepted_exactly_in_zero_one(cfl):
    data = {"problem": {"name": "sod", "preset": "standard"}, "run": {"cfl": cfl}}
    if 0.0 < cfl <= 1.0:
        assert RunConfig.load(data).run.cfl == cfl
    else:
        with pytest.raises(ValidationError) as info:
            RunConfig.load(data)
        assert describe_validation_error(info.value).startswith("invalid config: run.cfl:")


@fuzz(20)
@given(cfl=st.one_of(st.floats(max_value=0.0, allow_nan=False), st.floats(min_value=1.0, exclude_min=True),
                     nonfinite))
def test_cfl_outside_zero_one_refused_by_the_cli(cfl, capsys, no_runs):
    with tempfile.TemporaryDirectory() as tmp:
        cfg = Path(tmp) / "cfg.toml"
        cfg.write_text(to_toml(BASES["av"]))
        before = listing(Path(tmp))
        assert_bad_input(*cli(capsys, ["run", cfg, "--set", f"run.cfl={_value(float(cfl))}"]), ["run.cfl"])
        assert listing(Path(tmp)) == before


# -- the real entry point, a few cases -----------------------------------------------------------
SUBPROCESS_CASES = {
    "not TOML": ("[problem\nname = ", [], "not valid TOML"),
    "unknown component": (to_toml({**BASES["gsph"], "riemann": {"name": "roe"}}), [], "unknown riemann"),
    "cfl out of range": (to_toml(BASES["gsph"]), ["--set", "run.cfl=1.5"], "run.cfl"),
    "non-finite t_end": (to_toml(BASES["gsph"]).replace("[run]", "[run]\nt_end = inf"), [], "run.t_end"),
    "output under a file": (to_toml(BASES["gsph"]), ["-o", "{tmp}/cfg.toml/out.nc"], "not a directory"),
}


@pytest.mark.parametrize("case", sorted(SUBPROCESS_CASES))
def test_real_gsph_run_refuses_bad_input(case, tmp_path, gsph):
    text, extra, expected = SUBPROCESS_CASES[case]
    cfg = tmp_path / "cfg.toml"
    cfg.write_text(text)
    before = listing(tmp_path)
    res = gsph("run", str(cfg), *[a.format(tmp=tmp_path) for a in extra])
    assert_bad_input(res.returncode, res.stdout, res.stderr, [expected])
    assert listing(tmp_path) == before
