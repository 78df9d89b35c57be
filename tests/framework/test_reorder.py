"""Storage in neighbour-search cell order (method.reorder_every): ids go along with their
particles, the run is the same to round-off and deterministic across thread counts."""

import copy

import numpy as np
import pytest

import framework
from framework.particles import ParticleSet
from framework.scheduler import Simulation

JITTERED = {"problem": {"name": "sod-2d", "preset": "standard", "n_particles": 100, "rows": 10, "jitter": 0.2},
            "method": {"name": "gsph-method2", "axes": "eigen"},
            "run": {"t_end": 0.03, "snapshots": 3, "progress": False}}


def with_reorder(cfg, every, threads=None):
    cfg = copy.deepcopy(cfg)
    cfg["method"]["reorder_every"] = every
    if threads is not None:
        cfg["run"]["threads"] = threads
    return cfg


def test_permute_moves_every_field_rate_id_and_flag():
    rng = np.random.default_rng(0)
    n = 50
    state = ParticleSet(rng.normal(size=(n, 2)), rng.normal(size=(n, 2)), rng.uniform(1, 2, n),
                        rng.uniform(1, 2, n), pressure=rng.uniform(1, 2, n), fixed=rng.uniform(size=n) < 0.2)
    state.require_rates(("position", "velocity", "density"))
    state.rates["density"][:] = rng.normal(size=n)
    before = {k: v.copy() for k, v in state.fields.items()}
    rate, ids, fixed = state.rates["density"].copy(), state.ids.copy(), state.fixed.copy()
    order = rng.permutation(n)
    state.permute(order)
    for name, values in before.items():
        np.testing.assert_array_equal(state.fields[name], values[order])
    np.testing.assert_array_equal(state.ids, ids[order])
    np.testing.assert_array_equal(state.fixed, fixed[order])
    np.testing.assert_array_equal(state.rates["density"], rate[order])
    assert state.rates["position"] is state.fields["velocity"]


def test_reordered_run_matches_and_really_reorders():
    plain = Simulation(JITTERED)
    a = plain.run()
    sim = Simulation(with_reorder(JITTERED, 5))
    b = sim.run()
    assert a.attrs["status"] == b.attrs["status"] == "completed" and a.attrs["steps"] == b.attrs["steps"]
    assert not np.all(np.diff(sim.state.ids) > 0), "storage was never reordered"
    np.testing.assert_array_equal(a["particle"].values, b["particle"].values)
    for name in ("position", "velocity", "density", "pressure", "internal_energy"):
        np.testing.assert_allclose(b[name].values, a[name].values, rtol=1e-12, atol=1e-13, err_msg=name)


def test_reordered_run_is_identical_for_any_thread_count():
    import numba

    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("needs 2 numba threads")
    one = framework.run(with_reorder(JITTERED, 3, threads=1))
    two = framework.run(with_reorder(JITTERED, 3, threads=2))
    assert two.attrs["numba_threads"] == 2
    for name in ("position", "velocity", "density", "pressure", "total_energy"):
        np.testing.assert_array_equal(one[name].values, two[name].values, err_msg=name)


def test_problems_that_add_or_remove_particles_are_not_reordered():
    sim = Simulation(with_reorder(JITTERED, 1))
    cls = type(sim.problem)
    sim.problem.__class__ = type("Injecting", (cls,), {"after_step": lambda self, state, t: False})
    with pytest.warns(UserWarning, match="reorder_every is ignored"):
        ds = sim.run()
    assert ds.attrs["status"] == "completed"
    assert np.all(np.diff(sim.state.ids) > 0)
