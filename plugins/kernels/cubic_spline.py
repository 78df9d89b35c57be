"""Cubic-spline (M4) kernel, Monaghan & Lattanzio (1985); Monaghan (1992) eq. (2.6).

    W(r, h) = sigma_d / h^d * { 1 - 3/2 q^2 + 3/4 q^3    0 <= q < 1
                               { 1/4 (2 - q)^3           1 <= q < 2
                               { 0                       q >= 2,        q = r / h,

with sigma_1 = 2/3, sigma_2 = 10 / (7 pi), sigma_3 = 1 / pi, so that W integrates to 1.
"""

import math

import numba

from framework.hookspecs import hookimpl
from plugins.kernels._common import ShapeKernel

SIGMA = {1: 2.0 / 3.0, 2: 10.0 / (7.0 * math.pi), 3: 1.0 / math.pi}
SIGMA_1, SIGMA_2, SIGMA_3 = SIGMA[1], SIGMA[2], SIGMA[3]


@numba.njit(cache=True, inline="always")
def shape(q):
    """Dimensionless M4 shape f(q), W = sigma_d f(r/h) / h^d."""
    if q < 1.0:
        return 1.0 - 1.5 * q * q + 0.75 * q * q * q
    if q < 2.0:
        t = 2.0 - q
        return 0.25 * t * t * t
    return 0.0


@numba.njit(cache=True, inline="always")
def shape_derivative(q):
    """df/dq."""
    if q < 1.0:
        return -3.0 * q + 2.25 * q * q
    if q < 2.0:
        t = 2.0 - q
        return -0.75 * t * t
    return 0.0


@numba.njit(cache=True, inline="always")
def w(r, h, sigma, d):
    return sigma * shape(r / h) / h**d


@numba.njit(cache=True, inline="always")
def dw(r, h, sigma, d):
    return sigma * shape_derivative(r / h) / (h**d * h)


class CubicSpline(ShapeKernel):
    name = "cubic-spline"
    description = "Cubic-spline M4 kernel, support 2h (Monaghan & Lattanzio 1985)"
    support = 2.0
    sigma = SIGMA
    jit = (w, dw)
    #: kept at 1.2 (docs/kernels.md); the lattice rules of bench/kernel_eta.py give 1.8, 1.5, 1.6
    eta = {1: 1.2, 2: 1.2, 3: 1.2}
    eta_range = (0.9, 2.4)


@hookimpl
def gsph_register(registry):
    registry.add_kernel(CubicSpline)
