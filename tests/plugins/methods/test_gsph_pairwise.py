"""The pairwise GSPH method (plugins/methods/gsph/pairwise.py): linearly exact gradients,
conservation of momentum, angular momentum and energy to round-off on a disordered
cloud, no heating of a smooth shear flow at second order (first order heats it), and
Sod accuracy and convergence."""

import numpy as np
import pytest

import framework
from framework.particles import ParticleSet
from tests.plugins.methods.test_gsph_methods import STANDARD, bound_method, linear_flow, rotation, run

PW = {"name": "gsph-pairwise"}
VARIANTS = [{**PW, "order": 1}, PW, {**PW, "limiter": "van-leer"}, {**PW, "limiter": "mc"}]
IDS = ["order-1", "minmod", "van-leer", "mc"]


def cloud(dimension, n=160, seed=7):
    """Disordered particles with random velocities, densities and pressures (open space)."""
    rng = np.random.default_rng(seed)
    x = rng.uniform(0.0, 1.0, (n, dimension))
    v = rng.normal(0.0, 0.5, (n, dimension))
    state = ParticleSet(x, v, rng.uniform(0.5, 1.5, n) / n, rng.uniform(0.5, 2.0, n),
                        pressure=rng.uniform(0.2, 3.0, n))
    return state


def rates(method, state):
    method.initialise(state)
    state.require_rates(method.evolved)
    dt = method.derivatives(state)
    return dt, state.rates["velocity"], state.rates["total_energy"]


@pytest.mark.parametrize("dimension", [1, 2, 3])
def test_gradients_are_exact_for_linear_fields(dimension):
    method = bound_method(PW, dimension)
    q = rotation(dimension) if dimension > 1 else np.ones((1, 1))
    state, interior = linear_flow(q @ np.diag([1.5, -0.5, -2.0][:dimension]) @ q.T)
    x = state.position
    slope = np.array([0.3, -0.2, 0.1][:dimension])
    state.density[:] = 2.0 + x @ slope
    state.pressure[:] = 1.0 - 0.5 * x @ slope
    method.initialise(state)
    state.density[:] = 2.0 + x @ slope  # initialise may sum the density: impose the linear field again
    state.pressure[:] = 1.0 - 0.5 * x @ slope
    nb, f = method.neighbours, state.fields
    grad = np.zeros((len(state), 2 + dimension, dimension))
    method.jit.pairwise_gradients(x, f["velocity"], f["mass"], f["density"], f["pressure"],
                                  f["smoothing_length"], nb.offsets, nb.indices, method.box, grad,
                                  np.zeros((1, dimension, dimension)), False)
    assert interior.sum() > 0
    assert np.allclose(grad[interior, 0], slope, atol=1e-12)
    assert np.allclose(grad[interior, 1], -0.5 * slope, atol=1e-12)
    velocity_gradient = q @ np.diag([1.5, -0.5, -2.0][:dimension]) @ q.T
    assert np.allclose(grad[interior, 2:], velocity_gradient, atol=1e-12)


@pytest.mark.parametrize("method", VARIANTS, ids=IDS)
@pytest.mark.parametrize("dimension", [2, 3])
def test_momentum_angular_momentum_and_energy_are_conserved(method, dimension):
    """With the kernel gradient the pair forces are central (the linearly exact gradient's
    are not: tests/plugins/methods/test_linear_exact_gradient.py)."""
    m = bound_method({**method, "gradient": "kernel"}, dimension)
    state = cloud(dimension)
    dt, acc, du = rates(m, state)
    mass, x = state.mass, state.position
    scale = np.sum(mass[:, None] * np.abs(acc))
    assert dt > 0 and scale > 0
    assert np.all(np.abs(mass @ acc) < 1e-13 * scale)
    x3, a3 = np.zeros((len(x), 3)), np.zeros((len(x), 3))
    x3[:, :dimension], a3[:, :dimension] = x, acc
    torque = np.sum(mass[:, None] * np.cross(x3, a3), axis=0)
    assert np.all(np.abs(torque) < 1e-13 * scale)
    assert abs(mass @ du) < 1e-13 * np.sum(mass * np.abs(du))


@pytest.mark.parametrize("dimension", [2, 3])
def test_second_order_does_not_heat_a_shear_flow(dimension):
    """v_x = S y at uniform rho and p: order 2 sees no jump at any pair midpoint (internal
    energy rate zero to round-off in the interior); order 1 heats it (p* > p on the
    approaching pairs)."""
    shear = np.zeros((dimension, dimension))
    shear[0, 1] = 2.0
    heating = {}
    for order in (1, 2):
        state, interior = linear_flow(shear)
        m = bound_method({**PW, "order": order, "density": "continuity"}, dimension)
        _, acc, du = rates(m, state)
        heating[order] = (du - np.sum(state.velocity * acc, axis=1))[interior]
    assert np.max(np.abs(heating[2])) < 1e-12
    assert np.all(heating[1] > 1e-3)


def test_central_limiters_do_not_heat_a_curved_shear_flow():
    """v_x = 10 y^2 on a 2D lattice at uniform rho and p (continuity density): v . e is
    quadratic along every pair. Minmod keeps a midpoint jump of order q'' s^2, so the
    Riemann solver heats the pairs (measured 0.07 at y = 2 s); MC reconstructs the
    quadratic exactly (1e-15) except in the row next to the extremum, where the two
    differences differ by more than 3x (3.5e-4); van Leer's harmonic mean is in between."""
    heating = {}
    for limiter in ("minmod", "van-leer", "mc"):
        state, _ = linear_flow(np.zeros((2, 2)), n=17)
        y = state.position[:, 1] - state.position[:, 1].mean()
        state.velocity[:, 0] = 10.0 * y**2
        interior = np.all(np.abs(state.position - state.position.mean(axis=0)) < 0.25, axis=1)  # full kernels
        m = bound_method({**PW, "limiter": limiter, "density": "continuity"}, 2)
        _, acc, du = rates(m, state)
        heating[limiter] = np.abs(du - np.sum(state.velocity * acc, axis=1))
        heating[limiter][~interior] = 0.0
    away = np.abs(y) > 0.15  # two lattice spacings from the extremum of v_x
    assert np.max(heating["minmod"][away]) > 0.05
    assert np.max(heating["mc"][away]) < 1e-12
    assert np.max(heating["mc"]) < 0.01 * np.max(heating["minmod"])
    assert np.max(heating["van-leer"]) < 0.5 * np.max(heating["minmod"])


@pytest.fixture(scope="module")
def standard_sod():
    problem = {**STANDARD, "n_particles": 720}
    return {order: run(problem, {**PW, "order": order}) for order in (1, 2)}


def test_sod_second_order_beats_first_order_and_method2(standard_sod):
    m2 = run({**STANDARD, "n_particles": 720}, {"name": "gsph-method2"})
    first, second = standard_sod[1], standard_sod[2]
    for field in ("density", "pressure"):
        assert second.attrs[f"L1_{field}"] < 0.85 * first.attrs[f"L1_{field}"], field
        assert second.attrs[f"L1_{field}"] < 0.85 * m2.attrs[f"L1_{field}"], field
    assert second.attrs["L1_velocity"] < m2.attrs["L1_velocity"]


def test_sod_mass_exact_and_energy_drift_small(standard_sod):
    """The rates conserve energy exactly (cloud test above); forward Euler in time does not:
    the drift is its time error, O(dt) (the waves never reach the boundary particles)."""
    ds = standard_sod[2]
    mass = ds["total_mass"].values
    assert np.max(np.abs(mass - mass[0])) < 1e-12 * mass[0]
    assert 0.0 < abs(ds.attrs["energy_drift"]) < 1e-4


@pytest.mark.slow
def test_standard_sod_converges():
    """L1(rho) 720 -> 2880 (predictor-corrector): measured 0.00311 -> 0.00251 (x1.24). Two
    N-independent errors cap the ratio (docs/reports/2026-12-paper-reproduction.md): the
    summation density of the undisturbed lattice (0.00035 of L1 on x < -0.3 at both N) and
    the start-up error of the left star state; the shock and contact errors halve."""
    coarse = run({**STANDARD, "n_particles": 720}, PW, integrator="predictor-corrector")
    fine = run({**STANDARD, "n_particles": 2880}, PW, integrator="predictor-corrector")
    assert coarse.attrs["L1_density"] / fine.attrs["L1_density"] > 1.15


def test_runs_with_every_integrator_and_density_form():
    for integrator in ("euler", "predictor-corrector"):
        for density in ("summation", "continuity"):
            cfg = {"problem": {**STANDARD, "n_particles": 200}, "method": {**PW, "density": density},
                   "integrator": {"name": integrator}, "run": {"snapshots": 2}}
            ds = framework.run(cfg, progress=False)
            assert ds.attrs["status"] == "completed", ds.attrs["message"]
            assert ds.attrs["L1_density"] < 0.02, (integrator, density)
