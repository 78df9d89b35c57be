"""The public blocks problems are built from (framework.arrangements.tube / beyond,
framework.components.State, problems.analytic.riemann) and presets added to a problem (Problem.add_preset)."""

import numpy as np
import pytest
from pydantic import ValidationError

from framework.arrangements import beyond, lattice, tube
from framework.components import Params, Problem, State
from plugins.riemann.exact import sample
from problems.analytic.riemann import riemann_profile, riemann_waves
from problems.sod import PRESETS, Sod
from problems.sod_2d import Sod2D


def test_tube_has_equal_masses_and_the_densities_of_its_segments():
    t = tube((0.0, 0.3, 0.5, 1.0), (1.0, 0.5, 2.0), 140, layers=3)  # M = 1.4: m = 0.01, 30 | 10 | 100
    fluid = ~t.fixed
    assert fluid.sum() == 140 and t.fixed.sum() == 6 and np.all(t.fixed[:3]) and np.all(t.fixed[-3:])
    assert np.all(np.diff(t.x) > 0)
    np.testing.assert_allclose(t.mass, 0.01, rtol=1e-12)
    np.testing.assert_allclose(t.mass / t.spacing[t.segment], np.array([1.0, 0.5, 2.0])[t.segment], rtol=1e-12)
    assert list(np.bincount(t.segment[fluid])) == [30, 10, 100]
    assert t.x[fluid].min() > 0.0 and t.x[fluid].max() < 1.0 and t.x[0] < 0.0 and t.x[-1] > 1.0
    np.testing.assert_allclose(np.diff(t.x[:4]), t.spacing[0])


@pytest.mark.parametrize("edges, densities, n", [((0.0, 1.0, 0.5), (1.0, 1.0), 10), ((0.0, 1.0), (0.0,), 10),
                                                 ((0.0, 0.5, 1.0), (1.0, 1.0), 1), ((0.0, 1.0), (1.0, 1.0), 4)])
def test_tube_refuses_bad_segments(edges, densities, n):
    with pytest.raises(ValueError, match="tube"):
        tube(edges, densities, n)


def test_beyond_continues_an_arrangement_past_one_end():
    fluid = lattice((0.0, 0.0), (1.0, 0.5), 0.1)
    below = beyond(fluid, (0.0, 0.0), (1.0, 0.5), 0, -1, 0.3)
    assert len(below) == 3 * 5
    np.testing.assert_allclose(np.unique(below[:, 0]), [-0.25, -0.15, -0.05])
    np.testing.assert_allclose(np.unique(below[:, 1]), np.unique(fluid[:, 1]))
    above = beyond(fluid, (0.0, 0.0), (1.0, 0.5), 1, 1, 1.2)  # three copies, the last one in part
    assert len(above) == (5 + 5 + 2) * 10 and above[:, 1].min() > 0.5 and above[:, 1].max() < 0.5 + 1.2


def test_riemann_profile_is_the_exact_sample_and_the_jump_at_t0():
    left, right = (1.0, 0.0, 1.0), (0.125, 0.0, 0.1)
    x = np.linspace(-0.5, 0.5, 41)
    got = riemann_profile(x, 0.2, left, right, x0=0.1)
    for key, values in zip(("density", "velocity", "pressure"), sample((x - 0.1) / 0.2, left, right, 1.4)):
        np.testing.assert_array_equal(got[key], values)
    at_0 = riemann_profile(x, 0.0, left, right, x0=0.1)
    np.testing.assert_array_equal(at_0["density"], np.where(x < 0.1, 1.0, 0.125))
    w = riemann_waves(left, right)
    assert w.left == "rarefaction" and w.right == "shock" and w.p_star == pytest.approx(0.30313, abs=1e-5)


def test_state_checks_its_values():
    assert State(density=2.0, pressure=3.0).primitive == (2.0, 0.0, 3.0)
    for bad in ({"density": 0.0, "pressure": 1.0}, {"density": 1.0, "pressure": "1"}, {"density": 1.0}):
        with pytest.raises(ValidationError):
            State(**bad)


@pytest.fixture
def presets():
    """Sod's presets, restored after the test."""
    saved = dict(PRESETS)
    yield PRESETS
    PRESETS.clear()
    PRESETS.update(saved)


def test_a_preset_added_to_sod_fills_sod_and_sod_2d(presets):
    Sod.add_preset("quiet", {"left": {"density": 1.0, "pressure": 1.0}, "right": {"density": 0.5, "pressure": 0.5},
                             "domain": [0.0, 2.0], "interface": 1.0, "t_end": 0.3})
    sod = Sod({"preset": "quiet", "n_particles": 50})
    assert sod.params.right == State(density=0.5, pressure=0.5) and sod.default_run() == {"t_end": 0.3}
    assert sod.params.domain == (0.0, 2.0) and sod.lattice()[0][12] > 0.0
    assert Sod2D({"preset": "quiet", "rows": 4}).params.right.density == 0.5
    assert Sod({"preset": "quiet", "t_end": 0.1}).params.t_end == 0.1  # explicit values win


def test_preset_conflicts_and_bad_presets_are_errors(presets):
    with pytest.raises(ValueError, match="problem 'sod' already has a preset 'paper'"):
        Sod.add_preset("paper", PRESETS["standard"])
    Sod.add_preset("paper", dict(PRESETS["paper"]))  # the same values: nothing changes
    broken = {**PRESETS["standard"], "t_end": -1.0}
    with pytest.raises(ValidationError):
        Sod.add_preset("broken", broken)
    with pytest.raises(ValueError, match="must set exactly domain, interface, left, right, t_end; got t_end"):
        Sod.add_preset("alias", {"t_end": 1.0})
    with pytest.raises(ValueError, match="non-empty string"):
        Sod.add_preset("", {"t_end": 1.0})
    assert "broken" not in PRESETS and "alias" not in PRESETS

    class Plain(Problem):
        name = "plain"

        class Params(Params):
            t_end: float = 1.0

    with pytest.raises(ValueError, match="takes no presets"):
        Plain.add_preset("fast", {"t_end": 0.1})
    with pytest.raises(ValidationError, match="unknown preset 'nope'"):
        Sod({"preset": "nope"})
