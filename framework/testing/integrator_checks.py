"""Conformance checks of integrators: convergence on x'' = -x, U' = -U, fixed particles, Sod."""

from __future__ import annotations

import math

from framework.testing.common_checks import config_section, fail, sod_run


def _oscillator(integrator, dt: float, t_end: float = 1.0):
    """x'' = -x for free particles and U' = -U, advanced by ``integrator``; particle 0 is fixed
    (its velocity and U keep their values, the method zeroes its rates)."""
    import numpy as np  # noqa: PLC0415

    from framework.particles import ParticleSet  # noqa: PLC0415

    x0 = np.array([[0.3], [1.0], [-2.0], [0.5]])
    v0 = np.array([[0.25], [0.0], [0.0], [0.0]])
    fixed = np.array([True, False, False, False])
    state = ParticleSet(x0, v0, 1.0, 1.0, pressure=1.0, fixed=fixed)
    state.require("total_energy")
    state.total_energy[:] = 2.0
    evolved = ("position", "velocity", "total_energy")
    state.require_rates(evolved)
    calls = [0]

    def rates():
        state.rates["velocity"][:] = -state.position
        state.rates["total_energy"][:] = -state.total_energy
        state.rates["velocity"][state.fixed] = 0.0
        state.rates["total_energy"][state.fixed] = 0.0

    def rhs():
        calls[0] += 1
        rates()

    rates()
    steps = int(round(t_end / dt))
    for _ in range(steps):
        integrator.advance(state, dt, evolved, rhs)
        rates()
    return state, calls[0] / steps, x0, v0


def check_integrator_convergence(integrator) -> None:
    """On x'' = -x, U' = -U the error at t = 1 falls at least linearly with dt, and
    ``rhs()`` is called ``evaluations_per_step - 1`` times per step."""
    import numpy as np  # noqa: PLC0415

    errors = []
    for dt in (0.02, 0.01):
        state, calls, x0, _ = _oscillator(integrator, dt)
        if calls != integrator.evaluations_per_step - 1:
            fail(integrator, "the integrator contract", f"rhs() was called {calls:g} times per step; "
                 f"evaluations_per_step = {integrator.evaluations_per_step} means "
                 f"{integrator.evaluations_per_step - 1} (the rates at the start of a step are given)")
        free = ~state.fixed
        err = max(np.max(np.abs(state.position[free, 0] - x0[free, 0] * math.cos(1.0))),
                  np.max(np.abs(state.velocity[free, 0] + x0[free, 0] * math.sin(1.0))),
                  np.max(np.abs(state.total_energy[free] - 2.0 * math.exp(-1.0))))
        errors.append(err)
    order = math.log2(errors[0] / errors[1]) if errors[1] > 0 else math.inf
    if not (errors[1] < 0.05 and order >= 0.9):
        fail(integrator, "convergence", f"errors {errors[0]:.3g} (dt = 0.02) and {errors[1]:.3g} (dt = 0.01) at "
             f"t = 1 on x'' = -x, U' = -U: observed order {order:.2f}, expected >= 1")


def check_integrator_fixed_particles(integrator) -> None:
    """A fixed (boundary) particle keeps its velocity and energy and moves with its velocity."""
    state, _, x0, v0 = _oscillator(integrator, 0.05)
    x, v, u = state.position[0, 0], state.velocity[0, 0], state.total_energy[0]
    if not (v == v0[0, 0] and u == 2.0 and abs(x - (x0[0, 0] + v0[0, 0])) <= 1e-12):
        fail(integrator, "fixed particles", f"a fixed particle with zero rates ends at x = {x:.12g}, v = {v:.12g}, "
             f"U = {u:.12g} at t = 1; expected x = {x0[0, 0] + v0[0, 0]:.12g}, v = {v0[0, 0]}, U = 2")


def check_integrator_sod_run(integrator) -> None:
    """A short Sod run of gsph-method2 + hllc with this integrator completes within SOD_BOUNDS."""
    sod_run(integrator, {"integrator": config_section(integrator)})
