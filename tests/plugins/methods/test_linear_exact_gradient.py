"""The linearly exact pair-force gradient E_i^-T grad_i W_ik of gsph-pairwise and av-sph
(plugins/methods/_common.py): exact for linear fields on a disordered cloud, and the pair
forces stay antisymmetric, so momentum and total energy are conserved to round-off."""

import numpy as np
import pytest

from framework.registry import get_component
from tests.plugins.methods.test_gsph_methods import bound_method
from tests.plugins.methods.test_gsph_pairwise import cloud, rates

METHODS = [{"name": "gsph-pairwise", "gradient": "linear-exact"},
           {"name": "gsph-pairwise", "gradient": "linear-exact", "order": 1},
           {"name": "av-sph", "gradient": "linear-exact", "energy": "monaghan"}]
IDS = ["pairwise", "pairwise-order-1", "av-sph"]


def jittered_lattice(dimension, n=12, jitter=0.3, seed=3):
    """A lattice of spacing 1/n in the unit box with every particle displaced by up to
    ``jitter`` spacings, and the particles at least two kernel radii inside."""
    rng = np.random.default_rng(seed)
    line = (np.arange(n) + 0.5) / n
    x = np.stack([g.ravel() for g in np.meshgrid(*([line] * dimension), indexing="ij")], axis=1)
    x += rng.uniform(-jitter, jitter, x.shape) / n
    interior = np.all(np.abs(x - 0.5) < 0.5 - 0.3, axis=1)
    return x, interior


@pytest.mark.parametrize("dimension", [1, 2, 3])
def test_corrected_gradient_is_exact_for_linear_fields(dimension):
    """sum_k (m_k/rho_k) (q_k - q_i) E_i^-T grad_i W_ik = grad q for q = c . r + q0."""
    from framework.particles import ParticleSet

    x, interior = jittered_lattice(dimension)
    n = len(x)
    state = ParticleSet(x, np.zeros_like(x), np.full(n, 1.0 / n), 1.0, pressure=1.0)
    method = bound_method({"name": "gsph-pairwise", "gradient": "linear-exact"}, dimension)
    method.initialise(state)
    corr, used = method.correction(state)
    assert used
    c = np.array([0.3, -0.7, 1.1][:dimension])
    q = 2.0 + x @ c
    nb, f = method.neighbours, state.fields
    dw_of = get_component("kernel", "cubic-spline")().functions(dimension)[1]
    grad = np.zeros((n, dimension))
    for i in np.flatnonzero(interior):
        k = nb.indices[nb.offsets[i]:nb.offsets[i + 1]]
        s = x[k] - x[i]
        r = np.linalg.norm(s, axis=1)
        h = 0.5 * (f["smoothing_length"][i] + f["smoothing_length"][k])
        dw = np.array([dw_of.function(ri, hi, *dw_of.constants) for ri, hi in zip(r, h)])
        g = -(dw / r)[:, None] * s  # grad_i W_ik
        vol = f["mass"][k] / f["density"][k]
        raw = np.sum((vol * (q[k] - q[i]))[:, None] * g, axis=0)
        grad[i] = corr[i].T @ raw
    assert interior.sum() > 0
    assert np.allclose(grad[interior], c, rtol=0, atol=1e-12)


@pytest.mark.parametrize("method", METHODS, ids=IDS)
@pytest.mark.parametrize("dimension", [2, 3])
def test_momentum_and_energy_are_conserved(method, dimension):
    m = bound_method(method, dimension)
    state = cloud(dimension)
    dt, acc, du = rates(m, state)
    mass = state.mass
    scale = np.sum(mass[:, None] * np.abs(acc))
    assert dt > 0 and scale > 0
    assert np.all(np.abs(mass @ acc) < 1e-12 * scale)
    assert abs(mass @ du) < 1e-12 * np.sum(mass * np.abs(du))


@pytest.mark.parametrize("name", ["gsph-pairwise", "av-sph"])
def test_kernel_gradient_factor_is_removed_on_a_1d_lattice(name):
    """On a cubic-spline lattice at eta 1.2, sum_k V_k (x_k - x_i) dW/dx = 1.0224: the kernel
    gradient's forces are 2.2 % too strong; the linearly exact form divides it out (E_i = 1.0224;
    continuity density keeps rho = 1 and h = 1.2 dx exactly)."""
    from framework.particles import ParticleSet

    n = 64
    x = ((np.arange(n) + 0.5) / n)[:, None]
    state = ParticleSet(x, np.zeros_like(x), np.full(n, 1.0 / n), 1.0, pressure=1.0)
    method = bound_method({"name": name, "gradient": "linear-exact", "eta": 1.2, "density": "continuity"}, 1)
    method.initialise(state)
    corr, _ = method.correction(state)
    middle = corr[n // 2 - 4:n // 2 + 4, 0, 0]
    assert np.allclose(1.0 / middle, 1.0223765432098761, rtol=1e-6)



@pytest.mark.parametrize("name", ["gsph-pairwise", "av-sph"])
@pytest.mark.parametrize(("problem", "d", "expected"), [({"name": "sod"}, 1, "kernel"),
                                                        ({"name": "sod-2d"}, 2, "linear-exact"),
                                                        ({"name": "uniform", "dimension": 3}, 3, "linear-exact")])
def test_default_gradient_is_the_kernels_in_1d_and_linearly_exact_in_2d_and_3d(name, problem, d, expected):
    """Unset, ``gradient`` resolves per dimension; the config stores what ran, and a method bound
    without a config resolves the same way; an explicit value wins."""
    from framework.config import RunConfig

    assert RunConfig.load({"problem": problem, "method": {"name": name}}).method["gradient"] == expected
    assert bound_method({"name": name}, d).linear_exact == (expected == "linear-exact")
    explicit = RunConfig.load({"problem": problem, "method": {"name": name, "gradient": "kernel"}})
    assert explicit.method["gradient"] == "kernel"


def test_a_problem_may_set_the_gradient_a_config_leaves_unset():
    """black-hole declares the kernel gradient (method_defaults); an explicit value still wins,
    and methods without the parameter are untouched."""
    from framework.config import RunConfig

    def method(**section):
        return RunConfig.load({"problem": {"name": "black-hole"}, "method": section}).method

    assert method(name="gsph-pairwise")["gradient"] == "kernel"
    assert method(name="gsph-pairwise", gradient="linear-exact")["gradient"] == "linear-exact"
    assert "gradient" not in method(name="gsph-method2")
