"""What GSPH Methods 1 and 2 share (the paper's Section 5): the ahead/behind projected
weights (26)-(27), the projected averages with the missing-side rule, the axis frames
of Method 2 (Cartesian or eigen), and the method class.

Per particle i, axis q (unit vector x_q) and neighbour k, with cos = (r_k - r_i).x_q / |r_k - r_i|:

    W_ikq^ah = W_ik cos   if cos > 0, else 0                                  (26)
    W_ikq^be = W_ik |cos| if cos < 0, else 0                                  (27)
    <f_iq^side> = sum_k (m_k/rho_k) f_k W_ikq^side / M0_iq^side,
    M0_iq^side = sum_k (m_k/rho_k) W_ikq^side                                 (23)-(25), (35)-(38)

Missing-side rule (DESIGN.md): a side with no neighbour (M0 = 0) takes the particle's
own state, and its interface distance <Delta x> that of the other side; with both
sides empty each side gets h_i (so <Delta x_iq> = 2 h_i > 0): equal states on both
sides, the axis contributes nothing, and nothing divides by zero.

The accumulated sums live in a work array ``sums[slot, side, q, f]`` with one row per
numba thread (side 0 = ahead, 1 = behind; f = 0 is M0): the thread computing particle i
clears its row, accumulates i's sums and uses them before it moves on, so the array is
a few KB whatever N (a row per particle was 128-160 B per particle).
"""

from __future__ import annotations

import math
from typing import ClassVar

import numba
import numpy as np

from framework.codegen import DW
from plugins.methods._common import SPHMethod, SPHParams, separation

AHEAD, BEHIND = 0, 1
#: the quantity f = M0 of ``sums[slot, side, q, f]``; the methods name the others
M0 = 0
#: Jacobi sweeps are capped here; a 3x3 symmetric matrix converges in 4-6.
JACOBI_SWEEPS = 32


class GSPHParams(SPHParams):
    """GSPH parameters: h = eta (m/rho)^(1/d); density by continuity (31) unless ``summation``."""


@numba.njit(cache=True, inline="always")
def projected_weight(w, cos):
    """(26)-(27): (side, weight) = (AHEAD, w cos) if cos > 0, (BEHIND, w |cos|) if cos < 0, (-1, 0)."""
    if cos > 0.0:
        return AHEAD, w * cos
    if cos < 0.0:
        return BEHIND, -w * cos
    return -1, 0.0


@numba.njit(cache=True, inline="always")
def side_mean(sums, slot, side, q, f, own):
    """<f_iq^side> = sums / M0 (23)-(25), (35)-(37); the particle's own value if M0 = 0."""
    m0 = sums[slot, side, q, M0]
    if m0 > 0.0:
        return sums[slot, side, q, f] / m0
    return own


@numba.njit(cache=True, inline="always")
def interface_length(sums, slot, q, f, h_i):
    """<Delta x_iq> = <Delta x_iq^ah> + <Delta x_iq^be> (25), (38) with the missing-side rule."""
    m_ah = sums[slot, AHEAD, q, M0]
    m_be = sums[slot, BEHIND, q, M0]
    if m_ah > 0.0 and m_be > 0.0:
        return sums[slot, AHEAD, q, f] / m_ah + sums[slot, BEHIND, q, f] / m_be
    if m_ah > 0.0:
        return 2.0 * sums[slot, AHEAD, q, f] / m_ah
    if m_be > 0.0:
        return 2.0 * sums[slot, BEHIND, q, f] / m_be
    return 2.0 * h_i


@numba.njit(cache=True, inline="always")
def clear_sums(sums, slot):
    for side in range(2):
        for q in range(sums.shape[2]):
            for f in range(sums.shape[3]):
                sums[slot, side, q, f] = 0.0


@numba.njit(cache=True, inline="always")
def start_particle(i, sums, acc, dU, drho, dt_i):
    """Zero particle i's rates and time step and this thread's row of ``sums``; return the row."""
    dt_i[i] = np.inf
    slot = numba.get_thread_id()
    clear_sums(sums, slot)
    for q in range(acc.shape[1]):
        acc[i, q] = 0.0
    dU[i] = 0.0
    drho[i] = 0.0
    return slot


@numba.njit(cache=True, inline="always")
def velocity_along(v, k, a0, a1, a2):
    """v_k . a for a direction a given by 3 components (the unused ones are ignored)."""
    d = v.shape[1]
    out = v[k, 0] * a0
    if d > 1:
        out += v[k, 1] * a1
    if d > 2:
        out += v[k, 2] * a2
    return out


@numba.njit(cache=True, inline="always")
def axis_component(axes, i, q, a0, a1, a2):
    """x*_iq . a, the component of a (3 components, padded with zeros) along axis q of i."""
    d = axes.shape[2]
    out = axes[i, q, 0] * a0
    if d > 1:
        out += axes[i, q, 1] * a1
    if d > 2:
        out += axes[i, q, 2] * a2
    return out


@numba.njit(cache=True, inline="always")
def velocity_on_axis(v, k, axes, i, q):
    """v_k . x*_iq."""
    out = 0.0
    for r in range(v.shape[1]):
        out += v[k, r] * axes[i, q, r]
    return out


@numba.njit(cache=True, inline="always")
def orient(a0, a1, a2):
    """Sign convention of an eigenvector: its largest component (the first one on ties) is positive."""
    big = a0
    if abs(a1) > abs(big):
        big = a1
    if abs(a2) > abs(big):
        big = a2
    if big < 0.0:
        return -a0, -a1, -a2
    return a0, a1, a2


@numba.njit(cache=True)
def jacobi_eigen3(a, vec):
    """Cyclic Jacobi iteration for the symmetric 3x3 ``a`` (overwritten: its diagonal ends
    up holding the eigenvalues); the eigenvectors are written as the columns of ``vec``."""
    for r in range(3):
        for s in range(3):
            vec[r, s] = 1.0 if r == s else 0.0
    for _ in range(JACOBI_SWEEPS):
        off = a[0, 1] * a[0, 1] + a[0, 2] * a[0, 2] + a[1, 2] * a[1, 2]
        diag = a[0, 0] * a[0, 0] + a[1, 1] * a[1, 1] + a[2, 2] * a[2, 2]
        if off <= 1e-32 * (diag + off):
            break
        for pq in range(3):
            p = 0 if pq < 2 else 1
            q = 1 if pq == 0 else 2
            apq = a[p, q]
            if apq == 0.0:
                continue
            theta = (a[q, q] - a[p, p]) / (2.0 * apq)
            t = 1.0 / (abs(theta) + math.sqrt(theta * theta + 1.0))
            if theta < 0.0:
                t = -t
            cs = 1.0 / math.sqrt(t * t + 1.0)
            sn = t * cs
            for r in range(3):  # A J
                arp, arq = a[r, p], a[r, q]
                a[r, p] = cs * arp - sn * arq
                a[r, q] = sn * arp + cs * arq
            for r in range(3):  # J^T (A J)
                apr, aqr = a[p, r], a[q, r]
                a[p, r] = cs * apr - sn * aqr
                a[q, r] = sn * apr + cs * aqr
            for r in range(3):  # V J
                vrp, vrq = vec[r, p], vec[r, q]
                vec[r, p] = cs * vrp - sn * vrq
                vec[r, q] = sn * vrp + cs * vrq


@numba.njit(cache=True, inline="always")
def set_cartesian(axes, i):
    d = axes.shape[1]
    for q in range(d):
        for r in range(d):
            axes[i, q, r] = 1.0 if q == r else 0.0


@numba.njit(cache=True)
def eigen_axes_2d(d00, d01, d11, gap_floor, axes, i):
    """Eigenvectors of the symmetric 2x2 strain rate [[d00, d01], [d01, d11]] in closed
    form, largest eigenvalue first; Cartesian if the eigenvalue gap is <= gap_floor."""
    half = 0.5 * (d00 - d11)
    radius = math.sqrt(half * half + d01 * d01)
    if 2.0 * radius <= gap_floor:
        set_cartesian(axes, i)
        return
    theta = 0.5 * math.atan2(d01, half)
    a0, a1, _ = orient(math.cos(theta), math.sin(theta), 0.0)
    b0, b1, _ = orient(-math.sin(theta), math.cos(theta), 0.0)
    axes[i, 0, 0], axes[i, 0, 1] = a0, a1
    axes[i, 1, 0], axes[i, 1, 1] = b0, b1


@numba.njit(cache=True)
def eigen_axes_3d(a, vec, gap_floor, axes, i):
    """Eigenvectors of the symmetric 3x3 strain rate ``a`` (Jacobi), largest eigenvalue first.

    All three eigenvalues separated by more than gap_floor: the eigenvectors. Exactly one
    near-degenerate pair: the distinct eigenvector n, completed in the degenerate plane by
    the Cartesian axis least aligned with n (first on ties), made orthogonal to n, and
    n x that. Otherwise (near-isotropic strain, uniform flow, rotation): Cartesian.
    """
    jacobi_eigen3(a, vec)
    o0, o1, o2 = 0, 1, 2  # sort eigenvalues descending (stable)
    if a[o1, o1] > a[o0, o0]:
        o0, o1 = o1, o0
    if a[o2, o2] > a[o1, o1]:
        o1, o2 = o2, o1
        if a[o1, o1] > a[o0, o0]:
            o0, o1 = o1, o0
    split01 = a[o0, o0] - a[o1, o1] > gap_floor
    split12 = a[o1, o1] - a[o2, o2] > gap_floor
    if split01 and split12:
        axes[i, 0, 0], axes[i, 0, 1], axes[i, 0, 2] = orient(vec[0, o0], vec[1, o0], vec[2, o0])
        axes[i, 1, 0], axes[i, 1, 1], axes[i, 1, 2] = orient(vec[0, o1], vec[1, o1], vec[2, o1])
        axes[i, 2, 0], axes[i, 2, 1], axes[i, 2, 2] = orient(vec[0, o2], vec[1, o2], vec[2, o2])
        return
    if not (split01 or split12):
        set_cartesian(axes, i)
        return
    col = o0 if split01 else o2
    n0, n1, n2 = orient(vec[0, col], vec[1, col], vec[2, col])
    j = 0  # Cartesian axis least aligned with n
    if abs(n1) < abs(n0):
        j = 1
    if abs(n2) < min(abs(n0), abs(n1)):
        j = 2
    n_j = n0 if j == 0 else (n1 if j == 1 else n2)
    t0, t1, t2 = -n_j * n0, -n_j * n1, -n_j * n2
    if j == 0:
        t0 += 1.0
    elif j == 1:
        t1 += 1.0
    else:
        t2 += 1.0
    norm = math.sqrt(t0 * t0 + t1 * t1 + t2 * t2)
    t0, t1, t2 = orient(t0 / norm, t1 / norm, t2 / norm)
    b0, b1, b2 = orient(n1 * t2 - n2 * t1, n2 * t0 - n0 * t2, n0 * t1 - n1 * t0)
    first = 0 if split01 else 2  # keep the largest-eigenvalue-first order
    others = (1, 2) if split01 else (0, 1)
    axes[i, first, 0], axes[i, first, 1], axes[i, first, 2] = n0, n1, n2
    axes[i, others[0], 0], axes[i, others[0], 1], axes[i, others[0], 2] = t0, t1, t2
    axes[i, others[1], 0], axes[i, others[1], 1], axes[i, others[1], 2] = b0, b1, b2


def eigen_frames(x, v, m, rho, c, h, fixed, offsets, indices, box, eigen_gap, strain, axes):
    """Method 2 eigen axes: principal axes of the symmetric part of the SPH velocity gradient

        (grad v)_ab = sum_k (m_k/rho_k) (v_k - v_i)_a (grad_i W_ik)_b,

    ordered by decreasing eigenvalue and oriented by :func:`orient`. Eigenvalues closer than
    eigen_gap (|grad v|_F + c_i/h_i) are degenerate (Cartesian fallback, see the helpers).
    ``strain`` is a (threads, 2, 3, 3) scratch array (matrix, eigenvectors; a row per numba
    thread, as the sums of the rate loops). 2D and 3D only: in 1D
    the single axis is +x.
    """
    n, d = x.shape
    for i in numba.prange(n):
        set_cartesian(axes, i)
        if fixed[i]:
            continue
        g00 = g01 = g02 = g10 = g11 = g12 = g20 = g21 = g22 = 0.0
        for jj in range(offsets[i], offsets[i + 1]):
            k = indices[jj]
            s0, s1, s2 = separation(x, i, k, box)  # r_k - r_i
            r = math.sqrt(s0 * s0 + s1 * s1 + s2 * s2)
            if r == 0.0:
                continue
            f = -m[k] / rho[k] * DW(r, 0.5 * (h[i] + h[k])) / r  # (m_k/rho_k) grad_i W_ik = f (r_k - r_i)
            w0 = v[k, 0] - v[i, 0]
            w1 = v[k, 1] - v[i, 1]
            w2 = v[k, 2] - v[i, 2] if d > 2 else 0.0
            g00 += w0 * f * s0
            g01 += w0 * f * s1
            g02 += w0 * f * s2
            g10 += w1 * f * s0
            g11 += w1 * f * s1
            g12 += w1 * f * s2
            g20 += w2 * f * s0
            g21 += w2 * f * s1
            g22 += w2 * f * s2
        norm = math.sqrt(g00 * g00 + g01 * g01 + g02 * g02 + g10 * g10 + g11 * g11 + g12 * g12
                         + g20 * g20 + g21 * g21 + g22 * g22)
        gap_floor = eigen_gap * (norm + c[i] / h[i])
        if d == 2:
            eigen_axes_2d(g00, 0.5 * (g01 + g10), g11, gap_floor, axes, i)
        else:
            slot = numba.get_thread_id()
            a = strain[slot, 0]
            a[0, 0], a[1, 1], a[2, 2] = g00, g11, g22
            a[0, 1] = a[1, 0] = 0.5 * (g01 + g10)
            a[0, 2] = a[2, 0] = 0.5 * (g02 + g20)
            a[1, 2] = a[2, 1] = 0.5 * (g12 + g21)
            eigen_axes_3d(a, strain[slot, 1], gap_floor, axes, i)


class GSPHMethod(SPHMethod):
    """Godunov SPH: the paper's evolved variables rho (31), v (32), U (33); a Riemann solver."""

    requires = ("kernel", "riemann")
    Params = GSPHParams
    #: the paper's explicit update (31)-(33); the predictor-corrector is no more accurate
    #: at equal cost for these first-order methods (measured, docs/theory.md)
    default_integrator = "euler"
    #: quantities accumulated per (particle, side, axis), M0 included
    n_sums: ClassVar[int] = 0

    def sums(self) -> np.ndarray:
        """The rate loops' per-thread rows of sums (see the module docstring)."""
        return self.thread_rows("sums", (2, self.dimension, self.n_sums))

    def thread_rows(self, name: str, tail: tuple[int, ...]) -> np.ndarray:
        """A zeroed work array ``[slot, *tail]`` with one row per numba thread, kept between
        calls. Rows start 128-byte aligned and at least 1 KB apart: two threads never write
        the same cache line (adjacent rows were false sharing: 2 threads ran Method 2's
        rate loop no faster than 1)."""
        rows = self.__dict__.setdefault("_rows", {})
        if (name, tail) not in rows:
            threads, size = numba.config.NUMBA_NUM_THREADS, int(np.prod(tail))
            stride = max(128, -(-size // 16) * 16 + 16)  # in float64: whole 128-byte blocks and a gap
            base = np.zeros((threads + 1) * stride)
            first = (-base.ctypes.data % 128) // 8
            inner = tuple(int(np.prod(tail[k + 1:])) * 8 for k in range(len(tail)))
            rows[name, tail] = np.lib.stride_tricks.as_strided(
                base[first:first + threads * stride], shape=(threads, *tail), strides=(stride * 8, *inner))
        return rows[name, tail]
