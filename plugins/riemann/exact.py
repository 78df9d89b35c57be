"""Exact Riemann solver for the ideal-gas Euler equations (Toro 2009, ch. 4).

``star`` solves f(p) = f_L(p) + f_R(p) + (u_R - u_L) = 0 (4.5) by Newton's method (4.44)
from Toro's adaptive starting guess (§9.5.2), kept inside a bracket of the root so it
cannot leave p > 0 (bisection in log p where a Newton step would), converged to
|dp| <= 1e-10 p. ``sample`` evaluates the self-similar solution at xi = (x - x0)/t for
every wave pattern, vacuum included (§4.5, §4.6); ``waves`` returns the pattern itself.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from framework.components import JitFunction, RiemannSolver
from framework.hookspecs import hookimpl
from plugins.riemann._common import (
    adaptive_guess,
    pressure_function,
    rarefaction_velocity,
    sound_speed,
    sound_speeds_and_vacuum,
    trrs_pressure,
)

TOL = 1e-10
MAX_ITER = 50

RAREFACTION, SHOCK, NO_WAVE = 0, 1, 2
_KINDS = {RAREFACTION: "rarefaction", SHOCK: "shock", NO_WAVE: "none"}


@numba.njit(cache=True)
def newton_star(rho_l, u_l, p_l, a_l, rho_r, u_r, p_r, a_r, gamma):
    """p_star and u_star (4.9) for data that do not generate vacuum.

    If f(p_min) >= 0 both waves are rarefactions and the TRRS p_star (4.46) is exact.
    Otherwise the root is bracketed by [p_min, p_max] (f(p_max) >= 0) or [p_max, inf);
    f is increasing and concave (Toro §4.3.1), so Newton steps from below the root stay
    below it, and a step leaving the bracket is replaced by sqrt(lo hi).
    """
    du = u_r - u_l
    p_min = min(p_l, p_r)
    p_max = max(p_l, p_r)
    f_l, _ = pressure_function(p_min, rho_l, p_l, a_l, gamma)
    f_r, _ = pressure_function(p_min, rho_r, p_r, a_r, gamma)
    f = (f_l + f_r) + du
    if f >= 0.0:
        p = p_min if f == 0.0 else trrs_pressure(u_l, p_l, a_l, u_r, p_r, a_r, gamma)
        return p, rarefaction_velocity(p, u_l, p_l, a_l, u_r, p_r, a_r, gamma)
    f_l, _ = pressure_function(p_max, rho_l, p_l, a_l, gamma)
    f_r, _ = pressure_function(p_max, rho_r, p_r, a_r, gamma)
    f = (f_l + f_r) + du
    if f >= 0.0:
        lo, hi = p_min, p_max
    else:
        lo, hi = p_max, math.inf
    p = adaptive_guess(rho_l, u_l, p_l, a_l, rho_r, u_r, p_r, a_r, gamma)
    if not lo < p < hi:
        p = lo if hi == math.inf else math.sqrt(lo * hi)
    for _ in range(MAX_ITER):
        f_l, df_l = pressure_function(p, rho_l, p_l, a_l, gamma)
        f_r, df_r = pressure_function(p, rho_r, p_r, a_r, gamma)
        f = (f_l + f_r) + du
        if f < 0.0:
            lo = p
        elif f > 0.0:
            hi = p
        else:
            break
        dp = f / (df_l + df_r)
        if abs(dp) <= TOL * p:
            p -= dp
            break
        p -= dp
        if not lo < p < hi:
            p = math.sqrt(lo * hi)
    f_l, _ = pressure_function(p, rho_l, p_l, a_l, gamma)
    f_r, _ = pressure_function(p, rho_r, p_r, a_r, gamma)
    return p, 0.5 * (u_l + u_r) + 0.5 * (f_r - f_l)


@numba.njit(cache=True)
def star(rho_l, u_l, p_l, rho_r, u_r, p_r, gamma):
    """Exact (p_star, u_star); (0.0, mean vacuum-front speed) for vacuum data (§4.6)."""
    a_l, a_r, is_vacuum, u_vacuum = sound_speeds_and_vacuum(rho_l, u_l, p_l, rho_r, u_r, p_r, gamma)
    if is_vacuum:
        return 0.0, u_vacuum
    return newton_star(rho_l, u_l, p_l, a_l, rho_r, u_r, p_r, a_r, gamma)


@numba.njit(cache=True)
def pattern(rho_l, u_l, p_l, rho_r, u_r, p_r, gamma):
    """Star state and wave speeds: (p*, u*, rho*_L, rho*_R, kind_L, lo_L, hi_L, kind_R,
    lo_R, hi_R, vacuum). A wave spans lo <= xi <= hi (lo == hi for a shock).

    Shock speeds (4.52), (4.59); star densities (4.50), (4.53), (4.57), (4.60); rarefaction
    heads u_K -/+ a_K and tails u* -/+ a*_K (4.55), (4.62); vacuum fronts (§4.6).
    """
    a_l, a_r, is_vacuum, u = sound_speeds_and_vacuum(rho_l, u_l, p_l, rho_r, u_r, p_r, gamma)
    if is_vacuum:
        g = 2.0 / (gamma - 1.0)
        if rho_l > 0.0:
            kind_l, lo_l, hi_l = RAREFACTION, u_l - a_l, u_l + g * a_l
        else:
            kind_l, lo_l, hi_l = NO_WAVE, u, u
        if rho_r > 0.0:
            kind_r, lo_r, hi_r = RAREFACTION, u_r - g * a_r, u_r + a_r
        else:
            kind_r, lo_r, hi_r = NO_WAVE, u, u
        return 0.0, u, 0.0, 0.0, kind_l, lo_l, hi_l, kind_r, lo_r, hi_r, True
    p, u = newton_star(rho_l, u_l, p_l, a_l, rho_r, u_r, p_r, a_r, gamma)
    g6 = (gamma - 1.0) / (gamma + 1.0)
    z = 0.5 * (gamma - 1.0) / gamma
    c = 0.5 * (gamma + 1.0) / gamma
    r = p / p_l
    if p > p_l:
        rho_sl = rho_l * (r + g6) / (g6 * r + 1.0)
        kind_l = SHOCK
        lo_l = hi_l = u_l - a_l * math.sqrt(c * r + z)
    else:
        rho_sl = rho_l * r ** (1.0 / gamma)
        kind_l, lo_l, hi_l = RAREFACTION, u_l - a_l, u - a_l * r ** z
    r = p / p_r
    if p > p_r:
        rho_sr = rho_r * (r + g6) / (g6 * r + 1.0)
        kind_r = SHOCK
        lo_r = hi_r = u_r + a_r * math.sqrt(c * r + z)
    else:
        rho_sr = rho_r * r ** (1.0 / gamma)
        kind_r, lo_r, hi_r = RAREFACTION, u + a_r * r ** z, u_r + a_r
    return p, u, rho_sl, rho_sr, kind_l, lo_l, hi_l, kind_r, lo_r, hi_r, False


@numba.njit(cache=True)
def sample_many(xi, rho_l, u_l, p_l, rho_r, u_r, p_r, gamma):
    """(rho, u, p) at each xi (Toro §4.5, Fig. 4.14; fans (4.56), (4.63)).

    Vacuum (generated, or a side with rho_K <= 0) is rho = p = 0 with u = xi, the
    velocity that makes u continuous across the vacuum fronts.
    """
    p_s, u_s, rho_sl, rho_sr, _, lo_l, hi_l, _, lo_r, hi_r, is_vacuum = pattern(
        rho_l, u_l, p_l, rho_r, u_r, p_r, gamma)
    a_l = sound_speed(rho_l, p_l, gamma)
    a_r = sound_speed(rho_r, p_r, gamma)
    g1 = gamma - 1.0
    gp = gamma + 1.0
    n = xi.shape[0]
    rho = np.empty(n)
    u = np.empty(n)
    p = np.empty(n)
    for i in range(n):
        x = xi[i]
        if x <= u_s:
            if x < lo_l:
                rho[i], u[i], p[i] = (rho_l, u_l, p_l) if rho_l > 0.0 else (0.0, x, 0.0)
            elif x < hi_l:
                c = max(2.0 / gp + g1 / (gp * a_l) * (u_l - x), 0.0)
                rho[i] = rho_l * c ** (2.0 / g1)
                u[i] = 2.0 / gp * (a_l + 0.5 * g1 * u_l + x)
                p[i] = p_l * c ** (2.0 * gamma / g1)
            else:
                rho[i], u[i], p[i] = (0.0, x, 0.0) if is_vacuum else (rho_sl, u_s, p_s)
        else:
            if x > hi_r:
                rho[i], u[i], p[i] = (rho_r, u_r, p_r) if rho_r > 0.0 else (0.0, x, 0.0)
            elif x > lo_r:
                c = max(2.0 / gp - g1 / (gp * a_r) * (u_r - x), 0.0)
                rho[i] = rho_r * c ** (2.0 / g1)
                u[i] = 2.0 / gp * (-a_r + 0.5 * g1 * u_r + x)
                p[i] = p_r * c ** (2.0 * gamma / g1)
            else:
                rho[i], u[i], p[i] = (0.0, x, 0.0) if is_vacuum else (rho_sr, u_s, p_s)
    return rho, u, p


def sample(xi, left, right, gamma=1.4):
    """Exact solution (rho, u, p) at xi = (x - x0)/t; ``left``/``right`` are (rho, u, p).

    A state with rho = 0 is a vacuum side (Toro §4.6.1-4.6.2).
    """
    xi = np.asarray(xi, float)
    rho, u, p = sample_many(np.ascontiguousarray(xi).ravel(), *map(float, left), *map(float, right),
                            float(gamma))
    return rho.reshape(xi.shape), u.reshape(xi.shape), p.reshape(xi.shape)


@dataclass(frozen=True)
class Waves:
    """Wave pattern of the exact solution; speeds are values of xi = (x - x0)/t.

    ``left``/``right`` are "shock", "rarefaction" or "none" (a vacuum side); each wave
    spans ``left_speeds = (lo, hi)`` (lo == hi for a shock; (head, tail) for a left
    rarefaction, whose tail is the vacuum front when ``vacuum``).
    """

    p_star: float
    u_star: float
    rho_star_left: float
    rho_star_right: float
    left: str
    left_speeds: tuple[float, float]
    right: str
    right_speeds: tuple[float, float]
    vacuum: bool


def waves(left, right, gamma=1.4) -> Waves:
    """The :class:`Waves` of the Riemann problem ``left | right`` (each (rho, u, p))."""
    p, u, rho_sl, rho_sr, kl, lo_l, hi_l, kr, lo_r, hi_r, vac = pattern(
        *map(float, left), *map(float, right), float(gamma))
    return Waves(p, u, rho_sl, rho_sr, _KINDS[kl], (lo_l, hi_l), _KINDS[kr], (lo_r, hi_r), bool(vac))


class Exact(RiemannSolver):
    """Exact solver: Newton iteration on Toro's pressure function (4.5), tolerance 1e-10."""

    name = "exact"
    description = "Exact Riemann solver, Newton iteration on the pressure function (Toro 2009, ch. 4)"
    sod_tolerance = 1e-12  # the reference itself

    def star_function(self) -> JitFunction:
        return JitFunction(star)


@hookimpl
def gsph_register(registry):
    registry.add_riemann_solver(Exact)
