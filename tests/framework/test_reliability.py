"""Reliability of real `gsph run` processes: compiled caches that follow source edits and
survive corrupt files, outputs that are never clobbered or shared, signals, up-front checks,
and writes that fail for real (a file-size limit, a full cache folder)."""

import os
import resource
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from framework.output import open_run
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
    return open_run(path)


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
    *_, other, nbc = sorted(jit.rglob("*.nbc"), key=lambda p: p.stat().st_size)  # two compiled loops
    nbc.write_bytes(nbc.read_bytes()[:100])
    nbi = other.with_name(other.name.rsplit(".", 2)[0] + ".nbi")  # name.<n>.nbc -> name.nbi
    assert nbi.exists() and not nbc.name.startswith(nbi.stem)
    nbi.write_bytes(b"garbage")
    module = sorted(jit.glob("*.py"))[0]
    module.write_text("garbage = (\n")
    out = tmp_path / "out.nc"
    res = gsph_run(warm["cfg"], "-o", out, env={"GSPH_CACHE_DIR": str(jit)})
    assert res.returncode == 0, res.stderr
    assert f"unreadable compiled-cache file {nbc}" in res.stderr, res.stderr
    assert f"unreadable compiled-cache file {nbi}" in res.stderr, res.stderr
    assert f"generated module {module} does not hold its expected text" in res.stderr, res.stderr
    assert_same(load(out), warm["ref"])
    again = gsph_run(warm["cfg"], "-o", tmp_path / "again.nc", env={"GSPH_CACHE_DIR": str(jit)})
    assert again.returncode == 0 and "warning" not in again.stderr, again.stderr


# -- 3. outputs are replaced only when asked, and only netCDF files ----------------------------
def test_existing_output_is_replaced_only_with_overwrite(warm, tmp_path):
    out = tmp_path / "out.nc"
    shutil.copy(ROOT / "docs" / "examples" / "gsph-lucy" / "pyproject.toml", tmp_path / "victim.toml")
    first = gsph_run(warm["cfg"], "-o", out, env=warm["env"])
    assert first.returncode == 0, first.stderr
    before = out.read_bytes()
    again = gsph_run(warm["cfg"], "-o", out, env=warm["env"])
    assert again.returncode == 2 and f"output {out} exists; pass --overwrite" in again.stderr, again.stderr
    assert out.read_bytes() == before
    for extra in (["--overwrite"], ["--set", "run.overwrite=true"]):
        res = gsph_run(warm["cfg"], "-o", out, *extra, env=warm["env"])
        assert res.returncode == 0, res.stderr
    victim = tmp_path / "victim.toml"
    text = victim.read_text()
    res = gsph_run(warm["cfg"], "-o", victim, "--overwrite", env=warm["env"])
    assert res.returncode == 2 and "is not a netCDF/HDF5 file" in res.stderr, res.stderr
    assert victim.read_text() == text
    out.chmod(0o444)
    res = gsph_run(warm["cfg"], "-o", out, "--overwrite", env=warm["env"])
    assert res.returncode == 2 and "read-only" in res.stderr, res.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.nc", "victim.toml"]  # no lock left behind


def test_compare_follows_the_same_rule(warm, tmp_path, capsys):
    from framework.cli import main
    from tests.framework.test_study_cli import TINY as STUDY

    study = tmp_path / "study.toml"
    study.write_text(STUDY)
    existing = tmp_path / "existing.nc"
    shutil.copy(warm["cfg"].parent / "ref.nc", existing)
    before = existing.read_bytes()
    assert main(["compare", str(study), "-o", str(existing)]) == 2
    assert f"output {existing} exists; pass --overwrite" in capsys.readouterr().err
    assert main(["compare", str(study), "-o", str(study), "--overwrite"]) == 2
    assert "is not a netCDF/HDF5 file" in capsys.readouterr().err
    assert existing.read_bytes() == before and study.read_text() == STUDY


# -- 4. one run per output file ---------------------------------------------------------------
def start_long_run(warm, out, *extra):
    """A run of ~10000 steps in the background; returns once its file exists."""
    proc = subprocess.Popen([sys.executable, "-m", "framework.cli", "run", str(warm["cfg"]), "-o", str(out),
                             "--set", "run.dt=2e-6", "--set", "run.snapshots=50", *extra], cwd=ROOT,
                            env={**os.environ, **warm["env"]}, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    deadline = time.time() + 120
    while not out.exists() and time.time() < deadline and proc.poll() is None:
        time.sleep(0.02)
    time.sleep(0.5)
    assert proc.poll() is None, "the run finished before the test could use it"
    return proc


def test_second_run_on_the_same_output_exits_2(warm, tmp_path):
    out = tmp_path / "shared.nc"
    a = start_long_run(warm, out, "--set", "run.dt=5e-7")  # long enough to outlast the second start
    b = gsph_run(warm["cfg"], "-o", out, "--overwrite", env=warm["env"])
    assert b.returncode == 2, b.stderr
    assert f"output {out} is being written by another run (pid {a.pid} on " in b.stderr, b.stderr
    _, err = a.communicate(timeout=300)
    assert a.returncode == 0, err
    ds = load(out)
    assert ds.attrs["status"] == "completed" and ds.sizes["time"] == 50
    assert not (tmp_path / "shared.nc.lock").exists()


# -- 5. signals ---------------------------------------------------------------------------------
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP], ids=["SIGTERM", "SIGHUP"])
def test_sigterm_and_sighup_stop_like_sigint_and_resume_bitwise(warm, tmp_path, sig):
    out, full = tmp_path / "stopped.nc", tmp_path / "full.nc"
    proc = start_long_run(warm, out)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130 and "Traceback" not in err, err
    ds = load(out)
    assert ds.attrs["status"] == "interrupted" and ds.attrs["message"].endswith(f"by {sig.name}"), ds.attrs
    assert 1 <= ds.sizes["time"] < 50
    res = gsph_run("--resume", out, env=warm["env"])
    assert res.returncode == 0, res.stderr
    ref = gsph_run(warm["cfg"], "-o", full, "--set", "run.dt=2e-6", "--set", "run.snapshots=50", env=warm["env"])
    assert ref.returncode == 0, ref.stderr
    resumed = load(out)
    assert resumed.attrs["status"] == "completed"
    assert_same(resumed, load(full))


KILLED_AFTER_3 = """
import os, signal, sys
from framework.config import RunConfig
from framework.hookspecs import hookimpl
from framework.writer import SnapshotWriter
from framework.registry import get_plugin_manager
from framework.scheduler import Simulation

class Kill:
    @hookimpl
    def gsph_after_step(self, simulation):
        if simulation.writer.n_time >= 3:
            os.kill(os.getpid(), signal.SIGKILL)

get_plugin_manager().register(Kill())
cfg = RunConfig.load(sys.argv[1], ["run.dt=2e-6", "run.snapshots=50"])
Simulation(cfg, writer=SnapshotWriter(sys.argv[2])).run(progress=False)
"""


def test_sigkill_between_appends_leaves_the_appended_snapshots_readable_and_resumable(warm, tmp_path):
    """Appends go through one handle kept open and synced after each: a run killed between
    appends (here by itself, once its file holds 3 snapshots) keeps every one appended."""
    out = tmp_path / "killed.nc"
    proc = subprocess.run([sys.executable, "-c", KILLED_AFTER_3, str(warm["cfg"]), str(out)], cwd=ROOT,
                          env={**os.environ, **warm["env"]}, capture_output=True, text=True, timeout=600)
    assert proc.returncode == -signal.SIGKILL, proc.stderr
    ds = load(out)
    assert ds.attrs["status"] == "running" and 3 <= ds.sizes["time"] < 50
    assert np.all(np.isfinite(ds["density"].values)) and ds.sizes["step"] == ds["snapshot_step"].values[-1]
    res = gsph_run("--resume", out, env=warm["env"])
    assert res.returncode == 0, res.stderr
    assert load(out).attrs["status"] == "completed" and load(out).sizes["time"] == 50


def test_double_sigint_leaves_a_consistent_file_without_traceback(warm, tmp_path):
    out = tmp_path / "twice.nc"
    proc = start_long_run(warm, out)
    proc.send_signal(signal.SIGINT)
    time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130 and "Traceback" not in err, err
    ds = load(out)
    assert ds.attrs["status"] == "interrupted" and "SIGINT" in ds.attrs["message"]
    assert np.all(np.isfinite(ds["density"].values))


def test_any_exception_is_status_failed_and_a_running_file_names_its_process(tmp_path):
    from framework.hookspecs import hookimpl
    from framework.registry import get_plugin_manager
    from framework.scheduler import Simulation
    from framework.writer import SnapshotWriter

    out = tmp_path / "boom.nc"
    seen = {}

    class Boom:
        @hookimpl
        def gsph_after_step(self, simulation):
            if simulation.step == 5:
                seen.update(load(out).attrs)
                raise TypeError("boom")

    cfg = {"problem": {"name": "sod", "preset": "standard", "n_particles": 60}, "method": {"name": "av-sph"},
           "run": {"snapshots": [0.0, 0.2]}}
    plugin = Boom()
    get_plugin_manager().register(plugin)
    try:
        ds = Simulation(cfg, writer=SnapshotWriter(out)).run(progress=False)
    finally:
        get_plugin_manager().unregister(plugin)
    assert seen["status"] == "running" and seen["pid"] == os.getpid() and seen["host"] and seen["started"]
    assert ds.attrs["status"] == "failed" and ds.attrs["message"] == "TypeError: boom"
    assert load(out).attrs["status"] == "failed"


# -- 6. up-front checks ---------------------------------------------------------------------------
def test_impossible_runs_exit_2_at_once(warm, tmp_path):
    start = time.monotonic()
    res = gsph_run(warm["cfg"], "-o", tmp_path / "big.nc", "--set", "problem.n_particles=1000000000", env=warm["env"])
    assert time.monotonic() - start < 5
    assert res.returncode == 2 and "n_particles = 1e+09 needs about" in res.stderr, res.stderr
    assert "GiB of memory available" in res.stderr
    res = gsph_run(warm["cfg"], "-o", tmp_path / "long.nc", "--set", "run.dt=1e-9", "--set", "run.max_steps=1000",
                   env=warm["env"])
    assert res.returncode == 2 and "t_end / dt = 0.02 / 1e-09" in res.stderr, res.stderr
    assert "max_steps = 1000" in res.stderr
    assert not list(tmp_path.iterdir())


# -- 7. writes that fail ------------------------------------------------------------------------
def limited_run(limit, *args, env):
    """``gsph run`` whose files may not grow beyond ``limit`` bytes (RLIMIT_FSIZE; SIGXFSZ
    ignored, so a write past it fails with EFBIG inside HDF5)."""
    def preexec():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    return subprocess.run([sys.executable, "-m", "framework.cli", "run", *map(str, args)], cwd=ROOT,
                          env={**os.environ, **env}, capture_output=True, text=True, timeout=600,
                          preexec_fn=preexec)


def test_file_size_limit_mid_run_fails_named_keeps_the_file_and_resumes_bitwise(warm, tmp_path):
    full, out = tmp_path / "full.nc", tmp_path / "cut.nc"
    more = ("--set", "run.snapshots=40")
    assert gsph_run(warm["cfg"], "-o", full, *more, env=warm["env"]).returncode == 0
    res = limited_run(full.stat().st_size * 6 // 10, warm["cfg"], "-o", out, *more, env=warm["env"])
    assert res.returncode == 1 and "Traceback" not in res.stderr, res.stderr
    assert len(res.stderr.strip().splitlines()) == 1 and "File too large (EFBIG)" in res.stderr, res.stderr
    assert str(out) in res.stderr
    cut = load(out)
    assert cut.attrs["status"] == "failed" and "EFBIG" in cut.attrs["message"]
    assert 1 <= cut.sizes["time"] < 40 and cut.attrs["steps"] == cut.sizes["step"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cut.nc", "full.nc"]  # no temporary file left
    res = gsph_run("--resume", out, env=warm["env"])
    assert res.returncode == 0, res.stderr
    resumed, ref = load(out), load(full)
    assert resumed.attrs["status"] == "completed" and resumed.sizes == ref.sizes
    assert_same(resumed, ref)


def test_first_write_that_fails_names_the_path_and_the_cause(warm, tmp_path):
    out = tmp_path / "first.nc"
    res = limited_run(2048, warm["cfg"], "-o", out, env=warm["env"])
    assert res.returncode == 1 and "Traceback" not in res.stderr and "HDF error" not in res.stderr, res.stderr
    assert f"cannot write {out}: File too large (EFBIG)" in res.stderr, res.stderr
    assert not out.exists() and [p.name for p in tmp_path.iterdir()] == []


def test_full_cache_folder_runs_uncached_with_one_warning(tmp_path):
    """A GSPH_CACHE_DIR on a full tmpfs: one warning line, the run completes, no file left."""
    cache = tmp_path / "jit"
    cache.mkdir()
    if os.geteuid() != 0 or subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(cache)],
                                           capture_output=True).returncode != 0:
        pytest.skip("cannot mount a tmpfs here")
    try:
        fd = os.open(cache / "filler", os.O_WRONLY | os.O_CREAT)
        with pytest.raises(OSError):
            while True:
                os.write(fd, b"\0" * 4096)
        os.close(fd)
        cfg = tmp_path / "tiny.toml"
        cfg.write_text(TINY.format(riemann="hllc"))
        res = gsph_run(cfg, "-o", tmp_path / "out.nc", env={"GSPH_CACHE_DIR": str(cache)})
        assert res.returncode == 0, res.stderr
        assert res.stderr.count("warning:") == 1 and "Traceback" not in res.stderr, res.stderr
        assert "cannot write the compiled cache" in res.stderr and "(ENOSPC); running uncached" in res.stderr
        assert [p.name for p in cache.rglob("*") if p.is_file()] == ["filler"]
    finally:
        subprocess.run(["umount", str(cache)], check=True)
