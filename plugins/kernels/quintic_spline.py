"""Quintic-spline (M6) kernel, Schoenberg (1946); Morris, Fox & Zhu (1997); Price (2012, JCP 231, 759) eq. (17).

    W(r, h) = sigma_d / h^d * { (3 - q)^5 - 6 (2 - q)^5 + 15 (1 - q)^5    0 <= q < 1
                               { (3 - q)^5 - 6 (2 - q)^5                   1 <= q < 2
                               { (3 - q)^5                                 2 <= q < 3
                               { 0                                         q >= 3,    q = r / h,

with sigma_1 = 1/120, sigma_2 = 7 / (478 pi), sigma_3 = 1 / (120 pi): support 3h.
"""

import math

import numba

from framework.hookspecs import hookimpl
from plugins.kernels._common import ShapeKernel

SIGMA = {1: 1.0 / 120.0, 2: 7.0 / (478.0 * math.pi), 3: 1.0 / (120.0 * math.pi)}


@numba.njit(cache=True, inline="always")
def shape(q):
    """Dimensionless M6 shape f(q), W = sigma_d f(r/h) / h^d."""
    if q >= 3.0:
        return 0.0
    a = 3.0 - q
    f = a * a * a * a * a
    if q < 2.0:
        b = 2.0 - q
        f -= 6.0 * b * b * b * b * b
        if q < 1.0:
            c = 1.0 - q
            f += 15.0 * c * c * c * c * c
    return f


@numba.njit(cache=True, inline="always")
def shape_derivative(q):
    """df/dq."""
    if q >= 3.0:
        return 0.0
    a = 3.0 - q
    f = -5.0 * a * a * a * a
    if q < 2.0:
        b = 2.0 - q
        f += 30.0 * b * b * b * b
        if q < 1.0:
            c = 1.0 - q
            f -= 75.0 * c * c * c * c
    return f


@numba.njit(cache=True, inline="always")
def w(r, h, sigma, d):
    return sigma * shape(r / h) / h**d


@numba.njit(cache=True, inline="always")
def dw(r, h, sigma, d):
    return sigma * shape_derivative(r / h) / (h**d * h)


class QuinticSpline(ShapeKernel):
    name = "quintic-spline"
    description = "Quintic-spline M6 kernel, support 3h (Schoenberg 1946; Morris et al. 1997)"
    support = 3.0
    sigma = SIGMA
    jit = (w, dw)
    #: 2D, 3D: the lattice measurements of bench/kernel_eta.py (docs/reports/2026-12-kernel-eta.md);
    #: 1D: 1.0 from the Sod runs (docs/discretisation.md): the lattice rule's 0.8 keeps a 4e-4
    #: summation-density bias, 1.0 has none and L1(rho) changes < 10 % over 0.9-1.1
    eta = {1: 1.0, 2: 1.2, 3: 1.1}
    eta_range = (0.8, 2.4)


@hookimpl
def gsph_register(registry):
    registry.add_kernel(QuinticSpline)
