"""GSPH Method 1 (the paper's Section 5.1): one Riemann problem per neighbour pair.

For each neighbour k of i (20), a 1D Riemann problem along r_k - r_i with i as the left
state and k as the right one (21)-(22) gives p_R^ik, v_R^ik. Their projections on the
Cartesian axes, averaged with the ahead/behind weights (26)-(27), are the interface
states (23)-(25); with <Delta x_iq> = <Delta x_iq^ah> + <Delta x_iq^be>:

    <div v>_i    = 2 sum_s (<v_is^ah> - <v_is^be>) / <Delta x_is>                      (28)
    <grad p_q>_i = 2 (<p_iq^ah> - <p_iq^be>) / <Delta x_iq>                              (29)
    <div pv>_i   = 2 sum_s (<p_is^ah><v_is^ah> - <p_is^be><v_is^be>) / <Delta x_is>    (30)*
    Drho_i/Dt = -rho_i <div v>_i,  Dv_iq/Dt = -<grad p_q>_i / rho_i,
    DU_i/Dt = -<div pv>_i / rho_i                                                         (31)-(33)
    dt = min_i min_k (|r_k - r_i| / 2) / sqrt(C_i^2 + (v_i^ik)^2)      (34), times cfl

(*) printed with "+" and p_i: we take the difference of the per-axis terms, the
conservative form of the 1D update (18) (docs/theory.md).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from framework.codegen import STAR, W
from framework.hookspecs import hookimpl
from plugins.methods._common import min_or_nan, separation
from plugins.methods.gsph.base import (
    AHEAD,
    BEHIND,
    M0,
    GSPHMethod,
    interface_length,
    projected_weight,
    side_mean,
    start_particle,
    velocity_along,
)

#: the quantities f of sums[slot, side, q, f] (a row per numba thread) after M0 (f = 0):
#: p_R (23), v_R cos (24), |Delta x| (25)
SUM_P, SUM_V, SUM_DX = 1, 2, 3
N_SUMS = SUM_DX + 1


def method1_rates(x, v, m, rho, p, c, h, fixed, offsets, indices, box, gamma, sums, acc, dU, drho, dt_i):
    """Rates (28)-(33) of Method 1; returns the time-step limit (34) for cfl = 1
    (``dt_i``: scratch, inf for the fixed particles)."""
    n, d = x.shape
    for i in numba.prange(n):
        slot = start_particle(i, sums, acc, dU, drho, dt_i)  # this thread's row of the sums
        if fixed[i]:
            continue
        dt_min = np.inf
        for jj in range(offsets[i], offsets[i + 1]):
            k = indices[jj]
            s0, s1, s2 = separation(x, i, k, box)  # r_k - r_i
            r = math.sqrt(s0 * s0 + s1 * s1 + s2 * s2)
            if r == 0.0:
                continue
            e0, e1, e2 = s0 / r, s1 / r, s2 / r  # Delta r_ik hat
            # (21)-(22): the pair's Riemann problem, i left, k right
            v_i_ik = velocity_along(v, i, e0, e1, e2)
            v_k_ik = velocity_along(v, k, e0, e1, e2)
            p_R, v_R = STAR(rho[i], v_i_ik, p[i], rho[k], v_k_ik, p[k], gamma)
            # (34)
            dt_min = min(dt_min, 0.5 * r / math.sqrt(c[i] * c[i] + v_i_ik * v_i_ik))
            w = m[k] / rho[k] * W(r, 0.5 * (h[i] + h[k]))
            for q in range(d):
                cos = e0 if q == 0 else (e1 if q == 1 else e2)
                side, w_q = projected_weight(w, cos)  # (26)-(27)
                if side < 0:
                    continue
                sums[slot, side, q, M0] += w_q
                sums[slot, side, q, SUM_P] += w_q * p_R  # (23)
                sums[slot, side, q, SUM_V] += w_q * v_R * cos  # (24)
                sums[slot, side, q, SUM_DX] += w_q * abs(cos * r)  # (25)
        div_v = 0.0
        div_pv = 0.0
        for q in range(d):
            v_iq = v[i, q]
            p_ah = side_mean(sums, slot, AHEAD, q, SUM_P, p[i])
            p_be = side_mean(sums, slot, BEHIND, q, SUM_P, p[i])
            v_ah = side_mean(sums, slot, AHEAD, q, SUM_V, v_iq)
            v_be = side_mean(sums, slot, BEHIND, q, SUM_V, v_iq)
            dx_iq = interface_length(sums, slot, q, SUM_DX, h[i])
            div_v += 2.0 * (v_ah - v_be) / dx_iq  # (28)
            acc[i, q] = -2.0 * (p_ah - p_be) / (dx_iq * rho[i])  # (29), (32)
            div_pv += 2.0 * (p_ah * v_ah - p_be * v_be) / dx_iq  # (30), difference
        drho[i] = -rho[i] * div_v  # (31)
        dU[i] = -div_pv / rho[i]  # (33)
        dt_i[i] = dt_min
    return min_or_nan(dt_i)


class GSPHMethod1(GSPHMethod):
    name = "gsph-method1"
    description = ("Godunov SPH Method 1: a Riemann problem per neighbour pair, projected on "
                   "Cartesian axes (Molteni & Bilello, Sec. 5.1, eqs. 20-34)")
    loops = (method1_rates,)
    n_sums = N_SUMS

    def derivatives(self, state):
        return self.jit.method1_rates(
            *self.loop_arguments(state), self.gamma, self.sums(), state.rates["velocity"],
            state.rates["total_energy"], self.density_rate(state), self.work("dt", (len(state),)))


@hookimpl
def gsph_register(registry):
    registry.add_method(GSPHMethod1)
