"""Gresho-Chan vortex: the exact steady solution (Gresho & Chan 1990; Liska & Wendroff 2003, sec. 4.6).

A rotating vortex of uniform density rho = 1 whose pressure gradient balances the
centrifugal force, dp/dr = rho v_phi^2 / r, so it is steady for any gamma (5/3 in
Liska & Wendroff). With r the distance from the centre:

    v_phi(r) = 5 r                              r < 0.2
             = 2 - 5 r                          0.2 <= r < 0.4
             = 0                                r >= 0.4

    p(r)     = 5 + 12.5 r^2                     r < 0.2
             = 9 + 12.5 r^2 - 20 r + 4 ln(5 r)  0.2 <= r < 0.4
             = 3 + 4 ln 2                       r >= 0.4
"""

from __future__ import annotations

import numpy as np

DENSITY, GAMMA = 1.0, 5.0 / 3.0


def azimuthal_velocity(r) -> np.ndarray:
    r = np.asarray(r, float)
    return np.where(r < 0.2, 5.0 * r, np.where(r < 0.4, 2.0 - 5.0 * r, 0.0))


def pressure(r) -> np.ndarray:
    r = np.asarray(r, float)
    middle = 9.0 + 12.5 * r**2 - 20.0 * r + 4.0 * np.log(5.0 * np.clip(r, 0.2, 0.4))
    return np.where(r < 0.2, 5.0 + 12.5 * r**2, np.where(r < 0.4, middle, 3.0 + 4.0 * np.log(2.0)))


def polar(offset: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Radius and the unit azimuthal vector e_phi = (-y, x) / r of offsets (n, 2) from the
    centre (e_phi = 0 at the centre)."""
    r = np.hypot(offset[:, 0], offset[:, 1])
    safe = np.where(r > 0, r, 1.0)
    e_phi = np.stack([-offset[:, 1], offset[:, 0]], axis=1) / safe[:, None]
    return r, np.where(r[:, None] > 0, e_phi, 0.0)


def state(offset) -> dict[str, np.ndarray]:
    """Density, velocity (n, 2) and pressure at ``offset`` (n, 2) from the vortex centre."""
    r, e_phi = polar(np.asarray(offset, float).reshape(-1, 2))
    return {"density": np.full(r.size, DENSITY), "velocity": azimuthal_velocity(r)[:, None] * e_phi,
            "pressure": pressure(r)}
