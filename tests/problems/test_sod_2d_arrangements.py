"""sod-2d and uniform particle arrangements: ``rows`` is the old equal-rows lattice bit for bit;
the isotropic ones fill each half at its own spacing, tile the common period and continue
beyond both ends; uniform's default is the cubic lattice as before."""

import numpy as np
import pytest

from framework.registry import get_component

STANDARD = {"preset": "standard", "n_particles": 100, "rows": 12}


def sod_2d(**params):
    return get_component("problem", "sod-2d")({**STANDARD, **params})


@pytest.mark.parametrize("jitter", [0.0, 0.2])
def test_rows_is_the_1d_lattice_in_equal_rows(jitter):
    problem = sod_2d(arrangement="rows", jitter=jitter, seed=4)
    x1, m1, left1, fixed1 = problem.lattice()
    dx_l, dx_r, dy = problem.spacing()
    x, y = np.repeat(x1, 12), np.tile((np.arange(12) + 0.5) * dy, x1.size)
    fixed = np.repeat(fixed1, 12)
    if jitter:
        rng = np.random.default_rng(4)
        dx = np.repeat(m1 / np.where(left1, 1.0, 0.125), 12)
        x[~fixed] += jitter * dx[~fixed] * rng.uniform(-1.0, 1.0, (~fixed).sum())
        y[~fixed] += jitter * dy * rng.uniform(-1.0, 1.0, (~fixed).sum())
    state = problem.initial_particles()
    np.testing.assert_array_equal(state.position, np.stack([x, y], axis=1))
    np.testing.assert_array_equal(state.mass, np.repeat(m1, 12) * dy)
    np.testing.assert_array_equal(state.fixed, fixed)


@pytest.mark.parametrize("arrangement", ["lattice", "hexagonal", "glass"])
def test_isotropic_arrangements_fill_each_half(arrangement):
    problem = sod_2d(arrangement=arrangement, n_particles=200, rows=24)
    dx_l, _, dy = problem.spacing()
    width = problem.periodic_box()[1]
    assert width == pytest.approx(24 * dy)
    state = problem.initial_particles()
    x, fluid = state.position, ~state.fixed
    mass = dx_l * dy  # rho_L dx_L dy, the mass of the rows lattice
    assert state.mass[fluid].sum() == pytest.approx(width * (0.5 + 0.0625), rel=1e-12)
    assert abs(fluid.sum() * mass / (width * (0.5 + 0.0625)) - 1.0) < 0.03  # about N x rows particles
    assert np.all(np.abs(state.mass / mass - 1.0) < 0.05)  # equal up to the rounding of the counts
    assert np.all((x[:, 1] >= 0) & (x[:, 1] < width))
    assert np.all((x[fluid, 0] > -0.5) & (x[fluid, 0] < 0.5))
    left = x[:, 0] < 0.0
    np.testing.assert_array_equal(state.density, np.where(left, 1.0, 0.125))
    np.testing.assert_array_equal(state.pressure, np.where(left, 1.0, 0.1))
    for side, end, rho in ((left, -0.5, 1.0), (~left, 0.5, 0.125)):
        s = np.sqrt(mass / rho)
        depth = np.abs(x[side & state.fixed, 0] - end)
        assert depth.max() > 11 * s and depth.max() < 12 * s  # 12 spacings of boundary particles
        fluid_side = x[side & fluid]
        area = 0.5 * width / (side & fluid).sum()
        assert area == pytest.approx(s * s, rel=0.05)
        if arrangement == "lattice":  # square cells: as many columns per unit length as rows
            nx = np.unique(fluid_side[:, 0].round(12)).size
            ny = np.unique(fluid_side[:, 1].round(12)).size
            assert (0.5 / nx) / (width / ny) == pytest.approx(1.0, abs=0.06)


def test_jitter_moves_only_fluid_particles_by_a_fraction_of_their_spacing():
    still, moved = sod_2d().initial_particles(), sod_2d(jitter=0.2, seed=3).initial_particles()
    shift = moved.position - still.position
    s = np.sqrt(moved.mass / moved.density)
    assert np.all(shift[still.fixed] == 0.0)
    assert np.all(np.abs(shift[~still.fixed]) <= 0.2 * s[~still.fixed, None] * (1 + 1e-12))
    assert np.abs(shift).max() > 0.1 * s.min()


def test_uniform_default_is_the_cubic_lattice():
    for d, n in ((1, 16), (2, 10), (3, 6)):
        state = get_component("problem", "uniform")({"dimension": d, "n_per_axis": n, "density": 2.0}).initial_particles()
        line = (np.arange(n) + 0.5) * (1.0 / n)  # the old code: (i + 1/2) dx
        grid = np.meshgrid(*([line] * d), indexing="ij")
        np.testing.assert_array_equal(state.position, np.stack([g.ravel() for g in grid], axis=1))
        np.testing.assert_allclose(state.mass, 2.0 / n**d, rtol=1e-15)


@pytest.mark.parametrize("arrangement", ["hexagonal", "glass"])
def test_uniform_arrangements_keep_the_total_mass(arrangement):
    problem = get_component("problem", "uniform")({"dimension": 2, "n_per_axis": 20, "length": 2.0,
                                                   "arrangement": arrangement})
    state = problem.initial_particles()
    assert abs(len(state) / 400 - 1.0) < 0.1
    assert state.mass.sum() == pytest.approx(4.0) and np.ptp(state.mass) == 0.0
    assert np.all((state.position >= 0) & (state.position < 2.0))
