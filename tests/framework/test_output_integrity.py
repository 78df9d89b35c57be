"""Output integrity: snapshots on disk as taken, SIGINT and instabilities keep them,
resume reproduces the uninterrupted run, determinism across thread counts."""

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from framework.hookspecs import hookimpl
from framework.output import open_run
from framework.registry import get_plugin_manager
from framework.scheduler import Simulation
from framework.writer import SnapshotWriter
from tests.conftest import ROOT

CONFIG = """
[problem]
name = "sod"
preset = "standard"
n_particles = {n}
[method]
name = "av-sph"
[run]
cfl = {cfl}
snapshots = {snapshots}
"""


def write_config(tmp_path, n=200, cfl=0.3, snapshots=6, extra=""):
    path = tmp_path / "cfg.toml"
    path.write_text(CONFIG.format(n=n, cfl=cfl, snapshots=snapshots) + extra)
    return path


def load(path):
    return open_run(path)


def test_written_file_equals_in_memory_dataset(tmp_path):
    cfg = write_config(tmp_path)
    out = tmp_path / "run.nc"
    mem = Simulation(cfg, writer=SnapshotWriter(out)).run()
    disk = load(out)
    assert disk.attrs["status"] == "completed" and disk.sizes == mem.sizes
    for name in mem.variables:
        np.testing.assert_array_equal(disk[name].values, mem[name].values, err_msg=name)
        assert disk[name].attrs == mem[name].attrs
    assert disk.attrs["L1_velocity"] == mem.attrs["L1_velocity"]


def test_resume_matches_uninterrupted_run(tmp_path):
    cfg = write_config(tmp_path, snapshots=5)
    full = Simulation(cfg).run()
    out = tmp_path / "part.nc"

    class StopAtStep:
        @hookimpl
        def gsph_after_step(self, simulation):
            if simulation.step == 40:
                raise KeyboardInterrupt

    plugin = StopAtStep()
    get_plugin_manager().register(plugin)
    try:
        part = Simulation(cfg, writer=SnapshotWriter(out)).run()
    finally:
        get_plugin_manager().unregister(plugin)
    assert part.attrs["status"] == "interrupted"
    n_done = load(out).sizes["time"]
    assert 1 <= n_done < full.sizes["time"]
    resumed = Simulation.resume(out, writer=SnapshotWriter(out)).run()
    disk = load(out)
    assert disk.attrs["status"] == "completed" and resumed.attrs["steps"] == full.attrs["steps"]
    for name in ("position", "velocity", "density", "pressure", "specific_total_energy", "dt", "total_energy"):
        np.testing.assert_array_equal(disk[name].values, full[name].values, err_msg=name)


def test_instability_is_named_and_keeps_snapshots(tmp_path):
    cfg = write_config(tmp_path)
    out = tmp_path / "bad.nc"

    class Poison:
        @hookimpl
        def gsph_after_step(self, simulation):
            if simulation.step == 30:
                simulation.state.fields["total_energy"][100] = -50.0
                simulation.method.refresh(simulation.state)

    plugin = Poison()
    get_plugin_manager().register(plugin)
    try:
        ds = Simulation(cfg, writer=SnapshotWriter(out)).run()
    finally:
        get_plugin_manager().unregister(plugin)
    disk = load(out)
    assert disk.attrs["status"] == "failed"
    msg = disk.attrs["message"]
    assert "step 31" in msg and "particle 100" in msg and "pressure" in msg, msg
    assert disk.sizes["time"] >= 1 and np.all(np.isfinite(disk["pressure"].values))
    assert ds.attrs["status"] == "failed"


def test_unphysical_intermediate_stage_is_named(tmp_path):
    """The predictor stage of a run that goes bad at once (gsph-pairwise with continuity
    density on a 1e6 density contrast) stops with a named instability there, before the
    state reaches a Riemann solver (which raised inside a parallel loop, a SystemError)."""
    cfg = {"problem": {"name": "sod", "preset": "low-density-region", "n_particles": 100},
           "method": {"name": "gsph-pairwise", "density": "continuity"},
           "integrator": {"name": "predictor-corrector"}, "run": {"snapshots": 2}}
    out = tmp_path / "stage.nc"
    ds = Simulation(cfg, writer=SnapshotWriter(out)).run(progress=False)
    msg = ds.attrs["message"]
    assert ds.attrs["status"] == "failed"
    assert msg.startswith("numerical instability at step 1, t = 0: particle ") and "pressure = -" in msg, msg
    assert msg.endswith("(in an intermediate stage of the integrator)"), msg
    assert load(out).attrs["status"] == "failed"


def test_existing_file_kept_until_first_snapshot(tmp_path):
    cfg = write_config(tmp_path, snapshots=1)  # only at t_end
    out = tmp_path / "keep.nc"
    out.write_bytes(b"precious")

    class Stop:
        @hookimpl
        def gsph_before_step(self, simulation):
            if simulation.step == 3:
                raise KeyboardInterrupt

    plugin = Stop()
    get_plugin_manager().register(plugin)
    try:
        ds = Simulation(cfg, writer=SnapshotWriter(out)).run()
    finally:
        get_plugin_manager().unregister(plugin)
    assert ds.attrs["status"] == "interrupted"
    assert out.read_bytes() == b"precious"


def test_sigint_to_real_gsph_run_leaves_valid_file(tmp_path):
    cfg = write_config(tmp_path, n=400, snapshots=100, extra="dt = 1e-5\n")  # 20000 steps
    out = tmp_path / "sigint.nc"
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen([sys.executable, "-m", "framework.cli", "run", str(cfg), "-o", str(out)],
                            cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 240
    while not out.exists() and time.time() < deadline and proc.poll() is None:
        time.sleep(0.05)
    time.sleep(1.0)
    assert proc.poll() is None, "run finished before it could be interrupted"
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    ds = load(out)
    assert ds.attrs["status"] == "interrupted" and "interrupted at step" in ds.attrs["message"]
    assert 1 <= ds.sizes["time"] < 100
    res = subprocess.run([sys.executable, "-m", "framework.cli", "run", "--resume", str(out)], cwd=ROOT,
                         capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    assert load(out).attrs["status"] == "completed" and load(out).sizes["time"] == 100


def _run_with_threads(cfg, out, threads):
    res = subprocess.run([sys.executable, "-m", "framework.cli", "run", str(cfg), "-o", str(out),
                          "--set", f"run.threads={threads}"],
                         cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    return load(out)


READER = """
import sys, time, netCDF4
with netCDF4.Dataset(sys.argv[1]) as nc:  # a shared HDF5 lock, held while the run appends
    print(len(nc.variables["time"]), flush=True)
    time.sleep(float(sys.argv[2]))
"""


def test_a_reader_holding_the_file_open_does_not_stop_the_run(tmp_path):
    """Looking at a running run's file (xarray, ncview: HDF5 file locking on) made the next
    append fail with an HDF error and the run die; appends now take no lock."""
    cfg = write_config(tmp_path, n=400, snapshots=60, extra="dt = 2e-5\n")  # 10000 steps, 60 appends
    out = tmp_path / "read-while-running.nc"
    env = {k: v for k, v in os.environ.items() if k != "HDF5_USE_FILE_LOCKING"}
    proc = subprocess.Popen([sys.executable, "-m", "framework.cli", "run", str(cfg), "-o", str(out)],
                            cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 240
    while not out.exists() and time.time() < deadline and proc.poll() is None:
        time.sleep(0.05)
    reader = subprocess.run([sys.executable, "-c", READER, str(out), "3"], env={**env, "HDF5_USE_FILE_LOCKING": "TRUE"},
                            capture_output=True, text=True, timeout=60)
    assert reader.returncode == 0, reader.stderr
    _, err = proc.communicate(timeout=600)
    assert proc.returncode == 0 and "Traceback" not in err, err
    ds = load(out)
    assert ds.attrs["status"] == "completed" and ds.sizes["time"] == 60
    assert int(reader.stdout) < 60  # the reader did look while the run was writing


def test_bitwise_identical_with_one_and_two_threads_and_repeats(tmp_path):
    cfg = write_config(tmp_path, n=300)
    one = _run_with_threads(cfg, tmp_path / "one.nc", 1)
    two = _run_with_threads(cfg, tmp_path / "two.nc", 2)
    again = _run_with_threads(cfg, tmp_path / "again.nc", 2)
    assert one.attrs["numba_threads"] == 1 and two.attrs["numba_threads"] == 2
    for name in ("position", "velocity", "density", "pressure", "dt", "total_energy"):
        np.testing.assert_array_equal(one[name].values, two[name].values, err_msg=name)
        np.testing.assert_array_equal(two[name].values, again[name].values, err_msg=name)


@pytest.mark.parametrize("bad", ["missing.nc", "completed"])
def test_resume_bad_input(tmp_path, gsph, bad):
    target = tmp_path / "x.nc"
    if bad == "completed":
        Simulation(write_config(tmp_path), writer=SnapshotWriter(target)).run()
    res = gsph("run", "--resume", str(target))
    assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1, res.stderr
