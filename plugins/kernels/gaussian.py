"""Truncated Gaussian kernel, Gingold & Monaghan (1977); Monaghan (1992) eq. (2.5), cut at 3h.

    W(r, h) = sigma_d / h^d (exp(-q^2) - exp(-9))   for q = r / h < 3, else 0,

shifted by exp(-9) so that W is continuous at the support 3h, and normalised for the
truncation and the shift (with E = exp(-9)):

    1 / sigma_1 = sqrt(pi) erf(3) - 6 E
    1 / sigma_2 = pi (1 - 10 E)
    1 / sigma_3 = pi^(3/2) erf(3) - 42 pi E
"""

import math

import numba

from framework.hookspecs import hookimpl
from plugins.kernels._common import ShapeKernel

#: exp(-q^2) at the support q = 3
EDGE = math.exp(-9.0)
SIGMA = {
    1: 1.0 / (math.sqrt(math.pi) * math.erf(3.0) - 6.0 * EDGE),
    2: 1.0 / (math.pi * (1.0 - 10.0 * EDGE)),
    3: 1.0 / (math.pi**1.5 * math.erf(3.0) - 42.0 * math.pi * EDGE),
}


@numba.njit(cache=True, inline="always")
def shape(q):
    """f(q) = exp(-q^2) - exp(-9) for q < 3, else 0."""
    if q >= 3.0:
        return 0.0
    return math.exp(-q * q) - EDGE


@numba.njit(cache=True, inline="always")
def shape_derivative(q):
    """f'(q) = -2 q exp(-q^2)."""
    if q >= 3.0:
        return 0.0
    return -2.0 * q * math.exp(-q * q)


@numba.njit(cache=True, inline="always")
def w(r, h, sigma, d):
    return sigma * shape(r / h) / h**d


@numba.njit(cache=True, inline="always")
def dw(r, h, sigma, d):
    return sigma * shape_derivative(r / h) / (h**d * h)


class Gaussian(ShapeKernel):
    name = "gaussian"
    description = "Gaussian kernel truncated at 3h, normalised for the truncation (Gingold & Monaghan 1977)"
    support = 3.0
    sigma = SIGMA
    jit = (w, dw)
    #: from the lattice measurements of bench/kernel_eta.py (docs/reports/2026-12-kernel-eta.md)
    eta = {1: 1.0, 2: 1.0, 3: 1.0}
    eta_range = (0.8, 2.4)


@hookimpl
def gsph_register(registry):
    registry.add_kernel(Gaussian)
