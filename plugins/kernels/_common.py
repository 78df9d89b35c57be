"""The class every built-in kernel shares: W(r, h) = sigma_d f(r / h) / h^d, bound per dimension.

A kernel module defines its shape f and two module-level numba functions
``w(r, h, sigma, d)`` and ``dw(r, h, sigma, d)``; :meth:`ShapeKernel.functions` binds
``sigma_d`` and ``d`` to them as compile-time constants (:class:`JitFunction`), so one
pair serves the three dimensions.
"""

from __future__ import annotations

from typing import ClassVar

from framework.components import JitFunction, Kernel


class ShapeKernel(Kernel):
    """A kernel given by its normalisation ``sigma[d]`` and its module's ``(w, dw)`` pair."""

    #: sigma_d of W = sigma_d f(r / h) / h^d, per dimension
    sigma: ClassVar[dict[int, float]] = {}
    #: the module's (w, dw) numba functions, each called as f(r, h, sigma, d)
    jit: ClassVar[tuple] = ()

    def functions(self, dimension):
        w, dw = self.jit
        constants = (self.sigma[dimension], dimension)
        return JitFunction(w, constants), JitFunction(dw, constants)
