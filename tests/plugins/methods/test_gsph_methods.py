"""GSPH Methods 1 and 2 and the pairwise method: Sod plateaus and the paper's claim against AV-SPH,
bitwise axes equivalence in 1D, null tests on uniform states, Galilean invariance,
mirror symmetry, the multi-D shock tube, the eigen axes and the missing-side rule."""

import numpy as np
import pytest

import framework
from framework.particles import ParticleSet
from framework.registry import get_component
from plugins.riemann.exact import waves

PAPER = {"name": "sod", "preset": "paper"}
STANDARD = {"name": "sod", "preset": "standard", "t_end": 0.15}
M1 = {"name": "gsph-method1"}
M2 = {"name": "gsph-method2"}
M2_EIGEN = {"name": "gsph-method2", "axes": "eigen"}
AV = {"name": "av-sph"}
PW = {"name": "gsph-pairwise"}


def run(problem, method, riemann=None, integrator="euler", kernel=None, **run_section):
    """One run; the paper's Euler update (31)-(33) throughout this file unless named."""
    cfg = {"problem": problem, "method": method, "integrator": {"name": integrator},
           "run": {"snapshots": 2, **run_section}}
    if kernel is not None:
        cfg["kernel"] = {"name": kernel}
    if riemann is not None:
        cfg["riemann"] = {"name": riemann}
    ds = framework.run(cfg, progress=False)
    assert ds.attrs["status"] == "completed", ds.attrs["message"]
    return ds


def final(ds, field):
    """Last snapshot of ``field`` (x component for vectors) on the fluid particles."""
    keep = ~ds["boundary"].values.astype(bool)
    values = ds[field].isel(time=-1).values[keep]
    return values[:, 0] if values.ndim == 2 else values


def plateau_values(ds, left, right, x0=0.0):
    """Density in the middle half of each star plateau and velocity in both, with the exact values."""
    wv = waves(left, right)
    t = float(ds["time"][-1])
    x, rho, v = final(ds, "position"), final(ds, "density"), final(ds, "velocity")
    tail, contact, shock = (x0 + s * t for s in (wv.left_speeds[1], wv.u_star, wv.right_speeds[0]))

    def middle(a, b):
        q = 0.25 * (b - a)
        return (x > a + q) & (x < b - q)

    left_star, right_star = middle(tail, contact), middle(contact, shock)
    return [(rho[left_star], wv.rho_star_left), (rho[right_star], wv.rho_star_right),
            (v[left_star | right_star], wv.u_star)]


# -- the paper's Sod test, 800 particles, t = 6.081 -------------------------------------------

@pytest.fixture(scope="module")
def av_paper():
    """AV-SPH as the paper ran it: cubic spline, eta 1.2, the kernel gradient."""
    return run(PAPER, {**AV, "gradient": "kernel"}, kernel="cubic-spline")


@pytest.mark.parametrize("riemann", ["exact", "hllc", "two-shock"])
def test_paper_sod_method2_plateaus_and_beats_av_sph(riemann, av_paper):
    ds = run(PAPER, M2, riemann)
    plateaus = plateau_values(ds, (1.0, 0.0, 1.0), (0.25, 0.0, 0.175))
    for (values, exact), ref in zip(plateaus, (0.54355, 0.46251, 0.67910)):
        assert exact == pytest.approx(ref, abs=1e-5)
        assert values.size > 20
        assert np.max(np.abs(values / exact - 1.0)) < 0.01
    # the paper's claim: L1(v) over the whole domain below AV-SPH's, same N and integrator
    assert ds.attrs["L1_velocity"] < av_paper.attrs["L1_velocity"]


@pytest.mark.parametrize("integrator, density", [
    ("euler", "continuity"), ("predictor-corrector", "continuity"), ("euler", "summation")])
def test_method2_with_each_integrator_and_density_form(integrator, density):
    cfg = {"problem": {**PAPER, "n_particles": 200}, "method": {**M2, "density": density},
           "integrator": {"name": integrator}, "run": {"snapshots": 2}}
    ds = framework.run(cfg, progress=False)
    assert ds.attrs["status"] == "completed", ds.attrs["message"]
    assert ds.attrs["L1_density"] < 0.012 and ds.attrs["L1_velocity"] < 0.02
    for values, exact in plateau_values(ds, (1.0, 0.0, 1.0), (0.25, 0.0, 0.175))[:2]:
        assert abs(values.mean() / exact - 1.0) < 0.02


# -- 1D identities -----------------------------------------------------------------------------

@pytest.fixture(scope="module")
def standard_runs():
    problem = {**STANDARD, "n_particles": 240}
    return {name: run(problem, method) for name, method in
            (("m1", M1), ("m2", M2), ("m2-eigen", M2_EIGEN))}


def test_1d_eigen_axes_equal_cartesian_bitwise(standard_runs):
    a, b = standard_runs["m2"], standard_runs["m2-eigen"]
    for field in ("position", "velocity", "density", "pressure", "internal_energy"):
        assert np.array_equal(a[field].values, b[field].values), field


def test_1d_method1_and_method2_agree_within_their_errors(standard_runs):
    a, b = standard_runs["m1"], standard_runs["m2"]
    for field in ("density", "velocity", "pressure"):
        diff = np.mean(np.abs(final(a, field) - final(b, field)))
        assert 0.0 < diff < min(a.attrs[f"L1_{field}"], b.attrs[f"L1_{field}"]), field


# -- null tests: uniform states in periodic boxes ---------------------------------------------

@pytest.mark.parametrize("dimension", [1, 2, 3])
@pytest.mark.parametrize("method", [AV, M1, M2, M2_EIGEN, PW], ids=["av-sph", "m1", "m2", "m2-eigen", "pairwise"])
def test_uniform_state_does_not_evolve(method, dimension):
    n = {1: 24, 2: 10, 3: 8}[dimension]  # the quintic's support 3h must fit in half the box
    dt = 1e-3
    for velocity in ((), (0.3, -0.2, 0.1)[:dimension]):
        problem = {"name": "uniform", "dimension": dimension, "n_per_axis": n, "velocity": list(velocity)}
        # compared from step 3 to step 103: SPHMethod.initialise leaves AV-SPH's h-rho
        # fixed point (summation density) at 1e-8, and each refresh contracts it ~50x
        ds = run(problem, method, dt=dt, t_end=103 * dt, snapshots=[3 * dt, 103 * dt])
        a, b = ds.isel(time=0), ds.isel(time=-1)
        v0 = np.zeros(dimension)
        v0[: len(velocity)] = velocity
        for field in ("density", "pressure", "internal_energy"):
            assert np.max(np.abs(b[field].values - a[field].values)) < 1e-12, field
        assert np.max(np.abs(b["velocity"].values - v0)) < 1e-12
        assert np.max(np.abs(b["position"].values - a["position"].values - v0 * 100 * dt)) < 1e-12


# -- invariances --------------------------------------------------------------------------------

@pytest.mark.parametrize("method", [M1, M2, PW], ids=["m1", "m2", "pairwise"])
def test_galilean_invariance(method):
    u0 = 0.7
    base = {**STANDARD, "n_particles": 240}
    boosted = {**base, "left": {"density": 1.0, "velocity": u0, "pressure": 1.0},
               "right": {"density": 0.125, "velocity": u0, "pressure": 0.1}}
    rest, moving = run(base, method), run(boosted, method)
    t = float(rest["time"][-1])
    assert np.allclose(final(moving, "position") - u0 * t, final(rest, "position"), atol=2e-3)
    for field, shift in (("density", 0.0), ("velocity", u0), ("pressure", 0.0)):
        diff = np.mean(np.abs(final(moving, field) - shift - final(rest, field)))
        assert diff < rest.attrs[f"L1_{field}"], field
        assert moving.attrs[f"L1_{field}"] < 1.1 * rest.attrs[f"L1_{field}"], field


@pytest.mark.parametrize("method", [M1, M2, PW], ids=["m1", "m2", "pairwise"])
def test_mirror_symmetry(method):
    """Paper states swapped and x -> -x: the lattice is the exact mirror image (dyadic spacings)."""
    base = {**PAPER, "n_particles": 200}
    mirror = {**base, "left": {"density": 0.25, "pressure": 0.175},
              "right": {"density": 1.0, "pressure": 1.0}}
    a, b = run(base, method), run(mirror, method)
    assert np.array_equal(a["position"].values[0, :, 0], -b["position"].values[0, ::-1, 0])
    fa, fb = a.isel(time=-1), b.isel(time=-1)
    for field, sign in (("position", -1.0), ("velocity", -1.0), ("density", 1.0), ("pressure", 1.0)):
        va, vb = fa[field].values, fb[field].values[::-1]
        scale = np.max(np.abs(va))
        assert np.max(np.abs(va - sign * vb)) < 1e-11 * scale, field
    assert np.max(np.abs(fa["velocity"].values)) > 0.6  # the waves did run


# -- the 2D shock tube --------------------------------------------------------------------------

def y_averaged(ds, rows):
    """Per-column means over the rows of a sod-2d run (fluid columns only)."""
    snap = ds.isel(time=-1)
    fluid = ~ds["boundary"].values.astype(bool).reshape(-1, rows)[:, 0]
    out = {name: snap[name].values.reshape(-1, rows).mean(axis=1)[fluid] for name in ("density", "pressure")}
    out["velocity"] = snap["velocity"].values[:, 0].reshape(-1, rows).mean(axis=1)[fluid]
    x = snap["position"].values[:, 0].reshape(-1, rows).mean(axis=1)[fluid]
    return x, out


@pytest.mark.parametrize("method,rows", [(M1, 8), (M2, 8), (M2_EIGEN, 8), (PW, 16)],
                         ids=["m1", "m2", "m2-eigen", "pairwise"])
def test_sod_2d_matches_1d(method, rows):
    """8 rows, 16 for gsph-pairwise: its quintic spline reaches 3h, and the thin gas's h
    must stay below a sixth of the periodic height."""
    from framework.metrics import error_norms

    n = 200
    one_d = run({**PAPER, "n_particles": n}, method)
    problem = {"name": "sod-2d", "preset": "paper", "n_particles": n, "rows": rows, "arrangement": "rows"}
    ds = run(problem, method)
    x, averaged = y_averaged(ds, rows)
    sod_2d = get_component("problem", "sod-2d")({k: v for k, v in problem.items() if k != "name"})
    exact = sod_2d.exact(float(ds["time"][-1]), x.reshape(-1, 1))
    err = error_norms(x, averaged, exact)
    assert err["L1_density"] < 2.0 * one_d.attrs["L1_density"]
    assert err["L1_velocity"] < 2.0 * one_d.attrs["L1_velocity"]
    v = ds["velocity"].isel(time=-1).values
    assert np.max(np.abs(v[:, 1])) < 1e-3 * np.max(np.abs(v[:, 0]))


def test_sod_2d_lattice_has_equal_masses_and_rows():
    problem = get_component("problem", "sod-2d")({"preset": "standard", "n_particles": 100, "rows": 9,
                                                  "arrangement": "rows"})
    state = problem.initial_particles()
    dx_l, dx_r, dy = problem.spacing()
    assert dy == pytest.approx(np.sqrt(dx_l * dx_r))
    m = state.mass
    assert np.ptp(m) < 0.02 * m.mean()  # equal up to the rounding of N_left, as in 1D
    y = state.position[:, 1].reshape(-1, 9)
    assert np.allclose(y, y[0]) and problem.periodic_box()[1] == pytest.approx(9 * dy)
    jittered = get_component("problem", "sod-2d")({"preset": "standard", "n_particles": 100, "rows": 9,
                                                   "arrangement": "rows", "jitter": 0.2, "seed": 3}).initial_particles()
    shift = jittered.position - state.position
    assert np.all(shift[state.fixed] == 0.0) and 0.0 < np.max(np.abs(shift[:, 1])) <= 0.2 * dy


# -- building blocks ----------------------------------------------------------------------------

def bound_method(method, dimension, riemann="hllc"):
    cls = get_component("method", method["name"])
    m = cls({k: v for k, v in method.items() if k != "name"})
    m.bind(dimension, get_component("kernel", "cubic-spline")(), get_component("riemann", riemann)(), 1.4)
    m.set_box(np.zeros(dimension))
    return m


def linear_flow(gradient, n=9, spacing=0.1):
    """A lattice in [0, n spacing]^d with v = gradient . (x - centre); rho = p = 1."""
    d = gradient.shape[0]
    line = (np.arange(n) + 0.5) * spacing
    x = np.stack([g.ravel() for g in np.meshgrid(*([line] * d), indexing="ij")], axis=1)
    centre = 0.5 * n * spacing
    state = ParticleSet(x, (x - centre) @ gradient.T, spacing**d, 1.0, pressure=1.0)
    interior = np.all(np.abs(x - centre) < 0.5 * n * spacing - 2.5 * spacing, axis=1)
    return state, interior


def rotation(d, seed=1):
    q, _ = np.linalg.qr(np.random.default_rng(seed).normal(size=(d, d)))
    return q


@pytest.mark.parametrize("dimension", [2, 3])
def test_eigen_axes_are_strain_eigenvectors(dimension):
    method = bound_method(M2_EIGEN, dimension)
    q = rotation(dimension)
    eigenvalues = np.array([1.5, -0.5, -2.0][:dimension])
    antisymmetric = np.zeros((dimension, dimension))
    antisymmetric[0, 1], antisymmetric[1, 0] = 0.7, -0.7  # rotation must not change the axes
    state, interior = linear_flow(q @ np.diag(eigenvalues) @ q.T + antisymmetric)
    method.initialise(state)
    axes = method.frames(state)
    for i in np.flatnonzero(interior):
        for s in range(dimension):
            expected = q[:, s] * np.sign(q[np.argmax(np.abs(q[:, s])), s])  # largest component > 0
            assert np.allclose(axes[i, s], expected, atol=1e-8)


@pytest.mark.parametrize("dimension", [2, 3])
def test_eigen_axes_fall_back_to_cartesian(dimension):
    method = bound_method(M2_EIGEN, dimension)
    rot = np.zeros((dimension, dimension))
    rot[0, 1], rot[1, 0] = 1.0, -1.0
    for gradient in (np.zeros((dimension, dimension)), -0.8 * np.eye(dimension), rot):
        state, interior = linear_flow(gradient)
        method.initialise(state)
        axes = method.frames(state)
        assert np.array_equal(axes[interior], np.broadcast_to(np.eye(dimension), axes[interior].shape))


def test_eigen_axes_3d_single_degenerate_pair():
    method = bound_method(M2_EIGEN, 3)
    q = rotation(3, seed=4)
    state, interior = linear_flow(q @ np.diag([-2.0, 0.5, 0.5]) @ q.T)
    method.initialise(state)
    axes = method.frames(state)[interior]
    n = q[:, 0] * np.sign(q[np.argmax(np.abs(q[:, 0])), 0])
    assert np.allclose(axes[:, 2], n, atol=1e-8)  # the distinct (smallest) eigenvalue comes last
    for frame in axes:
        assert np.allclose(frame @ frame.T, np.eye(3), atol=1e-12)


def test_divergence_of_a_linear_flow_on_an_anisotropic_lattice():
    """v = (a x, 0) with equal rho and p, on a lattice with dx/dy = 1/2 (sod-2d's left side).

    Method 2: u* = (u_L + u_R)/2 exactly for equal (rho, p), so (39) gives div v = a exactly.
    Method 1 splits the divergence over the axes (28): for a linear flow each axis q gives
    a sum_ah W e_q^2 r e_x^2 / sum_ah W e_q^2 r, which adds up to a only for an isotropic
    neighbourhood: here to 1.0502 a (the paper's method; docs/theory.md).
    """
    a, dx, dy, n = 0.3, 0.05, 0.1, 15
    grid = np.meshgrid((np.arange(n) - n // 2) * dx, (np.arange(n) - n // 2) * dy, indexing="ij")
    x = np.stack([g.ravel() for g in grid], axis=1)
    velocity = np.stack([a * x[:, 0], np.zeros(len(x))], axis=1)
    centre = np.flatnonzero(np.all(x == 0.0, axis=1))[0]
    h = 1.2 * np.sqrt(dx * dy)
    s = x - x[centre]
    r = np.hypot(s[:, 0], s[:, 1])
    near = (r > 0) & (r < 2 * h)
    w = get_component("kernel", "cubic-spline")().w(r[near], h, 2)
    e = s[near] / r[near, None]
    split = sum(np.sum((w * e[:, q] ** 2 * r[near] * e[:, 0] ** 2)[e[:, q] > 0])
                / np.sum((w * e[:, q] ** 2 * r[near])[e[:, q] > 0]) for q in range(2))
    assert split == pytest.approx(1.0502, abs=1e-4)
    for method, expected in ((M2, a), (M1, a * split)):
        m = bound_method(method, 2)
        state = ParticleSet(x, velocity, dx * dy, 1.0, pressure=1.0)
        m.initialise(state)
        state.require_rates(m.evolved)
        m.derivatives(state)
        div_v = -state.rates["density"][centre] / state.density[centre]
        assert div_v == pytest.approx(expected, rel=1e-10), method["name"]


def test_jacobi_matches_numpy():
    from plugins.methods.gsph.base import jacobi_eigen3

    rng = np.random.default_rng(7)
    for _ in range(20):
        b = rng.normal(size=(3, 3))
        a = b + b.T
        work, vec = a.copy(), np.empty((3, 3))
        jacobi_eigen3(work, vec)
        assert np.allclose(np.sort(np.diag(work)), np.linalg.eigvalsh(a), atol=1e-12)
        assert np.allclose(a @ vec, vec * np.diag(work), atol=1e-12)


@pytest.mark.parametrize("method", [M1, M2], ids=["m1", "m2"])
def test_missing_side_and_time_step_on_an_open_chain(method):
    """An open uniform chain: the end particles have one side only, a lone particle none."""
    dx, eta, gamma = 0.1, 1.2, 1.4
    m = bound_method(method, 1)
    x = np.concatenate([np.arange(10) * dx, [5.0]])
    state = ParticleSet(x, np.zeros(11), dx, 1.0, pressure=1.0)
    m.initialise(state)
    state.require_rates(m.evolved)
    dt = m.derivatives(state)
    for name in ("velocity", "total_energy", "density"):
        assert np.all(state.rates[name] == 0.0) and np.all(np.isfinite(state.rates[name])), name
    c = np.sqrt(gamma)
    if method is M1:  # (34): nearest neighbour distance / 2 over C
        assert dt == pytest.approx(0.5 * dx / c, rel=1e-12)
    else:  # (42) with (38): the second particle has one neighbour behind (at dx), two ahead
        w = get_component("kernel", "cubic-spline")().w(np.array([dx, 2 * dx]), eta * dx, 1)
        dx_ahead = (w @ np.array([dx, 2 * dx])) / w.sum()
        assert dt == pytest.approx(0.5 * (dx + dx_ahead) / c, rel=1e-12)


# -- slow: convergence, the standard Sod table, every solver ------------------------------------

@pytest.mark.slow
@pytest.mark.parametrize("method", [M1, M2, M2_EIGEN], ids=["m1", "m2", "m2-eigen"])
def test_standard_sod_converges(method):
    coarse = run({**STANDARD, "n_particles": 720}, method)
    fine = run({**STANDARD, "n_particles": 2880}, method)
    assert coarse.attrs["L1_density"] / fine.attrs["L1_density"] > 1.7


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="measured: AV-SPH L1(rho) 0.0077 at N = 720, 0.0078 at 2880; "
                   "an N-independent density bump at the rarefaction head and the summation-density "
                   "offset of the lattice dominate")
def test_standard_sod_converges_av_sph():
    coarse = run({**STANDARD, "n_particles": 720}, AV)
    fine = run({**STANDARD, "n_particles": 2880}, AV)
    assert coarse.attrs["L1_density"] / fine.attrs["L1_density"] > 1.7


@pytest.mark.slow
@pytest.mark.parametrize("riemann", ["exact", "hllc", "hll", "two-shock", "pvrs", "trrs"])
@pytest.mark.parametrize("method", [M1, M2], ids=["m1", "m2"])
def test_every_solver_gives_the_paper_plateaus(method, riemann):
    ds = run({**PAPER, "n_particles": 400}, method, riemann)
    for values, exact in plateau_values(ds, (1.0, 0.0, 1.0), (0.25, 0.0, 0.175)):
        assert np.max(np.abs(values / exact - 1.0)) < 0.02
