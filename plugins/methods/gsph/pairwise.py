"""GSPH with one Riemann problem per pair and central pair forces (after Inutsuka 2002).

Not one of the paper's methods: its Methods 1 and 2 combine interface states per axis,
so their forces are not central and angular momentum is not conserved, which is what
spoils the paper's black-hole test (docs/black_hole.md). Here, for the pair (i, k)
with e = (r_k - r_i) / r and grad_i W_ik = grad_i W(r, (h_i + h_k)/2), the Riemann
problem along e (i left, k right) gives p*, v* and

    Dv_i/Dt = - sum_k m_k p* (1/rho_i^2 + 1/rho_k^2) grad_i W_ik
    DU_i/Dt = - sum_k m_k p* (1/rho_i^2 + 1/rho_k^2) v* e . grad_i W_ik

Both are antisymmetric in (i, k) and the force is along e: mass, momentum, angular
momentum and total energy are conserved to round-off. With p* = p the momentum
equation is SPH's (13). Density by summation (15), or the continuity equation (12).

``order = 1`` takes the particles' own states. ``order = 2`` reconstructs rho, p and
v . e at the pair midpoint (edge-based MUSCL): with Delta = q_k - q_i and the
linearly exact gradient G_i = E_i^-1 sum_k (m_k/rho_k) (q_k - q_i) grad_i W_ik,
E_i = sum_k (m_k/rho_k) (r_k - r_i) (x) grad_i W_ik, the upwind difference of i is
2 G_i . (r_k - r_i) - Delta and

    q_L = q_i + phi(2 G_i . (r_k - r_i) - Delta, Delta) / 2
    q_R = q_k - phi(2 G_k . (r_k - r_i) - Delta, Delta) / 2

with the limiter phi(a, b) of the upwind difference a and b = Delta (0 where their signs
differ): minmod (the smaller in size), van Leer (2 a b / (a + b)) or the monotonized
central limiter MC (the smallest in size of 2 a, 2 b and (a + b) / 2). A linear field
has no jump at the midpoint (no dissipation in smooth shear). A curved one keeps a jump
of order q'' |r_k - r_i|^2 with minmod; MC's phi is then the central (a + b) / 2 =
G_i . (r_k - r_i), which leaves no jump for a quadratic field, and van Leer's differs
from it at third order. At a discontinuity the upwind difference vanishes and the full
jump is kept; q_L and q_R lie between q_i and q_k (positive rho, p).
A particle whose E_i is near singular (det < DET_MIN) uses zero gradients.

Time step (Monaghan 1997 signal velocity): dt_i = h_i / max_k (c_i + c_k - 3 min(0, w_ik)),
w_ik = (v_k - v_i) . e, times cfl.
"""

from __future__ import annotations

import math
from typing import Literal

import numba
import numpy as np
from pydantic import Field

from framework.codegen import DW, STAR
from framework.hookspecs import hookimpl
from plugins.methods._common import (
    GradientParams,
    corrected,
    correction_matrices,
    invert,
    min_or_nan,
    row_dot,
    separation,
    store_rates,
)
from plugins.methods.gsph.base import GSPHMethod, GSPHParams, axis_component

#: gradient fields: rho, p, then the velocity components
RHO, P, V = 0, 1, 2
#: det(E_i) below this (E_i = I for a full, regular neighbourhood): first order at i
DET_MIN = 1e-2


def pairwise_gradients(x, v, m, rho, p, h, offsets, indices, box, grad, corr, linear_exact):
    """Linearly exact SPH gradients of rho, p and v (every particle, the fixed ones too:
    they are the right states of their neighbours): grad[i, f, :] = E_i^-1 sum_k (...);
    with ``linear_exact`` also corr[i] = E_i^-1 (as :func:`correction_matrices`, same loop)."""
    n, d = x.shape
    for i in numba.prange(n):
        e00 = e01 = e02 = e10 = e11 = e12 = e20 = e21 = e22 = 0.0
        for f in range(grad.shape[1]):
            for b in range(d):
                grad[i, f, b] = 0.0
        for jj in range(offsets[i], offsets[i + 1]):
            k = indices[jj]
            s0, s1, s2 = separation(x, i, k, box)  # r_k - r_i
            r = math.sqrt(s0 * s0 + s1 * s1 + s2 * s2)
            if r == 0.0:
                continue
            f = -m[k] / rho[k] * DW(r, 0.5 * (h[i] + h[k])) / r  # V_k grad_i W_ik = f (r_k - r_i)
            g0, g1, g2 = f * s0, f * s1, f * s2
            e00 += s0 * g0
            e01 += s0 * g1
            e02 += s0 * g2
            e10 += s1 * g0
            e11 += s1 * g1
            e12 += s1 * g2
            e20 += s2 * g0
            e21 += s2 * g1
            e22 += s2 * g2
            add_difference(grad, i, RHO, rho[k] - rho[i], g0, g1, g2)
            add_difference(grad, i, P, p[k] - p[i], g0, g1, g2)
            for a in range(d):
                add_difference(grad, i, V + a, v[k, a] - v[i, a], g0, g1, g2)
        solve_transposed(grad, i, d, e00, e01, e02, e10, e11, e12, e20, e21, e22)
        if linear_exact:
            corr[i, 0, 0] = e00
            if d > 1:
                corr[i, 0, 1], corr[i, 1, 0], corr[i, 1, 1] = e01, e10, e11
            if d > 2:
                corr[i, 0, 2], corr[i, 1, 2], corr[i, 2, 0], corr[i, 2, 1], corr[i, 2, 2] = e02, e12, e20, e21, e22
            invert(corr, i, d)


@numba.njit(cache=True, inline="always")
def add_difference(grad, i, f, dq, g0, g1, g2):
    """grad[i, f] += dq (g0, g1, g2), the components the dimension has."""
    d = grad.shape[2]
    grad[i, f, 0] += dq * g0
    if d > 1:
        grad[i, f, 1] += dq * g1
    if d > 2:
        grad[i, f, 2] += dq * g2


@numba.njit(cache=True, inline="always")
def solve_transposed(grad, i, d, e00, e01, e02, e10, e11, e12, e20, e21, e22):
    """grad[i, f] <- (E^T)^-1 grad[i, f] for every field (a linear q = c . r gives
    sum = E^T c); zero when det E < DET_MIN."""
    if d == 1:
        det = e00
    elif d == 2:
        det = e00 * e11 - e01 * e10
    else:
        det = (e00 * (e11 * e22 - e12 * e21) - e01 * (e10 * e22 - e12 * e20)
               + e02 * (e10 * e21 - e11 * e20))
    for f in range(grad.shape[1]):
        if det < DET_MIN:
            for b in range(d):
                grad[i, f, b] = 0.0
        elif d == 1:
            grad[i, f, 0] /= det
        elif d == 2:  # E^T = [[e00, e10], [e01, e11]]
            b0, b1 = grad[i, f, 0], grad[i, f, 1]
            grad[i, f, 0] = (e11 * b0 - e10 * b1) / det
            grad[i, f, 1] = (e00 * b1 - e01 * b0) / det
        else:  # Cramer's rule on E^T (rows: the columns of E)
            b0, b1, b2 = grad[i, f, 0], grad[i, f, 1], grad[i, f, 2]
            grad[i, f, 0] = (b0 * (e11 * e22 - e21 * e12) - e10 * (b1 * e22 - e21 * b2)
                             + e20 * (b1 * e12 - e11 * b2)) / det
            grad[i, f, 1] = (e00 * (b1 * e22 - e21 * b2) - b0 * (e01 * e22 - e21 * e02)
                             + e20 * (e01 * b2 - b1 * e02)) / det
            grad[i, f, 2] = (e00 * (e11 * b2 - b1 * e12) - e10 * (e01 * b2 - b1 * e02)
                             + b0 * (e01 * e12 - e11 * e02)) / det


#: limiter codes; the rate loop is compiled with one as its constant LIMITER
MINMOD, VAN_LEER, MC = 0, 1, 2
LIMITERS = {"minmod": MINMOD, "van-leer": VAN_LEER, "mc": MC}
#: the limiter of :func:`pairwise_rates`, bound per method by ``GSPHPairwise.constants``
LIMITER = MINMOD


@numba.njit(cache=True, inline="always")
def limited(up, delta, limiter):
    """phi(up, delta) of the module docstring (``limiter``: a LIMITERS code, a constant in
    the compiled loop, so no branch on it remains); 0 if signs differ."""
    if up * delta <= 0.0:
        return 0.0
    if limiter == VAN_LEER:
        return 2.0 * up * delta / (up + delta)
    if limiter == MC:
        smallest = min(2.0 * abs(up), 2.0 * abs(delta), 0.5 * abs(up + delta))
        return smallest if delta > 0.0 else -smallest
    return up if abs(up) < abs(delta) else delta


@numba.njit(cache=True, inline="always")
def velocity_gradient_along(grad, i, s0, s1, s2, e0, e1, e2, d):
    """e . (grad v)_i . s: the change of v . e from r_i to r_i + s."""
    out = e0 * axis_component(grad, i, V, s0, s1, s2)
    if d > 1:
        out += e1 * axis_component(grad, i, V + 1, s0, s1, s2)
    if d > 2:
        out += e2 * axis_component(grad, i, V + 2, s0, s1, s2)
    return out


@numba.njit(cache=True, inline="always")
def midpoint_states(q_i, q_k, up_i, up_k, second_order, limiter):
    """(q_L, q_R) at the pair midpoint from the increments 2 G . (r_k - r_i) (see the module)."""
    if not second_order:
        return q_i, q_k
    delta = q_k - q_i
    return (q_i + 0.5 * limited(up_i - delta, delta, limiter),
            q_k - 0.5 * limited(up_k - delta, delta, limiter))


def pairwise_rates(x, v, m, rho, p, c, h, fixed, offsets, indices, box, gamma, grad, corr, second_order,
                   linear_exact, continuity, acc, dU, drho, dt_i):
    """Rates of the module docstring; returns the time-step limit for cfl = 1
    (``dt_i``: scratch, inf for the fixed particles)."""
    n, d = x.shape
    for i in numba.prange(n):
        dt_i[i] = np.inf
        a0 = a1 = a2 = 0.0
        du = 0.0
        dr = 0.0
        v_sig = 2.0 * c[i]
        if not fixed[i]:
            for jj in range(offsets[i], offsets[i + 1]):
                k = indices[jj]
                s0, s1, s2 = separation(x, i, k, box)  # r_k - r_i
                r = math.sqrt(s0 * s0 + s1 * s1 + s2 * s2)
                if r == 0.0:
                    continue
                e0, e1, e2 = s0 / r, s1 / r, s2 / r
                u_i = v[i, 0] * e0
                u_k = v[k, 0] * e0
                if d > 1:
                    u_i += v[i, 1] * e1
                    u_k += v[k, 1] * e1
                if d > 2:
                    u_i += v[i, 2] * e2
                    u_k += v[k, 2] * e2
                v_sig = max(v_sig, c[i] + c[k] - 3.0 * min(0.0, u_k - u_i))
                rho_l, rho_r = midpoint_states(rho[i], rho[k], 2.0 * axis_component(grad, i, RHO, s0, s1, s2),
                                               2.0 * axis_component(grad, k, RHO, s0, s1, s2),
                                               second_order, LIMITER)
                p_l, p_r = midpoint_states(p[i], p[k], 2.0 * axis_component(grad, i, P, s0, s1, s2),
                                           2.0 * axis_component(grad, k, P, s0, s1, s2),
                                           second_order, LIMITER)
                u_l, u_r = midpoint_states(u_i, u_k, 2.0 * velocity_gradient_along(grad, i, s0, s1, s2, e0, e1, e2, d),
                                           2.0 * velocity_gradient_along(grad, k, s0, s1, s2, e0, e1, e2, d),
                                           second_order, LIMITER)
                p_star, u_star = STAR(rho_l, u_l, p_l, rho_r, u_r, p_r, gamma)
                dw = -DW(r, 0.5 * (h[i] + h[k]))  # grad_i W_ik = dw e (DW < 0 inside the support)
                if linear_exact:  # (E_i^-T / rho_i^2 + E_k^-T / rho_k^2) grad_i W_ik, v* in full
                    gi0, gi1, gi2 = corrected(corr, i, dw * e0, dw * e1, dw * e2, d)
                    gk0, gk1, gk2 = corrected(corr, k, dw * e0, dw * e1, dw * e2, d)
                    wi, wk = m[k] * p_star / (rho[i] * rho[i]), m[k] * p_star / (rho[k] * rho[k])
                    f0, f1, f2 = wi * gi0 + wk * gk0, wi * gi1 + wk * gk1, wi * gi2 + wk * gk2
                    a0 -= f0
                    a1 -= f1
                    a2 -= f2
                    # F . v* with v* = u* e + the pair-mean transverse velocity (symmetric in i, k)
                    du -= ((u_star - 0.5 * (u_i + u_k)) * (f0 * e0 + f1 * e1 + f2 * e2)
                           + 0.5 * (row_dot(v, i, f0, f1, f2) + row_dot(v, k, f0, f1, f2)))
                    if continuity:
                        dr += m[k] / rho[k] * (row_dot(v, i, gi0, gi1, gi2) - row_dot(v, k, gi0, gi1, gi2))
                else:
                    f = m[k] * p_star * (1.0 / (rho[i] * rho[i]) + 1.0 / (rho[k] * rho[k])) * dw
                    a0 -= f * e0
                    a1 -= f * e1
                    a2 -= f * e2
                    du -= f * u_star
                    if continuity:  # (12): rho_i sum_k (m_k/rho_k) (v_i - v_k) . grad_i W_ik
                        dr += m[k] / rho[k] * (u_i - u_k) * dw
            dt_i[i] = h[i] / v_sig
        store_rates(i, a0, a1, a2, du, rho[i] * dr, acc, dU, drho)
    return min_or_nan(dt_i)


class PairwiseParams(GSPHParams, GradientParams):
    density: Literal["summation", "continuity"] = "summation"
    order: Literal[1, 2] = Field(
        2, description="1: the particles' own states; 2: limited linear reconstruction at the pair midpoint")
    limiter: Literal["minmod", "van-leer", "mc"] = Field(
        "minmod", description="slope limiter of order 2 (mc: monotonized central)")


class GSPHPairwise(GSPHMethod):
    name = "gsph-pairwise"
    description = ("Godunov SPH with a Riemann problem per pair and central forces, first or second "
                   "order (after Inutsuka 2002; conserves angular momentum)")
    Params = PairwiseParams
    loops = (pairwise_gradients, pairwise_rates, correction_matrices)
    #: second order in time for a second-order method; on Sod it matches Euler's error at
    #: equal cost (cfl 0.6 against 0.3), and gravity sources need it (docs/theory.md)
    default_integrator = "predictor-corrector"
    #: converges on Sod where the cubic spline stalls (docs/discretisation.md)
    default_kernel = "quintic-spline"

    def constants(self):
        return {"LIMITER": LIMITERS[self.params.limiter]}

    def derivatives(self, state):
        f, nb, prm = state.fields, self.neighbours, self.params
        n, d = len(state), self.dimension
        grad = self.work("grad", (n, V + d, d))
        linear_exact = self.linear_exact
        if prm.order == 2:  # its loop builds E_i anyway: the correction matrices come with it
            corr = self.work("corr", (n if linear_exact else 1, d, d))
            self.jit.pairwise_gradients(f["position"], f["velocity"], f["mass"], f["density"], f["pressure"],
                                        f["smoothing_length"], nb.offsets, nb.indices, self.box, grad, corr,
                                        linear_exact)
        else:
            corr, linear_exact = self.correction(state)
        return self.jit.pairwise_rates(
            *self.loop_arguments(state), self.gamma, grad, corr, prm.order == 2, linear_exact,
            prm.density == "continuity",
            state.rates["velocity"], state.rates["total_energy"], self.density_rate(state),
            self.work("dt", (n,)))


@hookimpl
def gsph_register(registry):
    registry.add_method(GSPHPairwise)
