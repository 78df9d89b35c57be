"""The black-hole accretion problem, simulated: inflow lattice, buffer
rings, sinks, gravity, diagnostics and the bookkeeping of particles entering and leaving.

The reference values come from the analytic solution (``problems.black_hole.analytic``)
through its public functions, or from integrals computed here with scipy, never from
the problem's own tables.
"""

import json
import math
import subprocess
import sys

import numpy as np
import pytest
from scipy.integrate import quad, solve_ivp

from problems.black_hole import (
    BlackHole,
    BlackHoleParams,
    measure_shock_radius,
    potential,
    sector_azimuth,
    steepest_jump_radius,
    summary,
)
from problems.black_hole.analytic import solve
from tests.conftest import ROOT

LAM, E, GAMMA, R_B = 1.9, 0.003, 4.0 / 3.0, 50.0

#: the discretisation these runs were measured with (cubic spline, eta 1.2, kernel gradient):
#: the sector images reach two supports of 2h, and the numbers below are for it
PAPER_KERNEL = {"kernel": {"name": "cubic-spline"}}
PAPER_GRADIENT = {"gradient": "kernel"}


@pytest.fixture(scope="module")
def analytic():
    return solve(E, LAM, GAMMA, r_ref=R_B, sigma_ref=1.0)


def make(**params):
    return BlackHole(BlackHoleParams(**{"n_azimuth": 32, **params}))


def radius(x):
    return np.hypot(x[:, 0], x[:, 1])


# ----------------------------------------------------------------------------- parameters
def test_import_does_not_load_scipy_xarray_or_matplotlib():
    code = ("import sys, problems.black_hole, problems.black_hole.plots; "
            "print(sorted(m for m in ('scipy', 'xarray', 'matplotlib', 'numba') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, check=True)
    assert out.stdout.strip() == "[]"


def test_presets_fill_unset_fields_and_explicit_values_win():
    fast, paper = BlackHoleParams(), BlackHoleParams(preset="paper")
    assert fast.n_azimuth < paper.n_azimuth
    assert fast.t_end > 0 and paper.t_end >= fast.t_end
    assert BlackHoleParams(preset="paper", n_azimuth=40).n_azimuth == 40
    assert (fast.gamma, fast.angular_momentum, fast.energy, fast.r_inject) == pytest.approx((GAMMA, LAM, E, R_B))
    assert fast.r_absorb < 2.2198


@pytest.mark.parametrize("bad, message", [
    ({"r_absorb": 60.0}, "smaller than r_inject"),
    ({"preset": "huge"}, "preset"),
    ({"initial": "full"}, "initial"),
    ({"n_azimuth": 4}, "n_azimuth"),
    ({"n_azimuth": 60, "sectors": 8}, "multiple of sectors"),
    ({"sectors": 0}, "sectors"),
    ({"unknown": 1}, "unknown"),
])
def test_bad_parameters_are_refused(bad, message):
    with pytest.raises(ValueError, match=message):
        BlackHoleParams(**bad)


def test_sink_outside_the_inner_sonic_point_is_refused():
    with pytest.raises(ValueError, match="inner sonic point"):
        make(r_absorb=3.0).initial_particles()


# ----------------------------------------------------------------------------- inflow lattice
def test_injected_rings_carry_the_analytic_mass_rate(analytic):
    prob = make(initial="empty")
    state = prob.initial_particles()
    static = prob.static_variables()
    m = state.mass
    assert np.all(m == m[0])
    n = prob.params.n_azimuth
    period = float(static["ring_period"][1])
    # one ring of n particles per period; rate against the analytic 2 pi r Sigma v at r_b
    assert n * m[0] / period == pytest.approx(float(analytic.mass_flux(R_B, "outer")), rel=1e-12)
    # the lattice near r_b has the analytic surface density: m = Sigma ds dr with dr = v T
    ds = 2 * np.pi * R_B / n
    dr = float(analytic.radial_velocity(R_B, "outer")) * period
    assert m[0] / (ds * dr) == pytest.approx(1.0, rel=1e-12)
    # one fluid ring at r_b, the buffer rings outside, evenly spaced in azimuth
    fluid = ~state.fixed
    assert fluid.sum() == n and np.allclose(radius(state.position[fluid]), R_B)
    theta = np.sort(np.arctan2(state.position[fluid, 1], state.position[fluid, 0]))
    assert np.allclose(np.diff(theta), 2 * np.pi / n)
    assert state.fixed.sum() == prob.params.buffer_rings * n
    assert radius(state.position[state.fixed]).min() > R_B


def test_injected_state_is_the_supersonic_branch(analytic):
    prob = make(initial="empty")
    state = prob.initial_particles()
    x, v = state.position, state.velocity
    r = radius(x)
    v_in = -np.sum(x * v, axis=1) / r
    lam = x[:, 0] * v[:, 1] - x[:, 1] * v[:, 0]
    a = np.sqrt(GAMMA * state.pressure / state.density)
    assert v_in == pytest.approx(analytic.radial_velocity(r, "outer"), rel=1e-6)
    assert a == pytest.approx(analytic.sound_speed(r, "outer"), rel=1e-6)
    assert state.density == pytest.approx(analytic.density(r, "outer"), rel=1e-6)
    assert lam == pytest.approx(LAM, rel=1e-12)
    assert (v_in / a)[~state.fixed] == pytest.approx(3.1213, abs=1e-4)  # at r_b = 50
    assert state.internal_energy == pytest.approx(state.pressure / ((GAMMA - 1) * state.density), rel=1e-12)


@pytest.mark.parametrize("initial", ["pre-shock", "shocked"])
def test_initial_fill_holds_the_analytic_mass(analytic, initial):
    """k rings from the innermost one to r_b span (k - 1) periods of inflow: their mass less
    one ring is int 2 pi r Sigma dr over that range (a check of the ring trajectories)."""
    prob = make(initial=initial)
    state = prob.initial_particles()
    fluid = ~state.fixed
    r = radius(state.position[fluid])
    assert r.min() > prob.params.r_absorb
    if initial == "shocked":
        sigma = lambda s: float(analytic.profile(s).density[0])  # noqa: E731
        points = [analytic.shock_radius]
    else:
        sigma = lambda s: float(analytic.density(s, "outer"))  # noqa: E731
        points = None
    expected = quad(lambda s: 2 * np.pi * s * sigma(s), r.min(), R_B, points=points, limit=200)[0]
    ring = prob.params.n_azimuth * state.mass[0]
    assert state.mass[fluid].sum() - ring == pytest.approx(expected, abs=1e-3 * ring)
    # and the state of each particle is the analytic one at its radius
    profile = analytic.profile(r) if initial == "shocked" else None
    rho_ref = profile.density if profile is not None else analytic.density(r, "outer")
    assert state.density[fluid] == pytest.approx(rho_ref, rel=1e-5)


def test_buffer_rings_follow_the_analytic_trajectory(analytic):
    """Between steps the buffer particles sit on dr/dt = -v(r), dtheta/dt = lambda / r^2."""
    prob = make(initial="empty")
    state = prob.initial_particles()
    state.require("smoothing_length", "sound_speed", "total_energy")
    state.smoothing_length[:] = 1.2 * np.sqrt(state.mass / state.density)
    ids = state.ids[state.fixed]
    start = state.position[state.fixed].copy()
    t = 0.37 * float(prob.static_variables()["ring_period"][1])
    prob.after_step(state, t)
    where = np.searchsorted(state.ids, ids)
    end = state.position[where]

    def rhs(_, y):
        r = y[0]
        return [-float(analytic.radial_velocity(r, "outer")), LAM / r**2]

    for k in range(0, ids.size, 7):
        r0, th0 = np.hypot(*start[k]), np.arctan2(start[k, 1], start[k, 0])
        sol = solve_ivp(rhs, (0, t), [r0, th0], rtol=1e-10, atol=1e-12)
        r1, th1 = sol.y[0, -1], sol.y[1, -1]
        assert np.hypot(*end[k]) == pytest.approx(r1, rel=2e-6)
        assert np.angle(np.exp(1j * (np.arctan2(end[k, 1], end[k, 0]) - th1))) == pytest.approx(0, abs=2e-6)
    # the buffer state is the analytic one where it now is, h scales as (m/rho)^(1/2)
    r = radius(end)
    assert state.density[where] == pytest.approx(analytic.density(r, "outer"), rel=1e-5)
    assert state.smoothing_length[where] == pytest.approx(1.2 * np.sqrt(state.mass[where] / state.density[where]))


def test_rings_turn_into_fluid_at_r_b_and_the_buffer_is_refilled():
    prob = make(initial="empty")
    state = prob.initial_particles()
    state.require("smoothing_length", "sound_speed", "total_energy")
    state.smoothing_length[:] = 1.2 * np.sqrt(state.mass / state.density)
    n, nb = prob.params.n_azimuth, prob.params.buffer_rings
    period = float(prob.static_variables()["ring_period"][1])
    assert prob.after_step(state, 0.999 * period)  # nothing crossed yet, but the buffer moved
    assert prob.counters["n_injected"] == n
    first_new = state.next_id
    assert prob.after_step(state, 1.0 * period)  # ring 1 crosses r_b, ring nb + 1 is created
    assert prob.counters["n_injected"] == 2 * n
    assert (~state.fixed).sum() == 2 * n and state.fixed.sum() == nb * n
    assert state.next_id == first_new + n and set(state.ids[state.fixed]) >= set(range(first_new, first_new + n))
    assert radius(state.position[~state.fixed]).max() <= R_B * (1 + 1e-12)
    assert radius(state.position[state.fixed]).min() > R_B
    for k in range(2, 6):  # several periods at once: every ring enters exactly once
        prob.after_step(state, k * period)
    assert prob.counters["n_injected"] == 6 * n and state.fixed.sum() == nb * n
    assert len(np.unique(state.ids)) == len(state)


def test_sinks_count_particles_and_ghosts_leave_after_their_layer():
    prob = make(initial="pre-shock")
    state = prob.initial_particles()
    state.require("smoothing_length", "sound_speed", "total_energy")
    state.smoothing_length[:] = 0.2
    fluid = np.nonzero(~state.fixed)[0]
    inner, outer = fluid[0], fluid[1]
    state.position[inner] = [1.95, 0.0]
    state.velocity[inner] = [-0.2, 0.95]  # inward 0.2, lambda = 1.95 * 0.95
    state.position[outer] = [0.0, prob.inflow.r_out + 1.0]
    ghost, escaped = int(state.ids[inner]), int(state.ids[outer])
    n_before, m = len(state), state.mass[0]
    assert prob.after_step(state, 1e-3)
    assert prob.counters["n_absorbed"] == 1 and prob.counters["n_outflow"] == 1
    assert prob.masses["absorbed_mass"] == pytest.approx(m) and prob.masses["outflow_mass"] == pytest.approx(m)
    assert escaped not in state.ids and len(state) == n_before - 1
    g = int(np.searchsorted(state.ids, ghost))
    assert state.ids[g] == ghost and state.fixed[g]  # a ghost: no longer fluid, still a neighbour
    kinds = prob.snapshot_variables(state, 1e-3)["particle_kind"][1]
    assert kinds[g] == 2 and prob.snapshot_variables(state, 1e-3)["n_fluid"][1] == (~state.fixed).sum()
    # it falls at its exit radial speed and keeps its angular momentum ...
    prob.after_step(state, 1.0)
    g = int(np.searchsorted(state.ids, ghost))
    x, v = state.position[g], state.velocity[g]
    assert np.hypot(*x) == pytest.approx(1.95 - 0.2 * (1.0 - 1e-3), rel=1e-9)
    assert x[0] * v[1] - x[1] * v[0] == pytest.approx(1.95 * 0.95, rel=1e-12)
    # ... and is deleted once it is sink_layer = 2 smoothing lengths inside r_absorb
    prob.after_step(state, 2.6)
    assert ghost not in state.ids
    assert prob.counters["n_absorbed"] == 1  # counted once, when it was absorbed


def test_reflecting_wall_before_the_sink_opens():
    prob = make(initial="pre-shock", absorb_from=10.0)
    state = prob.initial_particles()
    state.require("smoothing_length", "sound_speed", "total_energy")
    i = np.nonzero(~state.fixed)[0][0]
    state.position[i] = [1.8, 0.0]
    state.velocity[i] = [-0.3, 0.2]
    n = len(state)
    prob.after_step(state, 1.0)
    assert len(state) == n and prob.counters["n_absorbed"] == 0
    assert state.position[i] == pytest.approx([2.2, 0.0]) and state.velocity[i] == pytest.approx([0.3, 0.2])


# ----------------------------------------------------------------------------- gravity
@pytest.mark.parametrize("split_aspect", [1.0, 1.5, 2.0])
def test_split_radii_are_where_the_analytic_lattice_is_too_long(analytic, split_aspect):
    """r_g is where the ring lattice of the analytic shocked flow, v T radially by 2 pi r / N
    in azimuth, is split_aspect 2^g times longer radially (the first ring after a split
    is 2^g times closer)."""
    prob = make(initial="shocked", split_aspect=split_aspect)
    n = prob.params.n_azimuth
    v_b = float(analytic.radial_velocity(R_B, "outer"))
    period = math.sqrt(3.0) / 2.0 * (2.0 * math.pi * R_B / n) / v_b

    def aspect(r):
        return float(analytic.radial_velocity(r, "inner")) * period * n / (2.0 * math.pi * r)

    radii = prob.split_radii
    assert radii.size >= 3 and np.all(np.diff(radii) < 0) and radii[-1] > 2.0 and radii[0] < analytic.shock_radius
    for g, r in enumerate(radii):
        assert aspect(r) == pytest.approx(split_aspect * 2.0**g, rel=0.01)
    assert aspect(2.0) < split_aspect * 2.0**radii.size  # no further generation before the sink
    assert make(initial="shocked").split_radii.size == 0  # the fast preset does not split


def test_split_halves_particles_and_conserves_mass_and_angular_momentum(analytic):
    prob = make(initial="shocked", preset="paper", n_azimuth=32)
    state = prob.initial_particles()
    state.require("smoothing_length", "sound_speed", "total_energy")
    state.smoothing_length[:] = 1.2 * np.sqrt(state.mass / state.density)
    x, v, m = state.position, state.velocity, state.mass
    r = radius(x)
    parents = ~state.fixed & (r < prob.split_radii[0]) & (r > 2.0)
    assert parents.sum() >= 32
    before = {"n": len(state), "mass": m.sum(), "L": np.sum(m * (x[:, 0] * v[:, 1] - x[:, 1] * v[:, 0])),
              "parent_ids": set(state.ids[parents]), "next": state.next_id, "r": r[parents], "m": m[parents].copy(),
              "lam": (x[parents, 0] * v[parents, 1] - x[parents, 1] * v[parents, 0]),
              "e": state.internal_energy[parents].copy()}
    assert prob.after_step(state, 1e-6)
    k = int(parents.sum())
    x, v, m = state.position, state.velocity, state.mass
    assert len(state) == before["n"] + k and prob.counters["n_split"] == k
    assert m.sum() == pytest.approx(before["mass"], rel=1e-14)
    lam = x[:, 0] * v[:, 1] - x[:, 1] * v[:, 0]
    assert np.sum(m * lam) == pytest.approx(before["L"], rel=1e-12)
    new = state.ids >= before["next"]
    assert new.sum() == 2 * k and not state.fixed[new].any()
    assert before["parent_ids"].isdisjoint(state.ids)  # the parents are gone, the children are new
    snap = prob.snapshot_variables(state, 1e-6)
    assert snap["n_injected"][1] - snap["n_removed"][1] == snap["n_fluid"][1] == (~state.fixed).sum()
    # children: half the mass, the parent's lambda and internal energy, a quarter of the
    # analytic ring spacing inside and outside the parent along its radius
    order = np.argsort(before["r"])
    r_c = radius(x[new]).reshape(2, k)
    assert np.allclose(m[new], np.tile(before["m"] / 2, 2))
    assert np.allclose(np.sort(lam[new].reshape(2, k).mean(axis=0)), np.sort(before["lam"]), rtol=1e-12)
    assert np.allclose(np.sort(state.internal_energy[new][:k]), np.sort(before["e"]))
    period = float(prob.static_variables()["ring_period"][1])
    spacing = np.sort(analytic.radial_velocity(before["r"], "inner") * period)
    assert np.allclose(np.sort(r_c[1] - r_c[0]), spacing / 2, rtol=1e-3)
    assert np.allclose(np.sort(r_c.mean(axis=0)), before["r"][order], rtol=1e-12)
    assert np.allclose(state.smoothing_length[new], 1.2 * np.sqrt(m[new] / state.density[new]))


def test_paczynski_wiita_gravity_is_a_source_on_fluid_only():
    from framework.particles import ParticleSet

    x = np.array([[3.0, 4.0], [0.0, -2.5], [10.0, 0.0]])
    v = np.array([[0.1, -0.2], [0.3, 0.05], [1.0, 1.0]])
    state = ParticleSet(x, v, 1.0, 1.0, pressure=1.0, fixed=[False, False, True])
    state.require("total_energy")
    state.require_rates(("position", "velocity", "total_energy"))
    make().add_sources(state)
    r = radius(x)
    g = -0.5 / (r - 1.0) ** 2  # -dphi/dr, phi = -1/(2(r-1))
    expected = g[:, None] * x / r[:, None]
    expected[2] = 0.0
    assert state.rates["velocity"] == pytest.approx(expected, rel=1e-14)
    assert state.rates["total_energy"] == pytest.approx(np.sum(expected * v, axis=1), rel=1e-14)
    # -grad phi by finite differences of the potential
    eps = 1e-6
    fd = -(potential(5.0 + eps) - potential(5.0 - eps)) / (2 * eps)
    assert fd == pytest.approx(g[0], rel=1e-8)


# ----------------------------------------------------------------------------- diagnostics
def test_shock_radius_estimators_on_a_known_profile():
    r = np.linspace(2, 50, 49)
    mach = np.where(r < 14.5, 0.3, 5.0)
    mach[np.r_[3, 40]] = np.nan  # empty bins are skipped
    got = measure_shock_radius(r, mach)
    assert got == pytest.approx(14.0 + (1 - 0.3) / (5.0 - 0.3))
    assert steepest_jump_radius(r, mach) == pytest.approx(14.5)
    assert math.isnan(measure_shock_radius(r, np.full(r.size, 3.0)))  # never subsonic: no shock
    inner_sonic = np.where(r < 4, 2.0, np.where(r < 20, 0.3, 4.0))  # only the outer crossing counts
    assert measure_shock_radius(r, inner_sonic) == pytest.approx(19.0 + 0.7 / 3.7)
    edge_noise = np.where(r < 3, 0.5, 4.0)  # subsonic only next to the sink: not a shock
    assert measure_shock_radius(r, edge_noise) == pytest.approx(2.0 + 0.5 / 3.5)
    assert math.isnan(measure_shock_radius(r, edge_noise, r_min=2.2198))


def test_azimuthal_modes_measure_the_post_shock_asymmetry(analytic):
    """A_k = |sum m exp(i k theta)| / sum m between the inner sonic point and the shock:
    0 for an axisymmetric ring, eps / 2 for masses m (1 + eps cos k theta); particles
    outside the post-shock zone do not count."""
    problem = make()
    theta = np.linspace(0.0, 2.0 * np.pi, 96, endpoint=False)
    ring = np.stack([8.0 * np.cos(theta), 8.0 * np.sin(theta)], axis=1)
    outside = np.array([[30.0, 0.0], [0.0, 1.5]])  # pre-shock, and inside the sonic point
    x = np.concatenate([ring, outside])
    for k, eps in ((1, 0.01), (3, 0.2)):
        m = np.concatenate([1.0 + eps * np.cos(k * theta + 0.3), [50.0, 50.0]])
        amplitude = problem.azimuthal_modes(x, m, radius(x))
        expected = np.zeros(4)
        expected[k - 1] = eps / 2
        assert np.allclose(amplitude, expected, atol=1e-14)
    assert analytic.inner_sonic < 8.0 < analytic.shock_radius < 30.0


# ----------------------------------------------------------------------------- runs
FAST_T_END = 500.0  # the fast preset's


@pytest.fixture(scope="module")
def steady_run():
    """The fast preset (pre-shock start) with GSPH Method 2: the shock-free supersonic
    branch is a steady solution, so mass, flux and particle counts must settle."""
    import framework

    cfg = {"problem": {"name": "black-hole", "preset": "fast", "sink_layer": 0.0}, "method": {"name": "gsph-method2"},
           "integrator": {"name": "predictor-corrector"}, "run": {"snapshots": 51}}
    return framework.run(cfg, progress=False)


@pytest.fixture(scope="module")
def inviscid_run():
    """Control: SPH with its artificial viscosity off is reversible, so on the smooth
    inflow it tests the set-up itself (gravity, injection, buffer, sink)."""
    import framework

    cfg = {"problem": {"name": "black-hole", "preset": "fast"},
           "method": {"name": "av-sph", "alpha": 0.0, "beta": 0.0, "energy": "monaghan", **PAPER_GRADIENT}, **PAPER_KERNEL,
           "integrator": {"name": "predictor-corrector"}, "run": {"snapshots": 51}}
    return framework.run(cfg, progress=False)


def test_run_output_schema(steady_run):
    ds = steady_run
    assert ds.attrs["status"] == "completed", ds.attrs["message"]
    assert float(ds["time"][-1]) == pytest.approx(FAST_T_END)
    assert ds["radius"].dims == ("radius",) and ds["mach_profile"].dims == ("time", "radius")
    assert ds["enclosed_mass"].dims == ("time", "radius_edge")
    assert ds["radial_mach"].dims == ds["particle_kind"].dims == ("time", "particle")
    for name in ("mach_profile", "angular_momentum_profile", "surface_density_profile", "mass_flux_profile",
                 "bernoulli_profile", "shock_radius", "n_injected", "n_removed", "analytic_mach",
                 "analytic_angular_momentum", "analytic_shock_radius"):
        assert ds[name].attrs["units"] and ds[name].attrs["long_name"], name
    assert float(ds["analytic_shock_radius"]) == pytest.approx(14.6804, abs=1e-3)
    assert ds["azimuthal_mode_amplitude"].dims == ("time", "azimuthal_mode")
    assert list(ds["azimuthal_mode"].values) == [1, 2, 3, 4]
    # the lattice and the set-up are symmetric under rotation by 2 pi / N, Method 2's
    # Cartesian axes only under rotation by pi / 2: k = 1-3 stay at round-off, k = 4 grows
    amplitude = ds["azimuthal_mode_amplitude"].values
    assert np.nanmax(amplitude[:, :3]) < 1e-12 and np.nanmax(amplitude[:, 3]) > 1e-3


def test_bookkeeping_injected_minus_removed_is_active(steady_run):
    ds = steady_run
    present = np.isfinite(ds["density"].values)
    fluid = present & (ds["particle_kind"].values == 0)
    counted = ds["n_injected"].values - ds["n_removed"].values
    assert np.array_equal(counted, fluid.sum(axis=1))
    assert np.array_equal(ds["n_fluid"].values, fluid.sum(axis=1))
    assert ds["n_removed"].values[-1] > 0 and ds["n_injected"].values[-1] > ds["n_injected"].values[0]
    # every id appears over one unbroken range of snapshots: NaN before arrival, NaN after removal
    seen = present.any(axis=0)
    first = np.argmax(present, axis=0)
    last = present.shape[0] - 1 - np.argmax(present[::-1], axis=0)
    assert np.array_equal(present.sum(axis=0)[seen], (last - first + 1)[seen])
    # and passes fluid -> ghost only, never back; buffer -> fluid only
    kind = np.where(present, ds["particle_kind"].values, np.nan)
    steps = np.diff(kind, axis=0)
    assert np.all(np.isnan(steps) | np.isin(steps, (0.0, 2.0, -1.0)))
    # injected mass grows by one ring per period; mass bookkeeping closes
    m = float(ds["particle_mass"])
    assert np.allclose(ds["fluid_mass"].values, m * ds["n_fluid"].values)
    assert np.allclose(ds["injected_mass"].values - ds["absorbed_mass"].values - ds["outflow_mass"].values,
                       ds["fluid_mass"].values)
    period = float(ds["ring_period"])
    n = json.loads(ds.attrs["config"])["problem"]["n_azimuth"]
    rings = (ds["n_injected"].values - ds["n_injected"].values[0]) / n
    assert np.array_equal(rings, np.floor(ds["time"].values / period + 1e-9))


def test_particles_are_absorbed_at_the_sink(steady_run):
    """Every fluid particle that leaves (becomes a ghost or disappears) was falling in and
    could reach r_absorb before the next snapshot."""
    ds = steady_run
    kind = np.where(np.isfinite(ds["density"].values), ds["particle_kind"].values, -1.0)
    k, p = np.nonzero((kind[:-1] == 0) & (kind[1:] != 0))
    assert k.size > 0
    x = ds["position"].values[k, p]
    r = radius(x)
    v_in = -np.sum(x * ds["velocity"].values[k, p], axis=1) / r
    dt = np.diff(ds["time"].values)[k]
    assert np.all(v_in > 0) and np.all(r - 2.0 * v_in * dt < 2.0)
    assert ds["n_outflow"].values[-1] == 0
    ghosts = kind[1:][k, p] == 2
    assert np.all(radius(ds["position"].values[k + 1, p][ghosts]) < 2.0)


def test_steady_inflow_has_a_flat_mass_flux_and_steady_mass(steady_run, analytic):
    s = summary(steady_run, fraction=0.5)
    assert s["bookkeeping_residual"] == 0
    assert s["mass_flux_max_deviation"] < 0.05
    assert abs(s["fluid_mass_drift"]) < 0.05
    # the fluid mass settles near the analytic mass of the supersonic branch inside r_b
    expected = quad(lambda r: 2 * np.pi * r * float(analytic.density(r, "outer")), 2.0, R_B, limit=200)[0]
    fm = steady_run["fluid_mass"].values[steady_run["time"].values >= FAST_T_END / 2]
    assert np.mean(fm) == pytest.approx(expected, rel=0.05)
    assert np.all(np.isnan(steady_run["shock_radius"].values[-5:]))  # no shock in the shock-free state


def test_inviscid_control_keeps_the_analytic_branch(inviscid_run, analytic):
    """lambda and E conserved along the supersonic inflow and M(r) on the analytic branch,
    time-averaged over the second half, wherever a bin has particles (r > 3).

    Measured at N = 64: lambda within 0.25 %, M within 7 % (3 % beyond r = 12), E within
    5 % of |phi(r)| (SPH's pressure-force error on the strongly anisotropic ring lattice
    of the supersonic inflow). A wrong gravity would miss E by order |phi| itself."""
    ds = inviscid_run
    assert ds.attrs["status"] == "completed", ds.attrs["message"]
    late = ds["time"].values >= FAST_T_END / 2
    rc = ds["radius"].values
    with np.errstate(all="ignore"):
        lam = np.nanmean(ds["angular_momentum_profile"].values[late], axis=0)
        bern = np.nanmean(ds["bernoulli_profile"].values[late], axis=0)
        mach = np.nanmean(ds["mach_profile"].values[late], axis=0)
    ok = np.isfinite(mach) & (rc > 3.0) & (rc < 48.0)
    assert ok.sum() >= 20
    assert np.max(np.abs(lam[ok] / LAM - 1)) < 0.005
    assert np.max(np.abs(bern[ok] - E) / np.abs(potential(rc[ok]))) < 0.10
    ratio = mach[ok] / analytic.mach(rc[ok], "outer") - 1
    assert np.max(np.abs(ratio)) < 0.10
    assert np.max(np.abs(ratio[rc[ok] > 12.0])) < 0.03
    s = summary(ds, fraction=0.5)
    assert s["mass_flux_max_deviation"] < 0.05 and s["bookkeeping_residual"] == 0


def test_figures_are_drawn(steady_run, tmp_path):
    pytest.importorskip("matplotlib")
    from problems.black_hole.plots import save_figures

    paths = save_figures({"gsph-method2": steady_run}, tmp_path)
    assert len(paths) == 3 and all(p.stat().st_size > 10_000 for p in paths)


def test_empty_start_fills_from_r_b_along_the_inflow(analytic):
    """From `empty`, the first ring (the gas front) falls on the analytic trajectory: at t it
    is where dr/dt = -v(r) from r_b puts it (a front into vacuum runs a little ahead)."""
    import framework

    t_end = 120.0
    ds = framework.run({"problem": {"name": "black-hole", "preset": "fast", "initial": "empty", "n_azimuth": 24,
                                    "t_end": t_end},
                        "method": {"name": "av-sph", "alpha": 0.0, "beta": 0.0, **PAPER_GRADIENT}, **PAPER_KERNEL,
                        "integrator": {"name": "predictor-corrector"}, "run": {"snapshots": 5}}, progress=False)
    assert ds.attrs["status"] == "completed", ds.attrs["message"]
    sol = solve_ivp(lambda _, y: [-float(analytic.radial_velocity(y[0], "outer"))], (0, t_end), [R_B],
                    rtol=1e-10, atol=1e-12)
    front = ds.isel(time=-1)
    fluid = np.isfinite(front["density"].values) & (front["particle_kind"].values == 0)
    r_front = radius(front["position"].values[fluid]).min()
    assert r_front == pytest.approx(sol.y[0, -1], rel=0.05)
    assert r_front <= sol.y[0, -1] * 1.001
    n = 24
    assert ds["n_injected"].values[0] == n and ds["n_fluid"].values[-1] == ds["n_injected"].values[-1]


@pytest.fixture(scope="module")
def shocked_runs():
    """gsph-pairwise from the analytic shocked state, N = 64, t = 300, with and without the
    radial splitting of the inner post-shock particles."""
    import framework

    runs = {}
    for key, split, limiter in ((0.0, 0.0, "minmod"), (1.5, 1.5, "minmod"), ("mc", 1.5, "mc")):
        cfg = {"problem": {"name": "black-hole", "preset": "fast", "initial": "shocked", "t_end": 300.0,
                           "split_aspect": split},
               "method": {"name": "gsph-pairwise", "limiter": limiter, **PAPER_GRADIENT}, **PAPER_KERNEL,
               "run": {"snapshots": 31}}
        runs[key] = framework.run(cfg, progress=False)
        assert runs[key].attrs["status"] == "completed", runs[key].attrs["message"]
    return runs


@pytest.mark.slow  # three runs to t = 300: a reproduction (python -m bench --only reproductions)
def test_splitting_holds_the_shock_that_the_unresolved_inner_zone_loses(shocked_runs):
    """Inside r ~ 4 the equal-mass rings are up to 20 times longer radially than azimuthally,
    so a ring feels mostly itself; splitting them radially (split_aspect 1.5) keeps the shock
    at the analytic 14.68 over t = 200-300 (measured: +1.9 %, post-shock lambda within 3.0 %,
    mass flux within 19 %); without it the shock is at +43 %, lambda off by 10 % and the
    flux by 130 %."""
    split, plain = summary(shocked_runs[1.5]), summary(shocked_runs[0.0])
    assert abs(split["shock_radius_error"]) < 0.10 and split["lambda_post_max_deviation"] < 0.045
    assert plain["shock_radius_error"] > 0.25
    assert plain["lambda_post_max_deviation"] > 1.8 * split["lambda_post_max_deviation"]
    assert split["mass_flux_max_deviation"] < 0.4 * plain["mass_flux_max_deviation"]


@pytest.mark.slow  # three runs to t = 300: a reproduction (python -m bench --only reproductions)
def test_mc_limiter_keeps_the_transonic_zone_adiabatic(shocked_runs, analytic):
    """The post-shock flow is adiabatic: p / Sigma^gamma keeps its analytic post-shock value
    down to the sonic point. Minmod's midpoint jumps in the curved transonic flow heat it
    (median over 2.1 < r < 3, t = 200-300, measured +23 %); MC's central reconstruction
    does not (+0.3 %; van Leer +2.9 %); both hold the shock."""
    r_ref = np.array([5.0])
    post = analytic.profile(r_ref)
    k_exact = float(post.pressure[0] / post.density[0] ** GAMMA)
    excess = {}
    for key in (1.5, "mc"):
        ds = shocked_runs[key]
        t = ds["time"].values
        last = t >= t[-1] - (t[-1] - t[0]) / 3
        x = ds["position"].values[last]
        r = np.hypot(x[..., 0], x[..., 1])
        k = ds["pressure"].values[last] / ds["density"].values[last] ** GAMMA
        zone = (ds["particle_kind"].values[last] == 0) & (r > 2.1) & (r < 3.0)
        excess[key] = np.median(k[zone]) / k_exact - 1.0
        assert abs(summary(ds)["shock_radius_error"]) < 0.10, key
    assert excess[1.5] > 0.12
    assert abs(excess["mc"]) < 0.05


@pytest.mark.slow  # three runs to t = 300: a reproduction (python -m bench --only reproductions)
def test_pairwise_runs_keep_the_lattice_symmetry_and_windows_end_where_asked(shocked_runs):
    """gsph-pairwise is rotation invariant and the splitting acts on radii only, so the
    N-fold symmetric start stays symmetric to round-off (grown from 1e-17; docs/reports/2026-12-black-hole.md:
    it breaks at t ~ 600 at N = 120-136). Without splitting the unresolved inner zone breaks
    it before t = 300 (measured A = 0.024). summary(until=) windows the run."""
    for key in (1.5, "mc"):
        s = summary(shocked_runs[key])
        assert s["asymmetry_max"] < 1e-6 and math.isnan(s["axisymmetric_until"]), key
    assert summary(shocked_runs[0.0])["asymmetry_max"] > 1e-3
    early = summary(shocked_runs["mc"], until=150.0)
    assert early["window_end"] == 150.0 and early["window_start"] == pytest.approx(100.0)


@pytest.mark.slow  # three runs to t = 300: a reproduction (python -m bench --only reproductions)
def test_bookkeeping_closes_with_splits(shocked_runs):
    ds = shocked_runs[1.5]
    present = np.isfinite(ds["density"].values)
    fluid = present & (ds["particle_kind"].values == 0)
    assert ds["n_split"].values[-1] > 0 and np.all(np.diff(ds["n_split"].values) >= 0)
    assert np.array_equal(ds["n_injected"].values - ds["n_removed"].values, fluid.sum(axis=1))
    per_particle = np.broadcast_to(ds["mass"].values, fluid.shape)
    assert np.allclose(ds["fluid_mass"].values, np.where(fluid, per_particle, 0.0).sum(axis=1), rtol=1e-12)
    assert np.allclose(ds["injected_mass"].values - ds["absorbed_mass"].values - ds["outflow_mass"].values,
                       ds["fluid_mass"].values, rtol=1e-12)
    # masses are m / 2^g, and split particles are found only near and inside split_radius[0]
    m0, radii = float(ds["particle_mass"]), ds["split_radius"].values
    g = np.rint(np.log2(m0 / per_particle[fluid])).astype(int)
    assert np.allclose(per_particle[fluid], m0 / 2.0**g) and g.max() >= 3
    assert np.all(radius(ds["position"].values[fluid][g > 0]) < 1.2 * radii[0])


# ----------------------------------------------------------------------------- one sector
@pytest.fixture(scope="module", params=[("gsph-pairwise", {"limiter": "mc"}), ("av-sph", {})],
                ids=["gsph-pairwise-mc", "av-sph"])
def disc_and_sector(request):
    """The analytic shocked start (N = 64, split) to t = 20 on the full disc and on a quarter
    disc (sectors = 4), with a rotation-invariant method."""
    import framework

    name, extra = request.param
    runs = {}
    for sectors in (1, 4):
        cfg = {"problem": {"name": "black-hole", "preset": "fast", "initial": "shocked", "t_end": 20.0,
                           "split_aspect": 1.5, "sectors": sectors},
               "method": {"name": name, **extra, **PAPER_GRADIENT}, **PAPER_KERNEL, "run": {"snapshots": 11}}
        runs[sectors] = framework.run(cfg, progress=False)
        assert runs[sectors].attrs["status"] == "completed", runs[sectors].attrs["message"]
    return runs


def test_a_sector_with_rotated_images_reproduces_the_full_disc(disc_and_sector):
    """The set-up is 64-fold symmetric and the method rotation invariant, so a quarter disc
    whose edges see rotated images of the particles inside it is the full disc to round-off
    (measured: Mach profile 6e-13, lambda 2e-15 after 185 steps; with images within 2.5 h
    instead of 5 h the gradients next to the edges are one-sided and the Mach profile is
    off by 3e-3). Masses are reported for the full disc."""
    disc, sector = disc_and_sector[1], disc_and_sector[4]
    assert sector.attrs["steps"] == disc.attrs["steps"]
    for name, tol in (("mach_profile", 1e-10), ("angular_momentum_profile", 1e-12), ("shock_radius", 1e-12),
                      ("fluid_mass", 1e-13), ("injected_mass", 1e-13), ("absorbed_mass", 1e-12),
                      ("bernoulli_profile", 1e-10)):
        a, b = disc[name].values, sector[name].values
        assert np.array_equal(np.isnan(a), np.isnan(b)), name
        ok = np.isfinite(a)
        assert np.allclose(b[ok], a[ok], rtol=tol, atol=tol * np.nanmax(np.abs(a))), name
    assert np.array_equal(4 * sector["n_fluid"].values, disc["n_fluid"].values)
    assert list(sector["azimuthal_mode"].values) == [4, 8, 12, 16]


def test_sector_particles_stay_inside_and_images_are_exact_rotations(disc_and_sector):
    ds = disc_and_sector[4].isel(time=-1)
    kind, x, v = ds["particle_kind"].values, ds["position"].values, ds["velocity"].values
    present = np.isfinite(kind)
    own = present & (kind < 3)
    theta = sector_azimuth(x)
    assert np.all(theta[own] < np.pi / 2) and (kind == 3).sum() > 0
    assert np.all(theta[kind == 3] >= np.pi / 2 * (1 - 1e-12))
    # each image, rotated back by its multiple of pi/2, lands on a particle of the sector
    # with the same velocity (rotated), density and pressure
    img = np.nonzero(kind == 3)[0]
    back = -np.floor(theta[img] / (np.pi / 2)) * np.pi / 2
    rot = lambda a, ang: np.column_stack([np.cos(ang) * a[:, 0] - np.sin(ang) * a[:, 1],  # noqa: E731
                                          np.sin(ang) * a[:, 0] + np.cos(ang) * a[:, 1]])
    from scipy.spatial import cKDTree

    src = np.nonzero(own)[0]
    dist, j = cKDTree(x[src]).query(rot(x[img], back))
    assert dist.max() < 1e-12
    assert np.allclose(rot(v[img], back), v[src[j]], rtol=0, atol=1e-12)
    for name in ("density", "pressure", "smoothing_length"):
        assert np.array_equal(ds[name].values[img], ds[name].values[src[j]]), name


def test_bookkeeping_closes_in_a_sector(disc_and_sector):
    ds = disc_and_sector[4]
    fluid = np.isfinite(ds["density"].values) & (ds["particle_kind"].values == 0)
    assert np.array_equal(ds["n_injected"].values - ds["n_removed"].values, fluid.sum(axis=1))
    mass = np.where(fluid, np.broadcast_to(ds["mass"].values, fluid.shape), 0.0).sum(axis=1)
    assert np.allclose(ds["fluid_mass"].values, 4 * mass, rtol=1e-12)


@pytest.mark.parametrize("sectors", [4, 32])
def test_sector_lattice_modes_and_images_at_the_start(sectors):
    """A sector's modes are k = n, 2n, 3n, 4n: at round-off on the symmetric start, NaN where
    k is a multiple of N (the N-fold lattice's own harmonics). The start already has its
    images, all outside the sector and fixed."""
    prob = make(sectors=sectors, initial="shocked")
    state = prob.initial_particles()
    images = state.images
    assert images is not None and images.target.size > 0 and np.all(state.fixed[images.target])
    fluid = ~state.fixed
    x = state.position[fluid]
    assert np.all(sector_azimuth(x) < 2 * np.pi / sectors)
    modes = prob.azimuthal_modes(x, state.mass[fluid], radius(x))
    lattice = (sectors * np.arange(1, 5)) % 32 == 0
    assert np.all(np.isnan(modes[lattice])) and np.all(modes[~lattice] < 1e-12)


def test_a_sector_run_refuses_to_resume():
    prob = make(sectors=4)
    state = prob.initial_particles()
    fresh = make(sectors=4)  # a resumed run: the problem has not built the buffer itself
    with pytest.raises(ValueError, match="cannot be resumed"):
        fresh.after_step(state, 1.0)


@pytest.mark.slow  # three runs to t = 300: a reproduction (python -m bench --only reproductions)
def test_an_axisymmetric_sector_follows_the_symmetric_full_disc_to_t_300(shocked_runs):
    """sectors = N keeps one particle per ring: the axisymmetric model. While the full disc
    stays symmetric (minmod, N = 64, to t = 300: A_k < 1e-6) the two are the same run: the
    same 3256 steps, splits and absorptions (fluid mass to round-off) and shock radius
    (measured 1.3e-5; the binned profiles differ where symmetry partners straddle a bin
    edge by round-off)."""
    import framework

    cfg = {"problem": {"name": "black-hole", "preset": "fast", "initial": "shocked", "t_end": 300.0,
                       "split_aspect": 1.5, "sectors": 64},
           "method": {"name": "gsph-pairwise", "limiter": "minmod", **PAPER_GRADIENT}, **PAPER_KERNEL,
           "run": {"snapshots": 31}}
    sector, disc = framework.run(cfg, progress=False), shocked_runs[1.5]
    assert sector.attrs["status"] == "completed", sector.attrs["message"]
    assert sector.attrs["steps"] == disc.attrs["steps"]
    for name, tol in (("fluid_mass", 1e-12), ("absorbed_mass", 1e-12), ("shock_radius", 1e-3)):
        assert np.allclose(sector[name].values, disc[name].values, rtol=tol, atol=0), name
    assert np.all(np.isnan(sector["azimuthal_mode_amplitude"].values))  # k = 64-256: lattice harmonics
