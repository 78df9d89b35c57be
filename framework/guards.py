"""Numerical guards of a run's state: the first unphysical particle, density and pressure
floors, particles outside the domain, and the conserved totals (docs/stability.md)."""

from __future__ import annotations

import numba
import numpy as np


class NumericalInstabilityError(RuntimeError):
    """The state became unphysical; the message names step, time, particle, field and value."""

    def __init__(self, step: int, t: float, particle: int, field: str, value: float, reason: str = ""):
        self.step, self.time, self.particle, self.field, self.value = step, t, particle, field, value
        why = f" ({reason})" if reason else ""
        super().__init__(f"numerical instability at step {step}, t = {t:.6g}: particle {particle} "
                         f"has {field} = {value:.6g}{why}")


@numba.njit(cache=True)
def first_bad(rho, p, v):
    """Index and field code (0 density, 1 pressure, 2 velocity) of the first particle
    with a non-finite state, density <= 0 or pressure < 0, or (-1, -1)."""
    n, d = v.shape
    for i in range(n):
        if not (rho[i] > 0.0 and np.isfinite(rho[i])):
            return i, 0
        if not (p[i] >= 0.0 and np.isfinite(p[i])):
            return i, 1
        for k in range(d):
            if not np.isfinite(v[i, k]):
                return i, 2
    return -1, -1


@numba.njit(cache=True)
def apply_floors(rho, p, e, total_energy, v, gamma, rho_floor, p_floor, fixed):
    """Raise density and pressure to the floors (U and e follow p); count the particles."""
    n, d = v.shape
    count = 0
    for i in range(n):
        if fixed[i] or not (np.isfinite(rho[i]) and np.isfinite(p[i])):
            continue
        changed = False
        if rho[i] < rho_floor:
            rho[i] = rho_floor
            changed = True
        if p[i] < p_floor:
            p[i] = p_floor
            changed = True
        if changed:
            count += 1
            e[i] = p[i] / ((gamma - 1.0) * rho[i])
            v2 = 0.0
            for k in range(d):
                v2 += v[i, k] * v[i, k]
            total_energy[i] = e[i] + 0.5 * v2
    return count


@numba.njit(cache=True)
def first_outside(x, lo, hi):
    """Index of the first particle outside [lo, hi] on some axis, or -1."""
    n, d = x.shape
    for i in range(n):
        for k in range(d):
            if x[i, k] < lo[k] or x[i, k] > hi[k]:
                return i
    return -1


@numba.njit(cache=True)
def totals(m, v, total_energy):
    """Total mass, momentum (per axis) and energy, summed in particle order."""
    n, d = v.shape
    mass, energy = 0.0, 0.0
    momentum = np.zeros(d)
    for i in range(n):
        mass += m[i]
        energy += m[i] * total_energy[i]
        for k in range(d):
            momentum[k] += m[i] * v[i, k]
    return mass, momentum, energy
