"""Wendland C6 kernel, Wendland (1995); normalised as in Dehnen & Aly (2012) Table 1, support H = 2h.

With s = r / H (see :mod:`plugins.kernels._wendland` for the convention):

    1D:      W = C_1 / H   (1 - s)^7 (1 + 7s + 19s^2 + 21s^3),   C_1 = 55/32
    2D, 3D:  W = C_d / H^d (1 - s)^8 (1 + 8s + 25s^2 + 32s^3),   C_2 = 78 / (7 pi), C_3 = 1365 / (64 pi)

for s < 1, else 0; the Fourier transform is non-negative (no pairing instability).
"""

import math

import numba

from framework.hookspecs import hookimpl
from plugins.kernels._wendland import WendlandKernel


@numba.njit(cache=True, inline="always")
def shape_1d(s):
    """psi_{1,3}(s) = (1 - s)^7 (1 + 7s + 19s^2 + 21s^3)."""
    if s >= 1.0:
        return 0.0
    t = 1.0 - s
    t2 = t * t
    return t2 * t2 * t2 * t * (1.0 + s * (7.0 + s * (19.0 + 21.0 * s)))


@numba.njit(cache=True, inline="always")
def shape_1d_derivative(s):
    """psi_{1,3}'(s) = -6 s (1 - s)^6 (3 + 18s + 35s^2)."""
    if s >= 1.0:
        return 0.0
    t = 1.0 - s
    t2 = t * t
    return -6.0 * s * t2 * t2 * t2 * (3.0 + s * (18.0 + 35.0 * s))


@numba.njit(cache=True, inline="always")
def shape(s):
    """psi_{3,3}(s) = (1 - s)^8 (1 + 8s + 25s^2 + 32s^3)."""
    if s >= 1.0:
        return 0.0
    t = 1.0 - s
    t2 = t * t
    t4 = t2 * t2
    return t4 * t4 * (1.0 + s * (8.0 + s * (25.0 + 32.0 * s)))


@numba.njit(cache=True, inline="always")
def shape_derivative(s):
    """psi_{3,3}'(s) = -22 s (1 - s)^7 (1 + 7s + 16s^2)."""
    if s >= 1.0:
        return 0.0
    t = 1.0 - s
    t2 = t * t
    return -22.0 * s * t2 * t2 * t2 * t * (1.0 + s * (7.0 + 16.0 * s))


@numba.njit(cache=True, inline="always")
def w(r, h, sigma, d):
    s = 0.5 * r / h
    return sigma * (shape_1d(s) if d == 1 else shape(s)) / h**d


@numba.njit(cache=True, inline="always")
def dw(r, h, sigma, d):
    s = 0.5 * r / h
    return 0.5 * sigma * (shape_1d_derivative(s) if d == 1 else shape_derivative(s)) / (h**d * h)


class WendlandC6(WendlandKernel):
    name = "wendland-c6"
    description = "Wendland C6 kernel, support 2h (Wendland 1995; Dehnen & Aly 2012 normalisation)"
    C = {1: 55.0 / 32.0, 2: 78.0 / (7.0 * math.pi), 3: 1365.0 / (64.0 * math.pi)}
    jit = (w, dw)
    #: from the lattice measurements of bench/kernel_eta.py (docs/reports/2026-12-kernel-eta.md)
    eta = {1: 1.4, 2: 1.5, 3: 1.5}
    eta_range = (1.3, 2.4)


@hookimpl
def gsph_register(registry):
    registry.add_kernel(WendlandC6)
