"""Wendland C4 kernel, Wendland (1995); normalised as in Dehnen & Aly (2012) Table 1, support H = 2h.

With s = r / H (see :mod:`plugins.kernels._wendland` for the convention):

    1D:      W = C_1 / H   (1 - s)^5 (1 + 5s + 8s^2),         C_1 = 3/2
    2D, 3D:  W = C_d / H^d (1 - s)^6 (1 + 6s + 35/3 s^2),     C_2 = 9 / pi, C_3 = 495 / (32 pi)

for s < 1, else 0; the Fourier transform is non-negative (no pairing instability).
"""

import math

import numba

from framework.hookspecs import hookimpl
from plugins.kernels._wendland import WendlandKernel


@numba.njit(cache=True, inline="always")
def shape_1d(s):
    """psi_{1,2}(s) = (1 - s)^5 (1 + 5s + 8s^2)."""
    if s >= 1.0:
        return 0.0
    t = 1.0 - s
    t2 = t * t
    return t2 * t2 * t * (1.0 + s * (5.0 + 8.0 * s))


@numba.njit(cache=True, inline="always")
def shape_1d_derivative(s):
    """psi_{1,2}'(s) = -14 s (1 - s)^4 (1 + 4s)."""
    if s >= 1.0:
        return 0.0
    t = 1.0 - s
    t2 = t * t
    return -14.0 * s * t2 * t2 * (1.0 + 4.0 * s)


@numba.njit(cache=True, inline="always")
def shape(s):
    """psi_{3,2}(s) = (1 - s)^6 (1 + 6s + 35/3 s^2)."""
    if s >= 1.0:
        return 0.0
    t = 1.0 - s
    t2 = t * t
    return t2 * t2 * t2 * (1.0 + s * (6.0 + 35.0 / 3.0 * s))


@numba.njit(cache=True, inline="always")
def shape_derivative(s):
    """psi_{3,2}'(s) = -56/3 s (1 - s)^5 (1 + 5s)."""
    if s >= 1.0:
        return 0.0
    t = 1.0 - s
    t2 = t * t
    return -56.0 / 3.0 * s * t2 * t2 * t * (1.0 + 5.0 * s)


@numba.njit(cache=True, inline="always")
def w(r, h, sigma, d):
    s = 0.5 * r / h
    return sigma * (shape_1d(s) if d == 1 else shape(s)) / h**d


@numba.njit(cache=True, inline="always")
def dw(r, h, sigma, d):
    s = 0.5 * r / h
    return 0.5 * sigma * (shape_1d_derivative(s) if d == 1 else shape_derivative(s)) / (h**d * h)


class WendlandC4(WendlandKernel):
    name = "wendland-c4"
    description = "Wendland C4 kernel, support 2h (Wendland 1995; Dehnen & Aly 2012 normalisation)"
    C = {1: 3.0 / 2.0, 2: 9.0 / math.pi, 3: 495.0 / (32.0 * math.pi)}
    jit = (w, dw)
    #: from the lattice measurements of bench/kernel_eta.py (docs/reports/2026-12-kernel-eta.md)
    eta = {1: 1.4, 2: 1.5, 3: 1.5}
    eta_range = (1.2, 2.4)


@hookimpl
def gsph_register(registry):
    registry.add_kernel(WendlandC4)
