"""HLLC approximate Riemann solver (Toro, Spruce & Speares 1994; Toro 2009, §10.4).

Given wave-speed estimates S_L < u_L and S_R > u_R, the contact speed is S* (10.37)
and the star pressure the symmetric mean p_LR of the two sides' momentum jumps (10.42).
Returns (max(p_LR, 0), S*); vacuum data return (0, mean vacuum-front speed).
"""

from __future__ import annotations

from typing import Literal

import numba

from framework.components import JitFunction, Params, RiemannSolver
from framework.hookspecs import hookimpl
from plugins.riemann._common import (
    davis_wave_speeds,
    einfeldt_wave_speeds,
    pressure_wave_speeds,
    sound_speeds_and_vacuum,
)


@numba.njit(cache=True)
def hllc_star(rho_l, u_l, p_l, rho_r, u_r, p_r, s_l, s_r):
    """S* (10.37) and p_LR (10.42) for wave speeds s_l < u_l, s_r > u_r."""
    m_l = rho_l * (s_l - u_l)
    m_r = rho_r * (s_r - u_r)
    s_star = ((p_r - p_l) + (m_l * u_l - m_r * u_r)) / (m_l - m_r)
    p = 0.5 * ((p_l + p_r) + (m_l * (s_star - u_l) + m_r * (s_star - u_r)))
    if not p > 0.0:
        p = 0.0
    return p, s_star


@numba.njit(cache=True)
def star_pressure(rho_l, u_l, p_l, rho_r, u_r, p_r, gamma):
    """HLLC with Toro's pressure-based wave speeds (10.59)-(10.60)."""
    a_l, a_r, is_vacuum, u_vacuum = sound_speeds_and_vacuum(rho_l, u_l, p_l, rho_r, u_r, p_r, gamma)
    if is_vacuum:
        return 0.0, u_vacuum
    s_l, s_r = pressure_wave_speeds(rho_l, u_l, p_l, a_l, rho_r, u_r, p_r, a_r, gamma)
    return hllc_star(rho_l, u_l, p_l, rho_r, u_r, p_r, s_l, s_r)


@numba.njit(cache=True)
def star_davis(rho_l, u_l, p_l, rho_r, u_r, p_r, gamma):
    """HLLC with Davis's wave speeds (10.48)."""
    a_l, a_r, is_vacuum, u_vacuum = sound_speeds_and_vacuum(rho_l, u_l, p_l, rho_r, u_r, p_r, gamma)
    if is_vacuum:
        return 0.0, u_vacuum
    s_l, s_r = davis_wave_speeds(u_l, a_l, u_r, a_r)
    return hllc_star(rho_l, u_l, p_l, rho_r, u_r, p_r, s_l, s_r)


@numba.njit(cache=True)
def star_einfeldt(rho_l, u_l, p_l, rho_r, u_r, p_r, gamma):
    """HLLC with Einfeldt's Roe-averaged wave speeds (10.52)-(10.54)."""
    a_l, a_r, is_vacuum, u_vacuum = sound_speeds_and_vacuum(rho_l, u_l, p_l, rho_r, u_r, p_r, gamma)
    if is_vacuum:
        return 0.0, u_vacuum
    s_l, s_r = einfeldt_wave_speeds(rho_l, u_l, a_l, rho_r, u_r, a_r)
    return hllc_star(rho_l, u_l, p_l, rho_r, u_r, p_r, s_l, s_r)


_STARS = {"pressure": star_pressure, "davis": star_davis, "einfeldt": star_einfeldt}


class HLLC(RiemannSolver):
    """HLLC: p* and u* = S* from the two-wave-plus-contact approximate fan."""

    name = "hllc"
    description = "HLLC approximate Riemann solver (Toro, Spruce & Speares 1994)"
    sod_tolerance = 0.35  # wave_speeds=einfeldt: p* -35 % on sod-standard; u* up to -34 %

    class Params(Params):
        #: S_L, S_R estimate: Toro (10.59)-(10.60), Davis (10.48), Einfeldt (10.52)-(10.54)
        wave_speeds: Literal["pressure", "davis", "einfeldt"] = "pressure"

    def star_function(self) -> JitFunction:
        return JitFunction(_STARS[self.params.wave_speeds])


@hookimpl
def gsph_register(registry):
    registry.add_riemann_solver(HLLC)
