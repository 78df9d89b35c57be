"""Conformance checks of kernels: cacheable functions, normalisation, compact support, gradient, positivity, Sod."""

from __future__ import annotations

import math

import pytest

from framework.testing.common_checks import check_module_level, config_section, fail, first_index, sod_run


def _kernel_functions(kernel, dimension: int):
    w, dw = kernel.functions(dimension)
    return (lambda r, h: w.function(r, h, *w.constants)), (lambda r, h: dw.function(r, h, *dw.constants))


def check_kernel_functions(kernel) -> None:
    """``functions(d)`` returns two cacheable module-level numba functions for every declared
    dimension, and ``support`` is positive."""
    if not kernel.support > 0:
        fail(kernel, "the kernel contract", f"support = {kernel.support!r} must be > 0 (in units of h)")
    if not set(kernel.dimensions) <= {1, 2, 3} or not kernel.dimensions:
        fail(kernel, "the kernel contract",
             f"dimensions = {kernel.dimensions!r} must be a non-empty subset of (1, 2, 3)")
    for d in kernel.dimensions:
        pair = kernel.functions(d)
        if len(pair) != 2:
            fail(kernel, "the kernel contract", f"functions({d}) must return (w, dw_dr)")
        for jf, what in zip(pair, ("w", "dw_dr")):
            check_module_level(kernel, "the kernel contract", jf, f"functions({d}) {what}")


def check_kernel_normalisation(kernel) -> None:
    """The integral of W over its dimension is 1 (to 1e-6) for two smoothing lengths."""
    from scipy import integrate  # noqa: PLC0415

    shell = {1: lambda r: 2.0, 2: lambda r: 2.0 * math.pi * r, 3: lambda r: 4.0 * math.pi * r * r}
    for d in kernel.dimensions:
        w, _ = _kernel_functions(kernel, d)
        for h in (0.6, 1.7):
            edges = [kernel.support * h * k / 8 for k in range(9)]
            total = sum(integrate.quad(lambda r, w=w, h=h, d=d: w(r, h) * shell[d](r), a, b, epsabs=1e-13, epsrel=1e-12,
                                       limit=200)[0] for a, b in zip(edges[:-1], edges[1:]))
            if not abs(total - 1.0) <= 1e-6:
                fail(kernel, "normalisation", f"the integral of W over {d}D is {total:.9g} for h = {h} (expected 1)")


def check_kernel_compact_support(kernel) -> None:
    """W = 0 and dW/dr = 0 for r >= support * h; W != 0 just inside."""
    import numpy as np  # noqa: PLC0415

    h = 0.8
    edge = kernel.support * h
    for d in kernel.dimensions:
        w, dw = _kernel_functions(kernel, d)
        for r in np.concatenate([[edge], np.linspace(edge, 2.0 * edge, 41)]):
            if w(float(r), h) != 0.0 or dw(float(r), h) != 0.0:
                fail(kernel, "compact support", f"{d}D: W = {w(float(r), h):.3g}, dW/dr = {dw(float(r), h):.3g} "
                     f"at r = {r:.6g} >= support * h = {edge:.6g}; both must be 0 there")
        if w(edge * (1 - 1e-3), h) == 0.0:
            fail(kernel, "compact support", f"{d}D: W = 0 already at r = 0.999 support * h; "
                 f"declare the true support (support = {kernel.support})")


def check_kernel_gradient(kernel) -> None:
    """dW/dr agrees with central finite differences of W inside the support."""
    import numpy as np  # noqa: PLC0415

    h = 0.7
    for d in kernel.dimensions:
        w, dw = _kernel_functions(kernel, d)
        r = np.linspace(0.01, 0.99, 99) * kernel.support * h
        eps = 1e-6 * h
        fd = np.array([(w(x + eps, h) - w(x - eps, h)) / (2 * eps) for x in r])
        analytic = np.array([dw(x, h) for x in r])
        scale = np.max(np.abs(analytic)) + 1e-300
        bad = ~(np.abs(analytic - fd) <= 1e-6 * scale + 1e-6 * np.abs(fd))
        if bad.any():
            i = first_index(bad)
            fail(kernel, "the gradient", f"{d}D: dW/dr = {analytic[i]:.9g} at r = {r[i]:.6g}, h = {h}, but "
                 f"finite differences of W give {fd[i]:.9g}")


def check_kernel_positivity(kernel) -> None:
    """For kernels that declare ``positive = True``: W > 0 for 0 <= r < support * h."""
    import numpy as np  # noqa: PLC0415

    if not kernel.positive:
        return
    h = 1.1
    for d in kernel.dimensions:
        w, _ = _kernel_functions(kernel, d)
        r = np.linspace(0.0, 0.999, 1000) * kernel.support * h
        values = np.array([w(x, h) for x in r])
        bad = ~(values > 0.0)
        if bad.any():
            i = first_index(bad)
            fail(kernel, "positivity", f"{d}D: W = {values[i]:.6g} at r = {r[i]:.6g} < support * h; the kernel "
                 "declares positive = True (set positive = False for kernels with negative lobes)")


def check_kernel_sod_run(kernel) -> None:
    """A short Sod run of gsph-method2 + hllc with this kernel completes within SOD_BOUNDS."""
    if 1 not in kernel.dimensions:
        pytest.skip("the Sod run check is 1D; this kernel has no 1D form")
    sod_run(kernel, {"kernel": config_section(kernel)})
