"""Reliability of real `gsph run` processes: compiled caches that follow source edits and
survive corrupt files, outputs that are never clobbered or shared, signals, up-front checks."""

import os
import shutil
import subprocess
import sys

import numpy as np
import pytest
import xarray as xr

from tests.conftest import ROOT

TINY = """
[problem]
name = "sod"
preset = "standard"
n_particles = 60
[method]
name = "gsph-method1"
[riemann]
name = "{riemann}"
[run]
t_end = 0.02
snapshots = 2
"""

FIELDS = ("position", "velocity", "density", "pressure", "dt")


def gsph_run(*args, env=None, timeout=600):
    return subprocess.run([sys.executable, "-m", "framework.cli", "run", *map(str, args)], cwd=ROOT,
                          env={**os.environ, **(env or {})}, capture_output=True, text=True, timeout=timeout)


def load(path):
    with xr.open_dataset(path, engine="netcdf4") as ds:
        return ds.load()


def assert_same(a, b):
    for name in FIELDS:
        np.testing.assert_array_equal(a[name].values, b[name].values, err_msg=name)


@pytest.fixture(scope="module")
def warm(tmp_path_factory):
    """A private GSPH_CACHE_DIR filled by one tiny Sod run, and that run's output."""
    root = tmp_path_factory.mktemp("warm")
    cfg = root / "tiny.toml"
    cfg.write_text(TINY.format(riemann="hllc"))
    env = {"GSPH_CACHE_DIR": str(root / "jit")}
    res = gsph_run(cfg, "-o", root / "ref.nc", env=env)
    assert res.returncode == 0, res.stderr
    return {"cfg": cfg, "env": env, "jit": root / "jit", "ref": load(root / "ref.nc")}


# -- 1. compiled code follows edits of helpers in other modules ---------------------------------
PLUGIN = {
    "__init__.py": '''
import numba
from framework.components import JitFunction, RiemannSolver
from framework.hookspecs import hookimpl
from gsph_acoustic._speeds import impedance

@numba.njit(cache=True)
def star(rho_l, u_l, p_l, rho_r, u_r, p_r, gamma):
    z = impedance(rho_l, p_l, rho_r, p_r, gamma)
    p = max(0.5 * (p_l + p_r) + 0.5 * (u_l - u_r) * z, 0.0)
    return p, 0.5 * (u_l + u_r) + 0.5 * (p_l - p_r) / z

class Acoustic(RiemannSolver):
    name = "acoustic"
    description = "PVRS through two helper modules (test plugin)"
    def star_function(self):
        return JitFunction(star)

@hookimpl
def gsph_register(registry):
    registry.add_riemann_solver(Acoustic)
''',
    "_speeds.py": '''
import numba
from gsph_acoustic._eos import sound_speed

@numba.njit(cache=True)
def impedance(rho_l, p_l, rho_r, p_r, gamma):
    return 0.25 * (rho_l + rho_r) * (sound_speed(rho_l, p_l, gamma) + sound_speed(rho_r, p_r, gamma))
''',
    "_eos.py": '''
import math
import numba

@numba.njit(cache=True)
def sound_speed(rho, p, gamma):
    return math.sqrt(gamma * p / rho)
''',
}


def test_edited_helper_two_calls_down_is_recompiled(tmp_path):
    """A plugin whose star calls a helper that calls a helper in a third module: editing that
    helper changes the next run's result (numba's cache checked only the defining file)."""
    site = tmp_path / "site"
    (site / "gsph_acoustic").mkdir(parents=True)
    for name, text in PLUGIN.items():
        (site / "gsph_acoustic" / name).write_text(text)
    info = site / "gsph_acoustic-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: gsph-acoustic\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[gsph]\nriemann.acoustic = gsph_acoustic\n")
    cfg = tmp_path / "acoustic.toml"
    cfg.write_text(TINY.format(riemann="acoustic"))
    env = {k: v for k, v in os.environ.items() if k not in ("GSPH_CACHE_DIR", "NUMBA_CACHE_DIR")}
    env.update(HOME=str(tmp_path / "home"), PYTHONPATH=os.pathsep.join([str(site), str(ROOT)]))
    results = []
    for factor in ("", " * 1.3"):
        eos = site / "gsph_acoustic" / "_eos.py"
        eos.write_text(PLUGIN["_eos.py"].replace("gamma * p / rho)", f"gamma * p / rho){factor}"))
        out = tmp_path / f"run{len(results)}.nc"
        res = subprocess.run([sys.executable, "-m", "framework.cli", "run", str(cfg), "-o", str(out)], cwd=ROOT,
                             env=env, capture_output=True, text=True, timeout=600)
        assert res.returncode == 0, res.stderr
        results.append(load(out))
    assert (tmp_path / "home" / ".cache" / "gsph" / "jit").is_dir()
    assert not np.array_equal(results[0]["pressure"].values, results[1]["pressure"].values)


# -- 2. unreadable cache files are rebuilt ----------------------------------------------------
def test_corrupt_cache_files_are_reported_and_rebuilt(warm, tmp_path):
    jit = tmp_path / "jit"
    shutil.copytree(warm["jit"], jit)
    nbc = sorted(jit.rglob("*.nbc"), key=lambda p: p.stat().st_size)[-1]
    nbc.write_bytes(nbc.read_bytes()[:100])
    module = sorted(jit.glob("*.py"))[0]
    module.write_text("garbage = (\n")
    out = tmp_path / "out.nc"
    res = gsph_run(warm["cfg"], "-o", out, env={"GSPH_CACHE_DIR": str(jit)})
    assert res.returncode == 0, res.stderr
    assert f"unreadable compiled-cache file {nbc}" in res.stderr, res.stderr
    assert f"generated module {module} does not hold its expected text" in res.stderr, res.stderr
    assert_same(load(out), warm["ref"])
    again = gsph_run(warm["cfg"], "-o", tmp_path / "again.nc", env={"GSPH_CACHE_DIR": str(jit)})
    assert again.returncode == 0 and "warning" not in again.stderr, again.stderr
