"""Study cost estimate: how long a variant will take relative to the others, to submit the longest first.

estimate = particles x steps x the method's cost per particle-step. Steps are
``t_end / dt`` for a fixed ``run.dt``, else ``t_end`` over the CFL step of the initial
state, ``cfl * min((m / rho)^(1/d) / (c + |v|))`` with ``c = sqrt(gamma p / rho)``
(the spacing stands for h, which scales with it). Only the order matters: the study
runs the longest variants first so that no worker is left with a long one at the end
(longest-processing-time-first list scheduling).
"""

from __future__ import annotations

import numpy as np

#: seconds per particle-step relative to gsph-method2 + HLLC, 1D, N = 1e4, one thread, cubic
#: spline: the `python -m bench --only steps` rows (bench/results.json) for av-sph and
#: Methods 1 and 2; gsph-pairwise (not in that table) from ``bench.steps.measure(1, 10_000,
#: ...)`` against gsph-method2 + HLLC on the same machine. Other combinations: the method's
#: HLLC factor x the solver's factor.
RELATIVE_COST = {
    ("gsph-method2", "hllc"): 1.0, ("gsph-method2", "exact"): 1.35, ("gsph-method2", "two-shock"): 1.7,
    ("gsph-method1", "hllc"): 1.0, ("gsph-method1", "exact"): 1.65, ("gsph-method1", "two-shock"): 2.2,
    ("gsph-pairwise", "hllc"): 8.4, ("gsph-pairwise", "exact"): 12.6,
    ("av-sph", None): 1.8,
}
SOLVER_COST = {"hllc": 1.0, "exact": 1.5, "two-shock": 1.9}


def relative_cost(method: str | None, solver: str | None) -> float:
    """Cost per particle-step of a method + solver, relative to gsph-method2 + HLLC."""
    if (method, solver) in RELATIVE_COST:
        return RELATIVE_COST[(method, solver)]
    base = RELATIVE_COST.get((method, "hllc"), RELATIVE_COST.get((method, None), 1.0))
    return base * SOLVER_COST.get(solver, 1.0) if solver is not None else base


def estimate(config) -> float:
    """Estimated cost (arbitrary units) of a variant's RunConfig."""
    cfg = config.resolved()
    run = cfg.get("run", {})
    problem = config.instantiate("problem")
    init = problem.initial_particles()
    fluid = ~init.fixed
    n = int(np.count_nonzero(fluid)) or len(init)
    t_end = float(run.get("t_end") or 1.0)
    if run.get("dt"):
        steps = t_end / float(run["dt"])
    else:
        steps = t_end / max(_cfl_step(init, fluid, problem.gamma, float(run.get("cfl") or 0.3)), 1e-300)
    method = (cfg.get("method") or {}).get("name")
    solver = (cfg.get("riemann") or {}).get("name")
    return n * steps * relative_cost(method, solver)


def _cfl_step(init, fluid, gamma: float, cfl: float) -> float:
    d = init.dimension
    rho = init.density[fluid]
    spacing = (init.mass[fluid] / rho) ** (1.0 / d)
    if "pressure" in init.fields:
        c = np.sqrt(gamma * np.maximum(init.pressure[fluid], 0.0) / rho)
    elif "internal_energy" in init.fields:
        c = np.sqrt(gamma * (gamma - 1.0) * np.maximum(init.internal_energy[fluid], 0.0))
    else:
        c = np.ones_like(rho)
    speed = c + np.linalg.norm(init.velocity[fluid], axis=1)
    return cfl * float(np.min(spacing / np.maximum(speed, 1e-300)))
