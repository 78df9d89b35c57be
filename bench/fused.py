"""The ceiling: one step of GSPH Method 2 hand-fused into bare numba loops.

The same step as ``framework.run`` with ``method = gsph-method2`` (Cartesian axes),
``riemann = hllc``, ``integrator = euler`` and continuity density, 1D or 2D, written
the way one would by hand for a single combination, with no composition, no neighbour
list and no per-particle work arrays:

1. one parallel pass: Euler update of x (old velocity), v, rho, U; h = eta (m/rho)^(1/d);
   the equation of state;
2. bin the particles into cells of width support * h_min (the counting sort of
   :mod:`framework.neighbours`), the largest h per cell, dilated over the cells within
   support * h_max, so that a particle's gather radius 0.5 support (h_i + H_cell)
   covers every j with |r_ij| < support (h_i + h_j)/2;
3. one parallel pass: each particle gathers its neighbours straight from the cells,
   accumulates the ahead/behind sums (35)-(38) in registers, solves its two Riemann
   problems per axis and writes its rates (39)-(41), (31)-(33) and dt_i (42).

:func:`check` compares the rates with the framework's after one step (they agree to
round-off: only the order of the neighbour sums differs).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from framework.neighbours import CELL_SPREAD, _bin, _bounds, _cell_range, _counting_sort, _grid, _unit, cell_widths
from plugins.kernels.cubic_spline import SIGMA_1, SIGMA_2, shape
from plugins.riemann.hllc import star_pressure as hllc_star

SUPPORT = 2.0


@numba.njit(cache=True, parallel=True)
def update(x, v, rho, U, acc, dU, drho, m, fixed, dt, eta, gamma, h, e, p, c):
    """Pass 1: Euler (31)-(33), h and the equation of state (4), (7)."""
    n, d = x.shape
    for i in numba.prange(n):
        for k in range(d):
            x[i, k] = x[i, k] + dt * v[i, k]
        if fixed[i]:
            continue
        v2 = 0.0
        for k in range(d):
            v[i, k] = v[i, k] + dt * acc[i, k]
            v2 += v[i, k] * v[i, k]
        rho[i] = rho[i] + dt * drho[i]
        U[i] = U[i] + dt * dU[i]
        ratio = m[i] / rho[i]
        h[i] = eta * (ratio if d == 1 else math.sqrt(ratio))
        e[i] = U[i] - 0.5 * v2
        p[i] = (gamma - 1.0) * rho[i] * e[i]
        c[i] = math.sqrt(gamma * p[i] / rho[i]) if p[i] > 0 and rho[i] > 0 else 0.0


@numba.njit(cache=True)
def cell_h_max(cell, h, hc):
    hc[:] = 0.0
    for i in range(cell.shape[0]):
        hc[cell[i]] = max(hc[cell[i]], h[i])


@numba.njit(cache=True, parallel=True)
def dilate(src, dst, ncell, period, slot, reach):
    """dst[c] = max of src over the cells within ``reach`` cells of c along one slot."""
    n1, n2 = ncell[1], ncell[2]
    nc = ncell[slot]
    for c in numba.prange(src.shape[0]):
        coord = (c // (n1 * n2), (c // n2) % n1, c % n2)[slot]
        best = 0.0
        lo, hi = coord - reach, coord + reach
        if period[slot] > 0:
            if hi - lo + 1 >= nc:
                lo, hi = 0, nc - 1
        else:
            lo, hi = max(lo, 0), min(hi, nc - 1)
        stride = n1 * n2 if slot == 0 else (n2 if slot == 1 else 1)
        base = c - coord * stride
        for a in range(lo, hi + 1):
            best = max(best, src[base + (a % nc) * stride])
        dst[c] = best


@numba.njit(cache=True, inline="always")
def kernel(r, h, d):
    q = r / h
    if d == 1:
        return SIGMA_1 * shape(q) / h
    return SIGMA_2 * shape(q) / (h * h)


@numba.njit(cache=True, inline="always")
def mean(total, m0, own):
    return total / m0 if m0 > 0.0 else own


@numba.njit(cache=True, inline="always")
def length(dx_ah, m_ah, dx_be, m_be, h_i):
    if m_ah > 0.0 and m_be > 0.0:
        return dx_ah / m_ah + dx_be / m_be
    if m_ah > 0.0:
        return 2.0 * dx_ah / m_ah
    if m_be > 0.0:
        return 2.0 * dx_be / m_be
    return 2.0 * h_i


@numba.njit(cache=True, parallel=True)
def force(x, v, m, rho, p, c, h, fixed, lo, size, ncell, period, cell, order, start, hc, gamma,
          acc, dU, drho, dt_i):
    """Pass 3: gather, sums (35)-(38) in registers, two HLLC problems per axis, (39)-(42)."""
    n, d = x.shape
    off = 3 - d
    for i in numba.prange(n):
        for k in range(d):
            acc[i, k] = 0.0
        dU[i] = 0.0
        drho[i] = 0.0
        dt_i[i] = np.inf
        if fixed[i]:
            continue
        h_i = h[i]
        reach_i = 0.5 * SUPPORT * (h_i + hc[cell[i]])
        a1, b1 = 0, 0
        if d == 2:
            a1, b1 = _cell_range(_unit(x[i, 0], lo[1], size[1], period[1]), reach_i, 1.0 / size[1], ncell[1], period[1])
        a2, b2 = _cell_range(_unit(x[i, d - 1], lo[2], size[2], period[2]), reach_i, 1.0 / size[2], ncell[2], period[2])
        n2 = ncell[2]
        sa0, sb0, sa1, sb1 = a2, b2, 0, -1
        if a2 < 0:
            sa0, sb0, sa1, sb1 = a2 + n2, n2 - 1, 0, b2
        elif b2 >= n2:
            sa0, sb0, sa1, sb1 = a2, n2 - 1, 0, b2 - n2
        # ahead (a) / behind (b) sums per axis: M0, rho, p, v, |dx|
        a0m = a0r = a0p = a0v = a0x = 0.0
        b0m = b0r = b0p = b0v = b0x = 0.0
        a1m = a1r = a1p = a1v = a1x = 0.0
        b1m = b1r = b1p = b1v = b1x = 0.0
        for u1 in range(a1, b1 + 1):
            base = (u1 % ncell[1]) * n2
            for seg in range(2):
                sa, sb = (sa0, sb0) if seg == 0 else (sa1, sb1)
                if sb < sa:
                    continue
                for t in range(start[base + sa], start[base + sb + 1]):
                    k = order[t]
                    if k == i:
                        continue
                    s0 = x[k, 0] - x[i, 0]
                    if period[off] > 0:
                        s0 -= period[off] * np.rint(s0 / period[off])
                    s1 = 0.0
                    if d == 2:
                        s1 = x[k, 1] - x[i, 1]
                        if period[2] > 0:
                            s1 -= period[2] * np.rint(s1 / period[2])
                    r2 = s0 * s0 + s1 * s1
                    reach = 0.5 * SUPPORT * (h_i + h[k])
                    if r2 >= reach * reach or r2 == 0.0:
                        continue
                    r = math.sqrt(r2)
                    w = m[k] / rho[k] * kernel(r, 0.5 * (h_i + h[k]), d)
                    cos = s0 / r
                    if cos > 0.0:
                        wq = w * cos
                        a0m += wq
                        a0r += wq * rho[k]
                        a0p += wq * p[k]
                        a0v += wq * v[k, 0]
                        a0x += wq * abs(s0)
                    elif cos < 0.0:
                        wq = -w * cos
                        b0m += wq
                        b0r += wq * rho[k]
                        b0p += wq * p[k]
                        b0v += wq * v[k, 0]
                        b0x += wq * abs(s0)
                    if d == 2:
                        cos = s1 / r
                        if cos > 0.0:
                            wq = w * cos
                            a1m += wq
                            a1r += wq * rho[k]
                            a1p += wq * p[k]
                            a1v += wq * v[k, 1]
                            a1x += wq * abs(s1)
                        elif cos < 0.0:
                            wq = -w * cos
                            b1m += wq
                            b1r += wq * rho[k]
                            b1p += wq * p[k]
                            b1v += wq * v[k, 1]
                            b1x += wq * abs(s1)
        div_v = 0.0
        div_pv = 0.0
        dt_min = np.inf
        for q in range(d):
            if q == 0:
                am, ar, ap, av, ax, bm, br, bp, bv, bx = a0m, a0r, a0p, a0v, a0x, b0m, b0r, b0p, b0v, b0x
            else:
                am, ar, ap, av, ax, bm, br, bp, bv, bx = a1m, a1r, a1p, a1v, a1x, b1m, b1r, b1p, b1v, b1x
            v_iq = v[i, q]
            dx_iq = length(ax, am, bx, bm, h_i)
            p_ah, v_ah = hllc_star(rho[i], v_iq, p[i], mean(ar, am, rho[i]), mean(av, am, v_iq),
                                   mean(ap, am, p[i]), gamma)
            p_be, v_be = hllc_star(mean(br, bm, rho[i]), mean(bv, bm, v_iq), mean(bp, bm, p[i]),
                                   rho[i], v_iq, p[i], gamma)
            div_v += 2.0 * (v_ah - v_be) / dx_iq
            acc[i, q] = -(2.0 * (p_ah - p_be) / dx_iq) / rho[i]
            div_pv += 2.0 * (p_ah * v_ah - p_be * v_be) / dx_iq
            dt_min = min(dt_min, 0.5 * dx_iq / math.sqrt(c[i] * c[i] + v_iq * v_iq))
        drho[i] = -rho[i] * div_v
        dU[i] = -div_pv / rho[i]
        dt_i[i] = dt_min


class FusedStep:
    """The fused step on copies of a refreshed framework state (``Simulation.state``)."""

    def __init__(self, state, box, eta: float, gamma: float):
        f = state.fields
        self.d = state.dimension
        if self.d > 2:
            raise ValueError("the fused ceiling is written for 1D and 2D")
        self.x, self.v = f["position"].copy(), f["velocity"].copy()
        self.m, self.rho, self.U = f["mass"].copy(), f["density"].copy(), f["total_energy"].copy()
        self.h, self.e = f["smoothing_length"].copy(), f["internal_energy"].copy()
        self.p, self.c = f["pressure"].copy(), f["sound_speed"].copy()
        self.fixed = state.fixed.copy()
        n = len(state)
        self.acc, self.dU, self.drho, self.dt_i = np.zeros((n, self.d)), np.zeros(n), np.zeros(n), np.zeros(n)
        self.period = np.zeros(3)
        self.period[3 - self.d:] = np.asarray(box, float)[: self.d]
        self.eta, self.gamma = float(eta), float(gamma)
        self.cell, self.order = np.empty(n, np.int64), np.empty(n, np.int64)
        self.rates()

    def rates(self) -> float:
        x, h, period = self.x, self.h, self.period
        lo, hi, h_min, h_max = _bounds(x, h, period)
        reach = SUPPORT * max(h_min, h_max / CELL_SPREAD)
        size, ncell = _grid(lo, hi, period, cell_widths(reach), 2 * x.shape[0] + 64)
        n_cells = int(ncell.prod())
        start = np.empty(n_cells + 1, np.int64)
        _bin(x, lo, size, ncell, period, self.cell)
        _counting_sort(self.cell, self.order, start)
        hc, tmp = np.empty(n_cells), np.empty(n_cells)
        cell_h_max(self.cell, h, hc)
        for slot in range(3 - self.d, 3):
            dilate(hc, tmp, ncell, period, slot, int(math.ceil(SUPPORT * h_max / size[slot])) + 1)
            hc, tmp = tmp, hc
        force(x, self.v, self.m, self.rho, self.p, self.c, h, self.fixed, lo, size, ncell, period, self.cell,
              self.order, start, hc, self.gamma, self.acc, self.dU, self.drho, self.dt_i)
        return float(self.dt_i.min())

    def step(self, dt: float) -> float:
        update(self.x, self.v, self.rho, self.U, self.acc, self.dU, self.drho, self.m, self.fixed, dt,
               self.eta, self.gamma, self.h, self.e, self.p, self.c)
        return self.rates()


def check(sim, dt: float) -> float:
    """Largest relative difference between the fused rates and the framework's after one
    step from the refreshed state of ``sim`` (set up, rates computed); sim is advanced."""
    fused = FusedStep(sim.state, sim.problem.periodic_box(), sim.method.params.eta, sim.problem.gamma)
    fused.step(dt)
    sim.integrator.advance(sim.state, dt, sim.method.evolved, sim._stage)
    sim.method.refresh(sim.state)
    sim.rates()
    r = sim.state.rates
    worst = 0.0
    for ours, theirs in ((r["velocity"], fused.acc), (r["total_energy"], fused.dU), (r["density"], fused.drho)):
        scale = max(float(np.abs(ours).max()), 1e-300)
        worst = max(worst, float(np.abs(ours - theirs).max()) / scale)
    return worst
