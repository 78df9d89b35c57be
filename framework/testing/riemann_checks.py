"""Conformance checks of Riemann solvers: star function, positivity, consistency, symmetry, vacuum, Sod."""

from __future__ import annotations

from framework.testing.common_checks import check_module_level, config_section, fail, first_index, sod_run

#: the adiabatic indices of the random-state checks
GAMMAS = (1.4, 5.0 / 3.0, 1.1, 3.0)


def _states(n: int, seed: int, decades: float = 3.0, machs: float = 20.0, gamma: float = 1.4):
    """``n`` random left/right states: density and pressure over +-``decades`` decades,
    velocities up to ``machs`` sound speeds."""
    import numpy as np  # noqa: PLC0415

    rng = np.random.default_rng(seed)
    rho_l, rho_r, p_l, p_r = 10.0 ** rng.uniform(-decades, decades, (4, n))
    u_l = rng.uniform(-machs, machs, n) * np.sqrt(gamma * p_l / rho_l)
    u_r = rng.uniform(-machs, machs, n) * np.sqrt(gamma * p_r / rho_r)
    return rho_l, u_l, p_l, rho_r, u_r, p_r


def _state_text(states, i: int, gamma: float) -> str:
    rl, ul, pl, rr, ur, pr = (float(a[i]) for a in states)
    return (f"left (rho, u, p) = ({rl:.6g}, {ul:.6g}, {pl:.6g}), right = ({rr:.6g}, {ur:.6g}, {pr:.6g}), "
            f"gamma = {gamma:.6g}")


def check_riemann_star_function(solver) -> None:
    """``star_function()`` is a module-level cached numba function, and ``solve`` agrees
    with it on a few states."""
    import numpy as np  # noqa: PLC0415

    jf = solver.star_function()
    check_module_level(solver, "the star function contract", jf, "star_function()")
    states = _states(16, 1)
    p, u = solver.solve(*states, 1.4)
    for i in range(16):
        ps, us = jf.function(*(float(a[i]) for a in states), 1.4, *jf.constants)
        if not (np.isclose(ps, p[i], rtol=1e-13, atol=0) and np.isclose(us, u[i], rtol=1e-13, atol=1e-300)):
            fail(solver, "the star function contract", f"solve() gives ({float(p[i])!r}, {float(u[i])!r}) but the "
                 f"star function ({float(ps)!r}, {float(us)!r}) for {_state_text(states, i, 1.4)}")


def check_riemann_positivity(solver, n: int = 20_000) -> None:
    """p_star >= 0 and both outputs finite on random states (ratios up to 1e6, velocities up
    to 20 sound speeds), for gamma in 1.4, 5/3, 1.1, 3."""
    import numpy as np  # noqa: PLC0415

    for k, gamma in enumerate(GAMMAS):
        states = _states(n, 10 + k, gamma=gamma)
        p, u = solver.solve(*states, gamma)
        bad = ~(np.isfinite(p) & np.isfinite(u))
        if bad.any():
            i = first_index(bad)
            fail(solver, "positivity", f"(p_star, u_star) = ({float(p[i])!r}, {float(u[i])!r}) is not finite for "
                 f"{_state_text(states, i, gamma)} ({bad.sum()} of {n} random states)")
        bad = ~(p >= 0.0)
        if bad.any():
            i = first_index(bad)
            fail(solver, "positivity", f"p_star = {p[i]:.6g} < 0 for {_state_text(states, i, gamma)} "
                 f"({bad.sum()} of {n} random states); floor negative estimates at 0.0, the vacuum flag")


def check_riemann_consistency(solver, n: int = 5_000) -> None:
    """Equal states return their own pressure and velocity (to 1e-10 of the conserved scale)."""
    import numpy as np  # noqa: PLC0415

    for k, gamma in enumerate(GAMMAS):
        rho, u, p, *_ = _states(n, 20 + k, gamma=gamma)
        p_star, u_star = solver.solve(rho, u, p, rho, u, p, gamma)
        a = np.sqrt(gamma * p / rho)
        bad = ~((np.abs(p_star - p) <= 1e-10 * (p + rho * u * u)) & (np.abs(u_star - u) <= 1e-10 * (np.abs(u) + a)))
        if bad.any():
            i = first_index(bad)
            fail(solver, "consistency", f"equal states (rho, u, p) = ({rho[i]:.6g}, {u[i]:.6g}, {p[i]:.6g}), "
                 f"gamma = {gamma:.6g} give p_star = {p_star[i]:.12g}, u_star = {u_star[i]:.12g} "
                 f"instead of their own p and u")


def check_riemann_mirror_symmetry(solver, n: int = 20_000) -> None:
    """Swapping the states and negating the velocities gives the same p_star and -u_star
    (to 1e-12; the built-ins are exact)."""
    import numpy as np  # noqa: PLC0415

    for k, gamma in enumerate(GAMMAS):
        states = _states(n, 30 + k, gamma=gamma)
        rl, ul, pl, rr, ur, pr = states
        p, u = solver.solve(*states, gamma)
        p_m, u_m = solver.solve(rr, -ur, pr, rl, -ul, pl, gamma)
        scale = np.sqrt(gamma * pl / rl) + np.sqrt(gamma * pr / rr) + np.abs(ul) + np.abs(ur)
        bad = ~((np.abs(p_m - p) <= 1e-12 * np.abs(p)) & (np.abs(u_m + u) <= 1e-12 * scale))
        if bad.any():
            i = first_index(bad)
            fail(solver, "mirror symmetry", f"{_state_text(states, i, gamma)} gives (p_star, u_star) = "
                 f"({p[i]:.15g}, {u[i]:.15g}) but the mirrored problem ({p_m[i]:.15g}, {u_m[i]:.15g}); "
                 "expected (p_star, -u_star)")


def check_riemann_vacuum(solver, n: int = 2_000) -> None:
    """Vacuum data (u_R - u_L >= 2 (a_L + a_R)/(gamma - 1)) give p_star == 0.0 exactly and a
    finite u_star between the vacuum fronts; just below the threshold, finite and p_star >= 0;
    a side with rho = p = 0 gives p_star == 0.0 and a finite u_star."""
    import numpy as np  # noqa: PLC0415

    gamma = 1.4
    rng = np.random.default_rng(40)
    rho_l, rho_r, p_l, p_r = 10.0 ** rng.uniform(-3, 3, (4, n))
    a_l, a_r = np.sqrt(gamma * p_l / rho_l), np.sqrt(gamma * p_r / rho_r)
    u_l = rng.uniform(-20, 20, n) * a_l
    critical = 2 * (a_l + a_r) / (gamma - 1)
    u_r = u_l + critical * (1 + 10.0 ** rng.uniform(-10, 1, n))
    states = (rho_l, u_l, p_l, rho_r, u_r, p_r)
    p, u = solver.solve(*states, gamma)
    front_l, front_r = u_l + 2 * a_l / (gamma - 1), u_r - 2 * a_r / (gamma - 1)
    slack = 1e-10 * (np.abs(u_l) + np.abs(u_r) + critical)
    bad = ~((p == 0.0) & np.isfinite(u) & (u >= front_l - slack) & (u <= front_r + slack))
    if bad.any():
        i = first_index(bad)
        fail(solver, "the vacuum flag", f"vacuum-generating {_state_text(states, i, gamma)} gives "
             f"(p_star, u_star) = ({float(p[i])!r}, {float(u[i])!r}); expected p_star == 0.0 and u_star between the "
             f"vacuum fronts [{front_l[i]:.6g}, {front_r[i]:.6g}] (docs/riemann.md)")
    u_r = u_l + critical * (1 - 10.0 ** rng.uniform(-10, -1, n))
    states = (rho_l, u_l, p_l, rho_r, u_r, p_r)
    p, u = solver.solve(*states, gamma)
    bad = ~(np.isfinite(p) & np.isfinite(u) & (p >= 0.0))
    if bad.any():
        i = first_index(bad)
        fail(solver, "the vacuum flag", f"near-vacuum {_state_text(states, i, gamma)} gives "
             f"(p_star, u_star) = ({float(p[i])!r}, {float(u[i])!r}); expected finite values and p_star >= 0")
    p, u = solver.solve([1.0, 0.0], [0.5, 0.0], [1.0, 0.0], [0.0, 1.0], [0.0, -0.5], [0.0, 1.0], gamma)
    if not (np.all(p == 0.0) and np.all(np.isfinite(u))):
        fail(solver, "the vacuum flag", f"a vacuum side (rho = p = 0) gives p_star = {p.tolist()}, "
             f"u_star = {u.tolist()}; expected p_star == 0.0 and finite u_star")


def _sod_states(preset: str):
    """Left and right (rho, u, p) and gamma of a preset of the registered ``sod`` problem."""
    from framework.registry import get_component  # noqa: PLC0415

    prm = get_component("problem", "sod")({"preset": preset}).params
    return ((prm.left.density, prm.left.velocity, prm.left.pressure),
            (prm.right.density, prm.right.velocity, prm.right.pressure), prm.gamma)


def check_riemann_sod(solver) -> None:
    """p_star and u_star on the two Sod problems within ``sod_tolerance`` (relative) of the
    exact solver's."""
    from framework.registry import get_component  # noqa: PLC0415

    tol = float(solver.sod_tolerance)
    exact = get_component("riemann", "exact")().star_function()
    star = solver.star_function()
    for key in ("sod-standard", "sod-paper"):
        left, right, gamma = _sod_states(key)
        p_e, u_e = exact.function(*left, *right, gamma, *exact.constants)
        p, u = star.function(*left, *right, gamma, *star.constants)
        for what, value, ref in (("p_star", p, p_e), ("u_star", u, u_e)):
            err = abs(value / ref - 1.0)
            if not err <= tol:
                fail(solver, "agreement with the exact solver on Sod",
                     f"{what} = {value:.6g} on {key}, exact {ref:.6g}: relative error {err:.3g} exceeds its "
                     f"sod_tolerance = {tol:g} (declare RiemannSolver.sod_tolerance if it is less accurate)")


def check_riemann_sod_run(solver) -> None:
    """A short Sod run of gsph-method2 with this solver completes within SOD_BOUNDS."""
    sod_run(solver, {"riemann": config_section(solver)})
