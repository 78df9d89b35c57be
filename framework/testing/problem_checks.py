"""Conformance checks of problems: the run config, valid initial conditions, the exact solution at t = 0."""

from __future__ import annotations

import math

import pytest

from framework.testing.common_checks import config_section, fail, first_index


def check_problem_config(problem) -> None:
    """The problem validates as a run with its defaults and a positive default end time."""
    from framework.config import RunConfig  # noqa: PLC0415

    t_end = problem.default_run().get("t_end")
    if not (isinstance(t_end, (int, float)) and math.isfinite(t_end) and t_end > 0):
        fail(problem, "the problem contract", f"default_run()['t_end'] = {t_end!r} must be a positive number")
    box = problem.periodic_box()
    if len(box) != problem.dimension or any(not (b >= 0) for b in box):
        fail(problem, "the problem contract", f"periodic_box() = {list(box)} must give {problem.dimension} "
             "periods >= 0 (0: not periodic)")
    try:
        RunConfig.load({"problem": config_section(problem)})
    except Exception as exc:  # noqa: BLE001
        fail(problem, "the problem contract", f"a run with its defaults does not validate: {exc}")


def check_problem_initial_conditions(problem) -> None:
    """Initial particles: the problem's dimension, finite positions and velocities, positive
    finite masses, densities and pressures (or internal energies), unique ids; fluid
    particles inside ``domain_bounds()``."""
    import numpy as np  # noqa: PLC0415

    state = problem.initial_particles()
    n, d = len(state), problem.dimension
    if n == 0:
        fail(problem, "valid initial conditions", "no initial particles")
    if state.position.shape != (n, d) or state.velocity.shape != (n, d):
        fail(problem, "valid initial conditions", f"positions {state.position.shape} and velocities "
             f"{state.velocity.shape} must be ({n}, {d}) for a {d}D problem")
    thermal = "pressure" if "pressure" in state.fields else "internal_energy"
    if thermal not in state.fields:
        fail(problem, "valid initial conditions", "particles need a pressure (or internal_energy) field")
    checks = [("position", np.isfinite(state.position).all(axis=1)),
              ("velocity", np.isfinite(state.velocity).all(axis=1))]
    for field in ("mass", "density", thermal):
        values = state.fields[field]
        checks.append((field, np.isfinite(values) & (values > 0)))
    for field, ok in checks:
        if not ok.all():
            i = first_index(~ok)
            positive = "" if field in ("position", "velocity") else " and > 0"
            fail(problem, "valid initial conditions", f"particle {int(state.ids[i])} has {field} = "
                 f"{np.asarray(state.fields[field][i]).tolist()!r} (must be finite{positive}; "
                 f"{int((~ok).sum())} of {n} particles)")
    if np.unique(state.ids).size != n:
        fail(problem, "valid initial conditions", "particle ids are not unique")
    bounds = problem.domain_bounds()
    if bounds is not None:
        periodic = np.asarray(problem.periodic_box()) > 0
        x = state.position[~state.fixed]
        out = np.any(((x < bounds[0]) | (x > bounds[1])) & ~periodic, axis=1)
        if out.any():
            i = first_index(out)
            fail(problem, "valid initial conditions", f"fluid particle at {x[i].tolist()} lies outside "
                 f"domain_bounds() = ({list(bounds[0])}, {list(bounds[1])})")


def check_problem_exact_at_t0(problem) -> None:
    """If the problem has an exact solution: at t = 0 it equals the initial density, velocity
    (x component) and pressure of the fluid particles (to 1e-8), and later it is finite."""
    import numpy as np  # noqa: PLC0415

    state = problem.initial_particles()
    fluid = ~state.fixed
    x = state.position[fluid]
    exact = problem.exact(0.0, x)
    if exact is None:
        pytest.skip(f"problem {problem.name!r} has no exact solution")
    initial = {"density": state.density[fluid], "velocity": state.velocity[fluid, 0]}
    if "pressure" in state.fields:
        initial["pressure"] = state.pressure[fluid]
    for field, values in initial.items():
        if field not in exact:
            fail(problem, "the exact solution", f"exact() has no {field!r} (it must give density, velocity, pressure)")
        ref = np.asarray(exact[field], float)
        scale = np.max(np.abs(values)) + 1e-300
        bad = ~(np.abs(ref - values) <= 1e-8 * scale)
        if bad.any():
            i = first_index(bad)
            fail(problem, "the exact solution", f"at t = 0 exact {field} = {ref[i]:.9g} at x = {x[i].tolist()} but "
                 f"the initial particle has {values[i]:.9g}")
    later = problem.exact(float(problem.default_run()["t_end"]), x)
    for field, values in later.items():
        if not np.all(np.isfinite(values)):
            fail(problem, "the exact solution", f"exact {field} at t_end is not finite everywhere")
