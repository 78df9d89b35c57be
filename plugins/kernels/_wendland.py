"""The convention of the Wendland kernels: support H = 2h, Dehnen & Aly (2012, MNRAS 425, 1068) Table 1.

Dehnen & Aly write W(r) = C_d / H^d psi(r / H) with H the support radius. gsph's kernels
take h with support ``support * h``; the Wendland kernels use H = 2h (the cubic spline's
neighbour sphere), so W(r, h) = sigma_d psi(r / 2h) / h^d with sigma_d = C_d / 2^d. In 1D
the Wendland functions are psi_{1,k} (positive definite in 1D), in 2D and 3D psi_{3,k}.
"""

from __future__ import annotations

from plugins.kernels._common import ShapeKernel

#: H / h
SUPPORT = 2.0


class WendlandKernel(ShapeKernel):
    """A Wendland kernel from its Dehnen & Aly normalisation ``C[d]``."""

    support = SUPPORT
    C: dict[int, float] = {}

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        cls.sigma = {d: c / SUPPORT**d for d, c in cls.C.items()}
