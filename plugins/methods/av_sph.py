"""Standard SPH with Monaghan artificial viscosity: the paper's (12)-(15).

    Drho_i/Dt = rho_i sum_k (m_k/rho_k) (v_i - v_k) . grad_i W_ik          (12, sign corrected)
    Dv_i/Dt   = - sum_k m_k (p_i/rho_i^2 + p_k/rho_k^2 + Pi_ik) grad_i W_ik   (13) + AV
    DU_i/Dt   = - (1/rho_i) sum_k (m_k/rho_k) (p_i v_i + p_k v_k) . grad_i W_ik
                - sum_k m_k Pi_ik (v_i + v_k)/2 . grad_i W_ik                (14) + AV
    Pi_ik = (-alpha c_ik mu_ik + beta mu_ik^2) / rho_ik  if v_ik . r_ik < 0, else 0,
    mu_ik = h_ik v_ik . r_ik / (r_ik^2 + epsilon h_ik^2)                    (Monaghan 1992, 4.1)

with W_ik = W(r_ik, h_ik), h_ik = (h_i + h_k)/2, and bars denoting pair means. Density by
summation (15) by default. Time step, (19)-style:
dt_i = h_i / (sqrt(c_i^2 + v_i^2) + 1.2 (alpha c_i + beta max_k |mu_ik|)).
"""

from __future__ import annotations

import math
from typing import Literal

import numba
import numpy as np
from pydantic import Field

from framework.codegen import DW
from framework.hookspecs import hookimpl
from plugins.methods._common import (
    GradientParams,
    SPHMethod,
    SPHParams,
    corrected,
    correction_matrices,
    min_or_nan,
    row_dot,
    separation,
    store_rates,
)


def av_sph_rates(x, v, m, rho, p, c, h, fixed, offsets, indices, box,
                 alpha, beta, epsilon, paper_energy, corr, linear_exact, acc, dU, drho, dt_i):
    """Rates (12)-(14) with artificial viscosity; returns min_i dt_i for cfl = 1
    (``dt_i``: scratch, inf for the fixed particles)."""
    n, d = x.shape
    for i in numba.prange(n):
        dt_i[i] = np.inf
        a0 = a1 = a2 = 0.0
        du = 0.0
        dr = 0.0
        mu_max = 0.0
        if not fixed[i]:
            for jj in range(offsets[i], offsets[i + 1]):
                k = indices[jj]
                s0, s1, s2 = separation(x, i, k, box)  # r_k - r_i
                r = math.sqrt(s0 * s0 + s1 * s1 + s2 * s2)
                if r == 0.0:
                    continue
                h_ik = 0.5 * (h[i] + h[k])
                g = -DW(r, h_ik) / r  # grad_i W_ik = g * (r_k - r_i)
                g0, g1, g2 = g * s0, g * s1, g * s2
                w0 = v[i, 0] - v[k, 0]
                w1 = v[i, 1] - v[k, 1] if d > 1 else 0.0
                w2 = v[i, 2] - v[k, 2] if d > 2 else 0.0
                vr = -(w0 * s0 + w1 * s1 + w2 * s2)  # v_ik . r_ik with r_ik = r_i - r_k
                pi_ik = 0.0
                if vr < 0.0:
                    mu = h_ik * vr / (r * r + epsilon * h_ik * h_ik)
                    mu_max = max(mu_max, -mu)
                    pi_ik = (-alpha * 0.5 * (c[i] + c[k]) * mu + beta * mu * mu) / (0.5 * (rho[i] + rho[k]))
                if linear_exact:  # i's terms take E_i^-T grad_i W_ik, k's terms E_k^-T grad_i W_ik
                    gi0, gi1, gi2 = corrected(corr, i, g0, g1, g2, d)
                    gk0, gk1, gk2 = corrected(corr, k, g0, g1, g2, d)
                else:
                    gi0, gi1, gi2 = gk0, gk1, gk2 = g0, g1, g2
                wi, wk = m[k] * p[i] / (rho[i] * rho[i]), m[k] * p[k] / (rho[k] * rho[k])
                wv = 0.5 * m[k] * pi_ik
                a0 -= wi * gi0 + wk * gk0 + wv * (gi0 + gk0)
                a1 -= wi * gi1 + wk * gk1 + wv * (gi1 + gk1)
                a2 -= wi * gi2 + wk * gk2 + wv * (gi2 + gk2)
                vi_gi, vk_gi = row_dot(v, i, gi0, gi1, gi2), row_dot(v, k, gi0, gi1, gi2)
                vi_gk, vk_gk = row_dot(v, i, gk0, gk1, gk2), row_dot(v, k, gk0, gk1, gk2)
                if paper_energy:  # (14) as printed
                    flux = m[k] * (p[i] * vi_gi + p[k] * vk_gk) / (rho[i] * rho[k])
                else:  # the total-energy partner of (13) (Monaghan 1997)
                    flux = wi * vk_gi + wk * vi_gk
                du -= flux + 0.5 * wv * (vi_gi + vk_gi + vi_gk + vk_gk)
                dr += m[k] / rho[k] * (vi_gi - vk_gi)
            v2 = 0.0
            for q in range(d):
                v2 += v[i, q] * v[i, q]
            dt_i[i] = h[i] / (math.sqrt(c[i] * c[i] + v2) + 1.2 * (alpha * c[i] + beta * mu_max))
        store_rates(i, a0, a1, a2, du, rho[i] * dr, acc, dU, drho)
    return min_or_nan(dt_i)


class AVParams(SPHParams, GradientParams):
    density: Literal["summation", "continuity"] = "summation"
    alpha: float = Field(1.0, ge=0, description="linear artificial-viscosity coefficient")
    beta: float = Field(2.0, ge=0, description="quadratic (von Neumann-Richtmyer) coefficient")
    epsilon: float = Field(0.01, gt=0, description="mu singularity guard, h^2 units")
    energy: Literal["paper", "monaghan"] = Field(
        "paper", description="total-energy equation: (14) as printed, or the form that is the "
        "exact work of the forces (13), -sum m_k (p_i v_k/rho_i^2 + p_k v_i/rho_k^2).grad W")


class AVSPH(SPHMethod):
    name = "av-sph"
    description = "Standard SPH (12)-(15) with Monaghan artificial viscosity (Monaghan 1992)"
    Params = AVParams
    loops = (av_sph_rates, correction_matrices)
    #: converges on Sod where the cubic spline stalls (docs/discretisation.md)
    default_kernel = "quintic-spline"

    def derivatives(self, state):
        prm = self.params
        corr, linear_exact = self.correction(state)
        return self.jit.av_sph_rates(
            *self.loop_arguments(state), prm.alpha, prm.beta, prm.epsilon, prm.energy == "paper", corr,
            linear_exact, state.rates["velocity"], state.rates["total_energy"], self.density_rate(state),
            self.work("dt", (len(state),)))


@hookimpl
def gsph_register(registry):
    registry.add_method(AVSPH)
