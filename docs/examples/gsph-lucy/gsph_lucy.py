"""Lucy quartic smoothing kernel for gsph (Lucy 1977, AJ 82, 1013), support H = 2h.

Lucy writes the kernel with support radius h; here H = 2h (the same neighbour sphere as
gsph's cubic spline). With q = r / H:

    W(r, h) = C_d / H^d (1 + 3q) (1 - q)^3     for q < 1, else 0,
    C_1 = 5/4,  C_2 = 5 / pi,  C_3 = 105 / (16 pi),

so that W integrates to 1 in each dimension, and dW/dr = C_d / H^(d+1) f'(q) with
f'(q) = -12 q (1 - q)^2.

A gsph kernel is a class with ``name``, ``description`` and ``functions(dimension)``
returning the numba pair (w, dw_dr) as ``JitFunction``s; the functions are module-level
``numba.njit(cache=True)`` so that gsph's generated loops can import and cache them. One
pair serves every dimension: ``JitFunction(w, (C_d, d))`` appends the constants to each call.
"""

import math

import numba

from framework.components import JitFunction, Kernel
from framework.hookspecs import hookimpl

#: C_d of W = C_d / H^d f(r / H)
NORMALISATION = {1: 5.0 / 4.0, 2: 5.0 / math.pi, 3: 105.0 / (16.0 * math.pi)}
#: support radius H in units of h
SUPPORT = 2.0


@numba.njit(cache=True, inline="always")
def shape(q):
    """f(q) = (1 + 3q) (1 - q)^3 for q < 1, else 0."""
    if q >= 1.0:
        return 0.0
    t = 1.0 - q
    return (1.0 + 3.0 * q) * t * t * t


@numba.njit(cache=True, inline="always")
def shape_derivative(q):
    """f'(q) = -12 q (1 - q)^2."""
    if q >= 1.0:
        return 0.0
    t = 1.0 - q
    return -12.0 * q * t * t


@numba.njit(cache=True, inline="always")
def w(r, h, c, d):
    """W(r, h) in d dimensions, c = C_d."""
    big_h = SUPPORT * h
    return c * shape(r / big_h) / big_h**d


@numba.njit(cache=True, inline="always")
def dw(r, h, c, d):
    """dW/dr in d dimensions, c = C_d."""
    big_h = SUPPORT * h
    return c * shape_derivative(r / big_h) / (big_h**d * big_h)


class Lucy(Kernel):
    """Lucy's quartic: compact support 2h, positive."""

    name = "lucy"
    description = "Lucy quartic kernel, support 2h (Lucy 1977)"
    support = SUPPORT
    dimensions = (1, 2, 3)
    positive = True

    def functions(self, dimension):
        constants = (NORMALISATION[dimension], dimension)
        return JitFunction(w, constants), JitFunction(dw, constants)


@hookimpl
def gsph_register(registry):
    registry.add_kernel(Lucy)
