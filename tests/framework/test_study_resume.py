"""Studies that survive kills: finished variants on disk as they complete, `--resume` runs the
rest and ends bitwise where an uninterrupted study ends; the lock and overwrite rules."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

from framework import study
from framework.cli import main
from framework.study import compare, error_names, parts_dir
from framework.writer import OutputBusyError, OutputLock
from tests.conftest import ROOT

#: six quick variants of similar cost: after the first finishes, at least three are left
SIX = """
[study]
name = "six"
grid = 64

[base.problem]
name = "sod"
preset = "standard"

[base.method]
name = "gsph-method1"

[base.riemann]
name = "hllc"

[base.run]
snapshots = 1
t_end = 0.05

[matrix]
"problem.n_particles" = [40, 50, 60, 70, 80, 90]
"""

SAME = error_names() + ["steps", "final_time", "mass_drift", "energy_drift", "momentum_drift", "density",
                        "velocity", "pressure", "exact_density", "particle_position", "particle_density",
                        "particle_internal_energy", "status"]


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The six-variant study run without interruption (in this process)."""
    path = tmp_path_factory.mktemp("ref") / "six.toml"
    path.write_text(SIX)
    return path, compare(path)


def assert_same_study(a, b):
    for name in SAME:
        np.testing.assert_array_equal(a[name].values, b[name].values, err_msg=name)
    assert list(a["label"].values) == list(b["label"].values)


def start_compare(cfg, out, *extra):
    return subprocess.Popen([sys.executable, "-m", "framework.cli", "compare", str(cfg), "-o", str(out), *extra],
                            cwd=ROOT, env=os.environ.copy(), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)


def wait_for_parts(proc, out, n: int = 1, timeout: float = 300) -> list:
    """Poll the disk until ``n`` variants of the study writing ``out`` have finished."""
    deadline = time.time() + timeout
    while time.time() < deadline and proc.poll() is None:
        found = sorted(parts_dir(out).glob("variant-*.nc"))
        if len(found) >= n:
            return found
        time.sleep(0.02)
    raise AssertionError(f"no finished variant appeared (exit {proc.poll()}): {proc.stderr.read() if proc.poll() is not None else ''}")


def gsph(*args):
    return subprocess.run([sys.executable, "-m", "framework.cli", *map(str, args)], cwd=ROOT, env=os.environ.copy(),
                          capture_output=True, text=True, timeout=600)


def test_sigkill_of_compare_with_two_workers_keeps_finished_variants_and_resume_completes_bitwise(
        reference, tmp_path):
    cfg, ref = reference
    out = tmp_path / "six.nc"
    proc = start_compare(cfg, out, "--workers", "2")
    wait_for_parts(proc, out)
    proc.kill()  # SIGKILL: nothing of the study process runs after this
    proc.communicate(timeout=60)
    kept = sorted(parts_dir(out).glob("variant-*.nc"))
    assert 1 <= len(kept) <= 3 and not out.exists()
    loaded = study.StudyStore(out).begin(study.StudyConfig.load(cfg), study.StudyConfig.load(cfg).variants(),
                                         resume=True)
    assert len(loaded) == len(kept) and all(r["status"] == "completed" for r in loaded.values())
    for i, r in loaded.items():  # each part holds its variant exactly
        np.testing.assert_array_equal(r["metrics"]["L1_density_weighted"], ref["L1_density_weighted"].values[i])
    res = gsph("compare", "--resume", out, "--workers", "2")
    assert res.returncode == 0, res.stderr
    assert f"completed: 6 of 6 variants completed, {len(kept)} of them from the stopped study" in res.stdout
    resumed = study.load(out)
    assert resumed.attrs["status"] == "completed" and resumed.attrs["n_resumed"] == len(kept)
    assert not parts_dir(out).exists() and not out.with_name("six.nc.lock").exists()
    assert_same_study(resumed, ref)


@pytest.mark.parametrize("where", [[], ["--workers", "2"]], ids=["in-process", "workers-2"])
def test_sigterm_is_status_interrupted_one_line_and_resume_completes_bitwise(reference, tmp_path, where):
    cfg, ref = reference
    out = tmp_path / "six.nc"
    proc = start_compare(cfg, out, *where)
    wait_for_parts(proc, out)
    with pytest.raises(OutputBusyError, match=f"being written by another run \\(pid {proc.pid} on"):
        OutputLock(out).acquire()  # the study holds its output's lock while it runs
    proc.send_signal(signal.SIGTERM)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, stderr
    assert "Traceback" not in stderr and len(stderr.strip().splitlines()) == 1, stderr
    assert stderr.startswith("error: study interrupted by SIGTERM: ") and f"--resume {out}" in stderr
    stopped = study.load(out)
    assert stopped.attrs["status"] == "interrupted" and stopped.attrs["message"] == "interrupted by SIGTERM"
    finished = int((stopped["status"].values == "completed").sum())
    assert 1 <= finished < 6 and set(stopped["status"].values) == {"completed", "interrupted"}
    assert len(list(parts_dir(out).glob("variant-*.nc"))) == finished
    res = gsph("compare", "--resume", out)  # in this process, whichever executor was stopped
    assert res.returncode == 0, res.stderr
    resumed = study.load(out)
    assert resumed.attrs["n_resumed"] == finished and not parts_dir(out).exists()
    assert_same_study(resumed, ref)


def test_resume_on_an_existing_scheduler_runs_only_the_rest(reference, tmp_path, monkeypatch):
    """The API: a study stopped after two variants, resumed on a Dask scheduler address."""
    from distributed import LocalCluster

    cfg, ref = reference
    out = tmp_path / "six.nc"
    real = study.run_variant

    def stop_at_third(payload):
        if payload["index"] == 3:
            raise KeyboardInterrupt
        return real(payload)

    monkeypatch.setattr(study.execute, "run_variant", stop_at_third)
    stopped = compare(cfg, output=out)  # in this process: in study order
    assert stopped.attrs["status"] == "interrupted"
    done = [0, 1, 2]
    assert sorted(np.flatnonzero(stopped["status"].values == "completed")) == sorted(done)
    monkeypatch.undo()
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None) as cluster:
        resumed = compare(cfg, output=out, resume=True, scheduler=cluster.scheduler_address)
    assert resumed.attrs["n_resumed"] == len(done) and resumed.attrs["status"] == "completed"
    ran_here = {w for i, w in enumerate(resumed["worker"].values) if i not in done}
    assert str(os.getpid()) not in "".join(ran_here)  # the rest ran on the scheduler's worker
    assert_same_study(resumed, ref)
    assert_same_study(study.load(out), ref)


def test_a_stopped_study_is_resumed_or_overwritten_never_silently_restarted(reference, tmp_path, capsys):
    cfg, _ = reference
    out = tmp_path / "six.nc"
    store = study.StudyStore(out)
    variants = study.StudyConfig.load(cfg).variants()
    store.begin(study.StudyConfig.load(cfg), variants, resume=False)  # as a killed study leaves it
    assert main(["compare", str(cfg), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert f"a stopped study of {out} is in {parts_dir(out)}: continue it with --resume {out}" in err
    assert len(err.strip().splitlines()) == 1
    assert main(["compare", "--resume", str(out), "-o", str(tmp_path / "x.nc")]) == 2
    assert "-o does not apply" in capsys.readouterr().err
    assert main(["compare", "--resume", str(tmp_path / "none.nc")]) == 2
    assert "has no unfinished study" in capsys.readouterr().err
    assert main(["compare"]) == 2
    assert "give STUDY.toml, or --resume OUT.nc" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["six.nc.parts"]  # nothing else written


def test_overwrite_starts_a_stopped_study_again(tmp_path, capsys):
    cfg = tmp_path / "two.toml"
    cfg.write_text(textwrap.dedent(SIX).replace("[40, 50, 60, 70, 80, 90]", "[40, 50]"))
    out = tmp_path / "two.nc"
    store = study.StudyStore(out)
    store.begin(study.StudyConfig.load(cfg), study.StudyConfig.load(cfg).variants(), resume=False)
    (parts_dir(out) / "variant-stale.nc").write_bytes(b"left by an older study")
    assert main(["compare", str(cfg), "-o", str(out), "--overwrite"]) == 0
    assert "completed: 2 of 2 variants completed in" in capsys.readouterr().out
    assert study.load(out).attrs["n_resumed"] == 0 and not parts_dir(out).exists()
    assert main(["compare", "--resume", str(out)]) == 2  # a completed study has nothing to resume
    assert "has no unfinished study" in capsys.readouterr().err
