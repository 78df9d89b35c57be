"""Every registered kernel in 1D, 2D and 3D: normalisation, compact support, gradient, its
declared eta; the config's eta resolution and range check."""

import math

import numpy as np
import pytest
from scipy import integrate

from framework.config import RunConfig
from framework.registry import get_component, get_registry

KERNELS = get_registry().names("kernel")
CASES = [(name, d) for name in KERNELS for d in get_component("kernel", name).dimensions]
BUILTIN = [(name, d) for name, d in CASES if get_component("kernel", name).origin == "gsph"]


def kernel(name):
    return get_component("kernel", name)()


@pytest.mark.parametrize("name, d", CASES)
@pytest.mark.parametrize("h", [0.3, 1.0, 2.5])
def test_integrates_to_one(name, d, h):
    k = kernel(name)
    shell = {1: lambda r: 2.0, 2: lambda r: 2 * np.pi * r, 3: lambda r: 4 * np.pi * r * r}[d]
    w = lambda r: k.w(r, h, d) * shell(r)  # noqa: E731
    edges = np.linspace(0.0, k.support * h, 4 * int(k.support) + 1)
    total = sum(integrate.quad(w, a, b, epsabs=1e-14, epsrel=1e-13)[0] for a, b in zip(edges[:-1], edges[1:]))
    assert total == pytest.approx(1.0, abs=1e-10)


@pytest.mark.parametrize("name, d", CASES)
def test_compact_support_and_positivity(name, d):
    k = kernel(name)
    r = np.linspace(0, 1.5 * k.support, 301)
    w = k.w(r, 1.0, d)
    assert np.all(w[r >= k.support] == 0.0)
    assert np.all(w[r < k.support] > 0.0)
    assert np.all(k.dw_dr(r, 1.0, d) <= 0.0)


@pytest.mark.parametrize("name, d", CASES)
def test_gradient_matches_finite_differences(name, d):
    k = kernel(name)
    h, eps = 0.7, 1e-6
    r = np.linspace(0.005, 0.995, 97) * k.support * h
    fd = (k.w(r + eps, h, d) - k.w(r - eps, h, d)) / (2 * eps)
    np.testing.assert_allclose(k.dw_dr(r, h, d), fd, rtol=1e-6, atol=1e-8)


@pytest.mark.parametrize("name, d", CASES)
def test_declared_eta_is_in_its_range(name, d):
    k = kernel(name)
    lo, hi = k.eta_range
    assert 0 <= lo < hi and lo <= k.eta[d] <= hi


@pytest.mark.parametrize("name, d", BUILTIN)
def test_lattice_density_at_the_recommended_eta(name, d):
    """Summation density on the unit lattice with h = eta dx (docs/reports/2026-12-kernel-eta.md)."""
    k = kernel(name)
    eta = k.eta[d]
    n = math.ceil(k.support * eta)
    axes = np.meshgrid(*[np.arange(-n, n + 1.0)] * d, indexing="ij")
    r = np.sqrt(sum(a.ravel() ** 2 for a in axes))
    assert abs(np.sum(k.w(r, eta, d)) - 1.0) < 5e-3


def test_cubic_spline_recommends_1_2_everywhere():
    assert kernel("cubic-spline").eta == {1: 1.2, 2: 1.2, 3: 1.2}


@pytest.mark.parametrize("name", KERNELS)
def test_config_fills_eta_from_the_kernel(name):
    k = get_component("kernel", name)
    for problem in ("sod", "sod-2d"):
        cfg = RunConfig.load({"problem": {"name": problem}, "method": "gsph-method2", "kernel": name})
        assert cfg.method["eta"] == k.eta[get_component("problem", problem).dimension]
    edge = min(k.eta_range[1], 2.0)
    cfg = RunConfig.load({"problem": {"name": "sod"}, "method": {"name": "av-sph", "eta": edge}, "kernel": name})
    assert cfg.method["eta"] == edge


def test_method_without_config_uses_the_kernel_eta():
    method = get_component("method", "av-sph")()
    assert method.params.eta is None
    method.bind(1, kernel("quintic-spline"), None, 1.4)
    assert method.eta == kernel("quintic-spline").eta[1]


def test_eta_outside_the_range_is_a_config_error():
    with pytest.raises(ValueError, match=r"method.eta = 1 is outside the eta_range \[1.3, 2.4\] of kernel 'wendland-c6'"):
        RunConfig.load({"problem": {"name": "sod"}, "method": {"name": "av-sph", "eta": 1.0}, "kernel": "wendland-c6"})


@pytest.mark.parametrize("method,problem,expected", [
    ("gsph-pairwise", "sod", "quintic-spline"), ("av-sph", "sod-2d", "quintic-spline"),
    ("gsph-method2", "sod", "cubic-spline"), ("gsph-pairwise", "black-hole", "cubic-spline")])
def test_default_kernel_is_the_problems_else_the_methods(method, problem, expected):
    """Methods declare ``default_kernel``; a problem sized for one kernel (black-hole) overrides it."""
    cfg = RunConfig.load({"problem": {"name": problem}, "method": {"name": method}})
    assert cfg.kernel["name"] == expected
    assert cfg.method["eta"] == kernel(expected).eta[get_component("problem", problem).dimension]


def test_kernel_wider_than_the_problem_allows_is_a_config_error():
    with pytest.raises(ValueError, match=r"kernel 'quintic-spline' has a support of 3 h; problem 'black-hole' "
                                         r"is sized for at most 2 h"):
        RunConfig.load({"problem": {"name": "black-hole"}, "method": {"name": "gsph-pairwise"},
                        "kernel": "quintic-spline"})
