"""The exact solution of a 1D Riemann problem, as a problem's ``exact`` returns it (shock tubes).

:func:`riemann_profile` samples the exact solution of the ideal-gas Riemann problem with
states ``left``, ``right`` (each (rho, u, p)) meeting at ``x0`` at t = 0, at the points ``x``
and time ``t``: the solution depends on xi = (x - x0) / t only (Toro 2009, §4.5, vacuum
§4.6); at t = 0 it is the initial discontinuity. :func:`riemann_waves` gives the wave
pattern (star state, wave kinds and speeds), e.g. to check that waves stay apart. Both
evaluate gsph's exact solver (:mod:`plugins.riemann.exact`).
"""

from __future__ import annotations

import numpy as np


def riemann_profile(x, t: float, left, right, x0: float = 0.0, gamma: float = 1.4) -> dict[str, np.ndarray]:
    """``{"density", "velocity", "pressure"}`` at the points ``x`` (any shape) and time ``t``."""
    from plugins.riemann.exact import sample  # noqa: PLC0415 (numba: importing a problem stays light)

    x = np.asarray(x, float)
    if t <= 0:
        side = x < x0
        return {"density": np.where(side, left[0], right[0]), "velocity": np.where(side, left[1], right[1]),
                "pressure": np.where(side, left[2], right[2])}
    rho, u, p = sample((x - x0) / t, left, right, gamma)
    return {"density": rho, "velocity": u, "pressure": p}


def riemann_waves(left, right, gamma: float = 1.4):
    """The wave pattern of the Riemann problem (:class:`plugins.riemann.exact.Waves`): ``p_star``,
    ``u_star``, the star densities, each wave's kind and its (slowest, fastest) speeds."""
    from plugins.riemann.exact import waves  # noqa: PLC0415

    return waves(left, right, gamma)
