"""The benchmark machinery (not its timings): the fused ceiling computes the framework's
step, the phase timers account for the loop, the targets table reads the sections."""

import argparse

import numpy as np
import pytest

from bench import ceiling, common, fused, steps, suite


@pytest.mark.parametrize("dimension, n", [(1, 300), (2, 900)])
def test_fused_ceiling_computes_the_same_rates(dimension, n):
    sim, _, dt = ceiling.prepare(dimension, n, threads=1)
    for _ in range(2):
        assert fused.check(sim, dt) < 1e-13  # only the order of the neighbour sums differs


def test_fused_steps_follow_a_framework_run():
    from framework.scheduler import Simulation

    cfg = common.config(2, 900, "gsph-method2", "hllc", {}, steps=5, threads=1)
    sim = Simulation(cfg)
    sim.setup()
    sim.rates()
    step = fused.FusedStep(sim.state, sim.problem.periodic_box(), sim.method.params.eta, sim.problem.gamma)
    for _ in range(5):
        step.step(cfg["run"]["dt"])
    ds = Simulation(cfg).run()
    order = np.argsort(ds["particle"].values)
    final = ds.isel(time=-1)["density"].values[order]
    np.testing.assert_allclose(step.rho, final, rtol=1e-12)


def test_phases_account_for_the_loop():
    row = steps.measure(1, 200, "gsph-method2", "hllc", {}, steps=30)
    shares = row["phases"]
    assert set(common.PHASES) <= set(shares)
    assert shares["neighbours"] > 0 and shares["riemann/force"] > 0 and shares["integration"] > 0
    assert sum(v for k, v in shares.items() if k != "loop overhead") <= 1.0 + 1e-9
    assert row["steps"] == 30 and row["n_particles"] == 224 and row["pairs_per_particle"] > 2


def test_sod_2d_shape_gives_the_requested_size():
    for n in (10_000, 100_000, 1_000_000):
        along, rows = common.sod_2d_shape(n)
        assert abs((along + 24) * rows - n) / n < 0.01


def test_targets_read_the_sections():
    sections = {"ceiling": {"rows": [{"dimension": 2, "n_particles": 1000, "ratio": 1.5, "threads": 1}]},
                "threads": {"rows": [{"n_particles": 1000, "ours_speedup": 1.2, "fused_speedup": 1.3,
                                      "ratio_2": 2.5}]}}
    rows = {r["target"]: r for r in suite.targets(sections)}
    assert rows["2D N = 1000: step time / fused ceiling, 1 thread(s)"]["met"] is True
    assert rows["2D N = 1000: step time / fused ceiling, 2 threads"]["met"] is False
    assert rows["2D N = 1000: 2-thread speed-up"]["met"] is False


def test_gsph_bench_runs_python_m_bench(monkeypatch, tmp_path):
    """``gsph bench ARGS`` runs ``python -m bench ARGS`` (the framework imports no benchmark)."""
    from framework import cli

    seen = []
    monkeypatch.setattr(cli.subprocess, "call", lambda command: seen.append(command) or 0)
    out = tmp_path / "r.json"
    assert cli.main(["bench", "--only", "steps", "ceiling", "--large", "-o", str(out)]) == 0
    assert seen[0][1:] == ["-m", "bench", "--only", "steps", "ceiling", "--large", "-o", str(out)]
    parser = argparse.ArgumentParser()
    suite.add_arguments(parser)
    args = parser.parse_args(seen[0][3:])  # what the child process parses
    assert args.only == ["steps", "ceiling"] and args.large and args.output == str(out)


def test_black_hole_benchmark_config_takes_kernel_and_eta():
    import argparse

    from bench.black_hole_paper import config

    args = argparse.Namespace(initial="shocked", n_azimuth=32, t_end=10.0, integrator="predictor-corrector",
                              snapshots=3, cfl=0.3, floor=False, kernel="wendland-c2", eta=2.0, sectors=1)
    cfg = config("gsph-pairwise", args)
    assert cfg["kernel"] == {"name": "wendland-c2"}
    assert cfg["method"] == {"name": "gsph-pairwise", "eta": 2.0}
    assert cfg["problem"] == {"name": "black-hole", "preset": "paper", "initial": "shocked", "n_azimuth": 32,
                              "t_end": 10.0}
    plain = config("gsph-method2", argparse.Namespace(**{**vars(args), "kernel": None, "eta": None}))
    sector = config("gsph-pairwise-van-leer", argparse.Namespace(**{**vars(args), "sectors": 32}))
    assert sector["problem"]["sectors"] == 32 and sector["method"]["limiter"] == "van-leer"
    assert "kernel" not in plain and plain["method"] == {"name": "gsph-method2", "axes": "cartesian"}
