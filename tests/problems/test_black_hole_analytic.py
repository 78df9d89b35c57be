"""Analytic flat-flow black-hole accretion solution.

Invariants, sonic-point conditions and jump conditions are recomputed here from
the returned M, a, v, Sigma and r with formulas written out in this file, not
with the solver's helpers.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from problems.analytic.black_hole import (
    AccretionSolution,
    NoShockError,
    find_sonic_points,
    shock_entropy_ratio,
    shock_mach_jump,
    shock_pre_mach,
    solve,
)

GAMMA = 4.0 / 3.0
LAMBDA = 1.9
ENERGY = 0.003


# ----------------------------------------------------------------- independent physics


def pw(r):
    return -1.0 / (2.0 * (r - 1.0))


def bernoulli(v, a, r, lam, gamma):
    return 0.5 * v**2 + a**2 / (gamma - 1.0) + lam**2 / (2.0 * r**2) + pw(r)


def entropy_invariant(m, a, r, gamma):
    n = 1.0 / (gamma - 1.0)
    return m * a ** (2.0 * n + 1.0) * r


def dphi_eff_dr(r, lam):
    # derivative of lam^2/(2 r^2) - 1/(2(r-1)), by hand
    return -(lam**2) / r**3 + 1.0 / (2.0 * (r - 1.0) ** 2)


def rel(x, y):
    return abs(x - y) / max(abs(x), abs(y))


@pytest.fixture(scope="module")
def sol() -> AccretionSolution:
    return solve(energy=ENERGY, angular_momentum=LAMBDA, gamma=GAMMA)


# ----------------------------------------------------------------- sonic points


def test_reference_sonic_points(sol):
    radii = [p.radius for p in sol.sonic_points]
    kinds = [p.kind for p in sol.sonic_points]
    assert kinds == ["X", "O", "X"]
    assert radii[0] == pytest.approx(2.22, abs=0.005)
    assert radii[1] == pytest.approx(5.40, abs=0.005)
    assert radii[2] == pytest.approx(410.0, abs=0.5)
    assert sol.inner_sonic == radii[0] and sol.outer_sonic == radii[2]


def test_sonic_points_zero_numerator_and_denominator(sol):
    """dv/dr = N/D with N = a^2/r - dPhi/dr, D ∝ v^2 - a^2: both vanish there."""
    for p in sol.sonic_points:
        r = p.radius
        a2 = r * dphi_eff_dr(r, LAMBDA)  # N = 0 with v = a
        assert a2 > 0
        # with v = a = sqrt(a2) the Bernoulli constant is the flow's
        e = bernoulli(math.sqrt(a2), math.sqrt(a2), r, LAMBDA, GAMMA)
        assert abs(e - ENERGY) <= 1e-12 * ENERGY
        assert rel(p.sound_speed**2, a2) < 1e-12
    for branch, r_c in (("outer", sol.outer_sonic), ("inner", sol.inner_sonic)):
        m = sol.mach(r_c, branch)
        assert m == pytest.approx(1.0, abs=1e-6)  # D = 0
        a = sol.sound_speed(r_c, branch)
        assert a**2 == pytest.approx(r_c * dphi_eff_dr(r_c, LAMBDA), rel=1e-6)


def test_sonic_points_complete_by_independent_scan(sol):
    """A dense brute-force scan of E_c(r) - E finds exactly the reported roots."""
    n = 1.0 / (GAMMA - 1.0)
    r = 1.0 + np.geomspace(1e-6, 1e5, 2_000_001)
    a2 = r * dphi_eff_dr(r, LAMBDA)
    ec = (n + 0.5) * a2 + LAMBDA**2 / (2 * r**2) + pw(r)
    f = np.where(a2 > 0, ec - ENERGY, np.nan)
    crossings = np.nonzero(np.sign(f[:-1]) * np.sign(f[1:]) < 0)[0]
    found = r[crossings]
    assert len(found) == len(sol.sonic_points)
    for rf, p in zip(found, sol.sonic_points):
        assert rel(rf, p.radius) < 1e-4


def test_sonic_point_types_from_hessian(sol):
    """X = saddle, O = centre of E(r, M) at fixed Mdot_hat (finite differences)."""
    n = 1.0 / (GAMMA - 1.0)

    def energy(r, m, mdot):
        a = (mdot / (m * r)) ** (1.0 / (2 * n + 1))
        return bernoulli(m * a, a, r, LAMBDA, GAMMA)

    for p in sol.sonic_points:
        mdot = (math.sqrt(p.radius * dphi_eff_dr(p.radius, LAMBDA))) ** (2 * n + 1) * p.radius
        assert rel(mdot, p.mdot_hat) < 1e-12
        hr, hm = 1e-3 * p.radius, 1e-3
        r0 = p.radius
        frr = (energy(r0 + hr, 1, mdot) - 2 * energy(r0, 1, mdot) + energy(r0 - hr, 1, mdot)) / hr**2
        fmm = (energy(r0, 1 + hm, mdot) - 2 * energy(r0, 1, mdot) + energy(r0, 1 - hm, mdot)) / hm**2
        frm = (
            energy(r0 + hr, 1 + hm, mdot)
            - energy(r0 + hr, 1 - hm, mdot)
            - energy(r0 - hr, 1 + hm, mdot)
            + energy(r0 - hr, 1 - hm, mdot)
        ) / (4 * hr * hm)
        det = frr * fmm - frm**2
        assert (det < 0) == (p.kind == "X"), p


def test_entropy_invariants_of_branches(sol):
    n = 1.0 / (GAMMA - 1.0)
    for value, r_c in ((sol.mdot_hat_outer, sol.outer_sonic), (sol.mdot_hat_inner, sol.inner_sonic)):
        a_c = math.sqrt(r_c * dphi_eff_dr(r_c, LAMBDA))
        assert rel(value, a_c ** (2 * n + 1) * r_c) < 1e-12
    assert sol.mdot_hat_inner > sol.mdot_hat_outer  # entropy rises at the shock


# ----------------------------------------------------------------- shock


def test_reference_shock(sol):
    assert sol.shock_radius == pytest.approx(14.68, abs=0.005)
    assert sol.inner_sonic < sol.inner_shock_radius < sol.sonic_points[1].radius
    assert sol.inner_shock_radius < sol.shock_radius < sol.outer_sonic
    assert sol.mach_pre_shock > 1 > sol.mach_post_shock
    assert sol.mach(sol.shock_radius, "outer") == pytest.approx(sol.mach_pre_shock, rel=1e-10)
    assert sol.mach(sol.shock_radius, "inner") == pytest.approx(sol.mach_post_shock, rel=1e-10)


@pytest.mark.parametrize(
    "energy, lam",
    [(ENERGY, LAMBDA), (0.003, 1.85), (0.003, 1.95), (0.01, 1.9), (0.001, 1.9)],
)
def test_rankine_hugoniot_at_both_shocks(energy, lam):
    s = solve(energy=energy, angular_momentum=lam, gamma=GAMMA, r_ref=50.0, sigma_ref=3.0)
    for r_s in (s.shock_radius, s.inner_shock_radius):
        pre = dict(
            m=s.mach(r_s, "outer", "supersonic"),
            a=s.sound_speed(r_s, "outer", "supersonic"),
            v=s.radial_velocity(r_s, "outer", "supersonic"),
            sigma=s.density(r_s, "outer", "supersonic"),
        )
        post = dict(
            m=s.mach(r_s, "inner", "subsonic"),
            a=s.sound_speed(r_s, "inner", "subsonic"),
            v=s.radial_velocity(r_s, "inner", "subsonic"),
            sigma=s.density(r_s, "inner", "subsonic"),
        )
        assert pre["m"] > 1.0 > post["m"]
        for side in (pre, post):
            assert rel(side["v"], side["m"] * side["a"]) < 1e-14
        mass = [st["sigma"] * st["v"] * r_s for st in (pre, post)]
        momentum = [st["sigma"] * st["a"] ** 2 / GAMMA + st["sigma"] * st["v"] ** 2 for st in (pre, post)]
        energy_ = [bernoulli(st["v"], st["a"], r_s, lam, GAMMA) for st in (pre, post)]
        assert rel(*mass) < 1e-10
        assert rel(*momentum) < 1e-10
        assert rel(*energy_) < 1e-10
        # second law: p / Sigma^gamma increases
        k = [st["sigma"] ** (1 - GAMMA) * st["a"] ** 2 / GAMMA for st in (pre, post)]
        assert k[1] > k[0]


def test_normal_shock_relations():
    m1 = np.array([1.0, 1.5, 3.0, 5.083704562252424, 20.0])
    for gamma in (4.0 / 3.0, 1.4, 5.0 / 3.0):
        m2 = shock_mach_jump(m1, gamma)
        # textbook normal-shock relation
        textbook = np.sqrt((1 + 0.5 * (gamma - 1) * m1**2) / (gamma * m1**2 - 0.5 * (gamma - 1)))
        np.testing.assert_allclose(m2, textbook, rtol=1e-14)
        np.testing.assert_allclose(shock_mach_jump(m2, gamma), m1, rtol=1e-12)
        ratio = shock_entropy_ratio(m1, gamma)
        assert ratio[0] == pytest.approx(1.0, abs=1e-14)
        assert np.all(np.diff(ratio) > 0)
        assert shock_pre_mach(float(ratio[3]), gamma) == pytest.approx(m1[3], rel=1e-12)


# ----------------------------------------------------------------- branches


@pytest.mark.parametrize("branch", ["outer", "inner"])
@pytest.mark.parametrize("side", ["accretion", "subsonic", "supersonic"])
def test_branch_conserves_invariants(sol, branch, side):
    r = np.concatenate([np.linspace(1.05, 30.0, 300), np.geomspace(30.0, 3000.0, 100)])
    m = sol.mach(r, branch, side)
    a = sol.sound_speed(r, branch, side)
    v = sol.radial_velocity(r, branch, side)
    ok = np.isfinite(m)
    assert ok.sum() >= 50
    r, m, a, v = r[ok], m[ok], a[ok], v[ok]
    if side == "subsonic":
        assert np.all(m <= 1.0)
    if side == "supersonic":
        assert np.all(m >= 1.0)
    mdot = sol.mdot_hat_outer if branch == "outer" else sol.mdot_hat_inner
    e = bernoulli(v, a, r, LAMBDA, GAMMA)
    assert np.max(np.abs(e - ENERGY)) <= 1e-10 * ENERGY
    assert np.max(np.abs(entropy_invariant(v / a, a, r, GAMMA) / mdot - 1.0)) <= 1e-10
    np.testing.assert_allclose(v, m * a, rtol=1e-14)
    assert np.max(np.abs(r * sol.v_phi(r) / LAMBDA - 1.0)) <= 1e-14


def test_accretion_sides(sol):
    """Accretion side: subsonic outside the branch's sonic point, supersonic inside."""
    m_out = sol.mach(np.array([50.0, 400.0, 420.0, 2000.0]), "outer")
    assert m_out[0] > m_out[1] > 1 > m_out[2] > m_out[3]
    m_in = sol.mach(np.array([1.5, 2.0, 2.5, 10.0]), "inner")
    assert m_in[0] > m_in[1] > 1 > m_in[2]
    # the inner branch closes before the outer sonic point: it cannot reach r = 100
    assert np.isnan(sol.mach(100.0, "inner"))
    assert np.isnan(sol.mach(0.9, "outer"))


def test_profile_is_the_shocked_solution(sol):
    r = np.concatenate([np.linspace(1.2, 60.0, 600), np.geomspace(60.0, 5000.0, 200)])
    prof = sol.profile(r)
    assert np.all(np.isfinite(prof.mach))
    assert np.all((prof.branch == "inner") == (r < sol.shock_radius))
    # mass flux 2 pi r Sigma v constant along the whole physical solution
    np.testing.assert_allclose(prof.mass_flux, sol.mass_accretion_rate, rtol=1e-10)
    np.testing.assert_allclose(prof.mass_flux, 2 * np.pi * r * prof.density * prof.radial_velocity, rtol=1e-14)
    # E everywhere
    e = bernoulli(prof.radial_velocity, prof.sound_speed, r, LAMBDA, GAMMA)
    assert np.max(np.abs(e - ENERGY)) <= 1e-10 * ENERGY
    # M crosses 1 at the two X points and jumps down only at the shock
    m = prof.mach
    sup = m > 1
    crossings = r[np.nonzero(sup[:-1] != sup[1:])[0]]
    assert len(crossings) == 3
    assert crossings[0] == pytest.approx(sol.inner_sonic, abs=0.1)
    assert crossings[1] == pytest.approx(sol.shock_radius, abs=0.1)
    assert crossings[2] == pytest.approx(sol.outer_sonic, rel=0.03)
    jumps = np.abs(np.diff(np.log(m)))
    assert r[np.argmax(jumps)] == pytest.approx(sol.shock_radius, abs=0.1)
    # the density rises at the shock (compression), pressure too
    assert sol.density(sol.shock_radius, "inner") > sol.density(sol.shock_radius, "outer")
    np.testing.assert_allclose(prof.pressure, prof.density * prof.sound_speed**2 / GAMMA, rtol=1e-14)
    np.testing.assert_allclose(prof.v_phi * r, LAMBDA, rtol=1e-14)
    assert sol.mass_flux(20.0) == pytest.approx(sol.mass_flux(5.0), rel=1e-10)


def test_density_normalisation():
    s = solve(ENERGY, LAMBDA, GAMMA, r_ref=50.0, sigma_ref=2.5)
    assert s.density(50.0, "outer") == pytest.approx(2.5, rel=1e-13)
    default = solve(ENERGY, LAMBDA, GAMMA)
    assert default.density(default.outer_sonic, "outer") == pytest.approx(1.0, rel=1e-6)
    # scale free: everything else is unchanged, densities scale linearly
    assert s.density(10.0, "inner") / default.density(10.0, "inner") == pytest.approx(
        2.5 / default.density(50.0, "outer"), rel=1e-12
    )
    with pytest.raises(ValueError, match="r_ref"):
        solve(ENERGY, LAMBDA, GAMMA, r_ref=0.5)


def test_scalar_in_scalar_out(sol):
    assert isinstance(sol.mach(10.0, "outer"), float)
    assert isinstance(sol.mass_flux(10.0), float)
    assert isinstance(sol.density(10.0, "inner"), float)
    assert sol.mach(np.array([[10.0, 20.0]]), "outer").shape == (1, 2)


# ----------------------------------------------------------------- no shock


@pytest.mark.parametrize(
    "energy, lam, reason",
    [
        (0.003, 1.5, "only one X-type sonic point"),
        (0.003, 2.1, "only one X-type sonic point"),
        (-0.001, 1.9, "only one X-type sonic point"),
        (0.03, 1.9, "entropy invariant"),
        (0.003, 2.0, "entropy invariant"),
        (0.003, 1.8, "M_pre"),
    ],
)
def test_no_shock(energy, lam, reason):
    with pytest.raises(NoShockError, match=reason) as info:
        solve(energy=energy, angular_momentum=lam, gamma=GAMMA)
    err = info.value
    assert isinstance(err, ValueError)
    assert f"angular_momentum={lam!r}" in str(err) and f"energy={energy!r}" in str(err)
    assert err.reason in str(err)
    s = solve(energy=energy, angular_momentum=lam, gamma=GAMMA, require_shock=False)
    assert not s.has_shock and math.isnan(s.shock_radius)


def test_no_shock_outer_branch_still_usable():
    s = solve(0.003, 1.5, GAMMA, require_shock=False)
    r = np.geomspace(1.3, 2000.0, 200)
    prof = s.profile(r)
    assert np.all(prof.branch == "outer") and np.all(np.isfinite(prof.mach))
    np.testing.assert_allclose(prof.mass_flux, s.mass_accretion_rate, rtol=1e-10)


def test_no_sonic_point_at_all():
    # bound flow with little angular momentum: no X point anywhere
    assert not [p for p in find_sonic_points(-0.1, 0.0, GAMMA) if p.kind == "X"]
    with pytest.raises(NoShockError, match="no X-type sonic point"):
        solve(-0.1, 0.0, GAMMA, require_shock=False)


def test_bad_input():
    with pytest.raises(ValueError, match="gamma"):
        solve(ENERGY, LAMBDA, 1.0)
    with pytest.raises(ValueError, match="angular_momentum"):
        solve(ENERGY, -1.0, GAMMA)
    s = solve()
    with pytest.raises(ValueError, match="branch must be one of"):
        s.mach(10.0, "middle")
    with pytest.raises(ValueError, match="side must be one of"):
        s.mach(10.0, "outer", "sideways")
