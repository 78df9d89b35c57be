"""GSPH Method 2 (the paper's Section 5.2): two Riemann problems per particle and axis.

For each axis x*_iq of particle i (Cartesian, or the principal axes of the strain rate
with ``axes = "eigen"``), the neighbours' states averaged with the ahead/behind weights
(26)-(27) define two imaginary particles (35)-(38). Two Riemann problems along x*_iq,
(i | ahead) and (behind | i) (the behind state is the left one), give p_iq^Rah, v_iq^Rah
and p_iq^Rbe, v_iq^Rbe; with <Delta x_is> = <Delta x_is^ah> + <Delta x_is^be>:

    <div v>_i    = 2 sum_s (v_is^Rah - v_is^Rbe) / <Delta x_is>                            (39)
    <grad p_q>_i = 2 sum_s (p_is^Rah - p_is^Rbe) x*_is . x_q / <Delta x_is>                (40)
    <div pv>_i   = 2 sum_s (p_is^Rah v_is^Rah - p_is^Rbe v_is^Rbe) / <Delta x_is>         (41)*
    then (31)-(33);  dt = min_i min_q (<Delta x_iq> / 2) / sqrt(C_i^2 + (v_i . x*_iq)^2)  (42)

(*) printed with "+": we take the difference, the conservative form of (18) (docs/theory.md).
"""

from __future__ import annotations

import math
from typing import Literal

import numba
import numpy as np
from pydantic import Field

from framework.codegen import STAR, W
from framework.hookspecs import hookimpl
from plugins.methods._common import min_or_nan, separation
from plugins.methods.gsph.base import (
    AHEAD,
    BEHIND,
    M0,
    GSPHMethod,
    GSPHParams,
    axis_component,
    eigen_frames,
    interface_length,
    projected_weight,
    side_mean,
    start_particle,
    velocity_on_axis,
)

#: the quantities f of sums[slot, side, q, f] (a row per numba thread) after M0 (f = 0):
#: rho (35), p (36), v . x* (37), |Delta x| (38)
SUM_RHO, SUM_P, SUM_V, SUM_DX = 1, 2, 3, 4
N_SUMS = SUM_DX + 1


def method2_rates(x, v, m, rho, p, c, h, fixed, offsets, indices, box, axes, gamma, sums, acc, dU, drho, dt_i):
    """Rates (39)-(41) into (31)-(33) of Method 2 on the axes ``axes[i, q, :]`` = x*_iq;
    returns the time-step limit (42) for cfl = 1 (``dt_i``: scratch, inf for the fixed particles)."""
    n, d = x.shape
    for i in numba.prange(n):
        slot = start_particle(i, sums, acc, dU, drho, dt_i)  # this thread's row of the sums
        if fixed[i]:
            continue
        for jj in range(offsets[i], offsets[i + 1]):
            k = indices[jj]
            s0, s1, s2 = separation(x, i, k, box)  # r_k - r_i
            r = math.sqrt(s0 * s0 + s1 * s1 + s2 * s2)
            if r == 0.0:
                continue
            w = m[k] / rho[k] * W(r, 0.5 * (h[i] + h[k]))
            for q in range(d):
                dx_ikq = axis_component(axes, i, q, s0, s1, s2)  # (r_k - r_i) . x*_iq
                side, w_q = projected_weight(w, dx_ikq / r)  # (26)-(27)
                if side < 0:
                    continue
                sums[slot, side, q, M0] += w_q
                sums[slot, side, q, SUM_RHO] += w_q * rho[k]  # (35)
                sums[slot, side, q, SUM_P] += w_q * p[k]  # (36)
                sums[slot, side, q, SUM_V] += w_q * velocity_on_axis(v, k, axes, i, q)  # (37)
                sums[slot, side, q, SUM_DX] += w_q * abs(dx_ikq)  # (38)
        grad_p0 = grad_p1 = grad_p2 = 0.0
        div_v = 0.0
        div_pv = 0.0
        dt_min = np.inf
        for q in range(d):
            v_iq = velocity_on_axis(v, i, axes, i, q)
            rho_ah = side_mean(sums, slot, AHEAD, q, SUM_RHO, rho[i])
            p_ah = side_mean(sums, slot, AHEAD, q, SUM_P, p[i])
            v_ah = side_mean(sums, slot, AHEAD, q, SUM_V, v_iq)
            rho_be = side_mean(sums, slot, BEHIND, q, SUM_RHO, rho[i])
            p_be = side_mean(sums, slot, BEHIND, q, SUM_P, p[i])
            v_be = side_mean(sums, slot, BEHIND, q, SUM_V, v_iq)
            dx_iq = interface_length(sums, slot, q, SUM_DX, h[i])
            # the two Riemann problems along x*_iq: (i | ahead) and (behind | i)
            p_Rah, v_Rah = STAR(rho[i], v_iq, p[i], rho_ah, v_ah, p_ah, gamma)
            p_Rbe, v_Rbe = STAR(rho_be, v_be, p_be, rho[i], v_iq, p[i], gamma)
            div_v += 2.0 * (v_Rah - v_Rbe) / dx_iq  # (39)
            g = 2.0 * (p_Rah - p_Rbe) / dx_iq  # (40)
            grad_p0 += g * axes[i, q, 0]
            if d > 1:
                grad_p1 += g * axes[i, q, 1]
            if d > 2:
                grad_p2 += g * axes[i, q, 2]
            div_pv += 2.0 * (p_Rah * v_Rah - p_Rbe * v_Rbe) / dx_iq  # (41), difference
            dt_min = min(dt_min, 0.5 * dx_iq / math.sqrt(c[i] * c[i] + v_iq * v_iq))  # (42)
        acc[i, 0] = -grad_p0 / rho[i]  # (32)
        if d > 1:
            acc[i, 1] = -grad_p1 / rho[i]
        if d > 2:
            acc[i, 2] = -grad_p2 / rho[i]
        drho[i] = -rho[i] * div_v  # (31)
        dU[i] = -div_pv / rho[i]  # (33)
        dt_i[i] = dt_min
    return min_or_nan(dt_i)


class Method2Params(GSPHParams):
    axes: Literal["cartesian", "eigen"] = Field(
        "cartesian", description="projection axes: Cartesian, or principal axes of the strain rate")
    eigen_gap: float = Field(
        1e-3, ge=0, description="eigen axes: eigenvalues closer than eigen_gap (|grad v| + c/h) "
        "count as degenerate and fall back to Cartesian axes")


class GSPHMethod2(GSPHMethod):
    name = "gsph-method2"
    description = ("Godunov SPH Method 2: two Riemann problems per particle and axis, Cartesian "
                   "or strain eigen-axes (Molteni & Bilello, Sec. 5.2, eqs. 35-42)")
    Params = Method2Params
    loops = (method2_rates, eigen_frames)
    n_sums = N_SUMS

    def frames(self, state) -> np.ndarray:
        """x*_iq for every particle: Cartesian (and in 1D always +x), or eigen axes, recomputed here."""
        n, d = len(state), self.dimension
        axes = self.work("axes", (n, d, d))
        if self.params.axes == "cartesian" or d == 1:
            axes[:] = np.eye(d)
            return axes
        f, nb = state.fields, self.neighbours
        self.jit.eigen_frames(f["position"], f["velocity"], f["mass"], f["density"], f["sound_speed"],
                              f["smoothing_length"], state.fixed, nb.offsets, nb.indices, self.box,
                              self.params.eigen_gap, self.thread_rows("strain", (2, 3, 3)), axes)
        return axes

    def derivatives(self, state):
        axes = self.frames(state)
        return self.jit.method2_rates(
            *self.loop_arguments(state), axes, self.gamma, self.sums(), state.rates["velocity"],
            state.rates["total_energy"], self.density_rate(state), self.work("dt", (len(state),)))


@hookimpl
def gsph_register(registry):
    registry.add_method(GSPHMethod2)
