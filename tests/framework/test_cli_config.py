"""Bad configuration: exit code 2, one line naming the field, nothing written."""

import pytest
from pydantic import ValidationError

from framework.config import ConfigError, RunConfig

GOOD = """
[problem]
name = "sod"
preset = "standard"
n_particles = 100
[method]
name = "av-sph"
[run]
snapshots = 2
"""

BAD = {
    "unknown component": ('[method]\nname = "av-sph"', '[method]\nname = "magic-sph"', "method"),
    "unknown key": ('n_particles = 100', 'n_particles = 100\nfoo = 1', "problem.foo"),
    "wrong type": ('n_particles = 100', 'n_particles = "many"', "problem.n_particles"),
    "gamma <= 1": ('n_particles = 100', 'n_particles = 100\ngamma = 1.0', "problem.gamma"),
    "negative particle count": ('n_particles = 100', 'n_particles = -5', "problem.n_particles"),
    "cfl above 1": ('snapshots = 2', 'snapshots = 2\ncfl = 1.5', "run.cfl"),
    "cfl zero": ('snapshots = 2', 'snapshots = 2\ncfl = 0.0', "run.cfl"),
    "riemann for av-sph": ('[run]', '[riemann]\nname = "hllc"\n[run]', "riemann"),
    "unknown section": ('[run]', '[extras]\na = 1\n[run]', "extras"),
    "number as a string": ('snapshots = 2', 'snapshots = 2\ncfl = "0.5"', "run.cfl"),
    "times as strings": ('snapshots = 2', 'snapshots = ["0.05"]', "run.snapshots"),
    "a boolean among the times": ('snapshots = 2', 'snapshots = [0.05, true]', "run.snapshots"),
    "domain as strings": ('n_particles = 100', 'n_particles = 100\ndomain = ["-0.5", 0.5]', "problem.domain"),
    "unknown kernel": ('[run]', '[kernel]\nname = "magic-kernel"\n[run]', "kernel"),
    "eta above the kernel's range": ('name = "av-sph"', 'name = "av-sph"\neta = 5.0', "method.eta"),
    "eta below the kernel's range": ('name = "av-sph"', 'name = "av-sph"\neta = 1.0\n[kernel]\nname = "wendland-c6"',
                                     "method.eta"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_config_exits_2_with_one_line(case, tmp_path, gsph):
    old, new, field = BAD[case]
    assert old in GOOD
    cfg = tmp_path / "bad.toml"
    cfg.write_text(GOOD.replace(old, new, 1))
    out = tmp_path / "out.nc"
    res = gsph("run", str(cfg), "-o", str(out))
    assert res.returncode == 2, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in res.stderr, res.stderr
    assert field in lines[0], lines[0]
    assert not out.exists() and not cfg.with_suffix(".nc").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.toml"]


def test_missing_and_non_toml_files(tmp_path, gsph):
    res = gsph("run", str(tmp_path / "nope.toml"))
    assert res.returncode == 2 and "not found" in res.stderr
    bad = tmp_path / "x.toml"
    bad.write_text("[problem\nname=")
    res = gsph("run", str(bad))
    assert res.returncode == 2 and "not valid TOML" in res.stderr and len(res.stderr.splitlines()) == 1


def test_output_in_missing_directory(tmp_path, gsph):
    cfg = tmp_path / "ok.toml"
    cfg.write_text(GOOD)
    res = gsph("run", str(cfg), "-o", str(tmp_path / "missing" / "out.nc"))
    assert res.returncode == 2 and "does not exist" in res.stderr


def test_overrides_and_resolved_defaults():
    import tomllib

    cfg = RunConfig.load(tomllib.loads(GOOD), ["method.alpha=0.5", "run.cfl=0.2"])
    assert cfg.method["alpha"] == 0.5 and cfg.run.cfl == 0.2
    assert cfg.kernel == {"name": "quintic-spline"} and cfg.integrator == {"name": "predictor-corrector"}
    gsph = RunConfig.load({"problem": {"name": "sod"}, "method": {"name": "gsph-method2"}})
    assert gsph.integrator == {"name": "euler"} and gsph.riemann == {"name": "hllc", "wave_speeds": "pressure"}
    assert gsph.kernel == {"name": "cubic-spline"}  # each method its default_kernel
    assert cfg.riemann is None and cfg.run.t_end == pytest.approx(0.2)
    assert cfg.problem["left"] == {"density": 1.0, "velocity": 0.0, "pressure": 1.0}
    with pytest.raises(ConfigError, match="section.key=value"):
        RunConfig.load(tomllib.loads(GOOD), ["nonsense"])
    with pytest.raises(ValidationError):
        RunConfig.load({"problem": {"name": "sod", "n_particles": 0}})


def test_lone_carriage_return_is_not_valid_toml(tmp_path, gsph):
    """Found by hypothesis: the file is read without newline translation, as TOML requires."""
    bad = tmp_path / "cr.toml"
    bad.write_bytes(b"\r")
    res = gsph("run", str(bad))
    assert res.returncode == 2 and "not valid TOML" in res.stderr, res.stderr
