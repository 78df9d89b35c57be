"""The conformance suite: one ``Test*Conformance`` class per component kind over the plugin's fixtures.

``pytest --gsph-conformance`` collects this module; a test module that imports a class
collects it too. Each test runs one check of :mod:`framework.testing` and reports a
failure as one line without a traceback.
"""

from __future__ import annotations

import pytest

from framework.testing.common_checks import ConformanceError, check_metadata
from framework.testing.integrator_checks import (
    check_integrator_convergence,
    check_integrator_fixed_particles,
    check_integrator_sod_run,
)
from framework.testing.kernel_checks import (
    check_kernel_compact_support,
    check_kernel_functions,
    check_kernel_gradient,
    check_kernel_normalisation,
    check_kernel_positivity,
    check_kernel_sod_run,
)
from framework.testing.method_checks import check_method_contract, check_method_sod_run, check_method_uniform
from framework.testing.problem_checks import (
    check_problem_config,
    check_problem_exact_at_t0,
    check_problem_initial_conditions,
)
from framework.testing.riemann_checks import (
    check_riemann_consistency,
    check_riemann_mirror_symmetry,
    check_riemann_positivity,
    check_riemann_sod,
    check_riemann_sod_run,
    check_riemann_star_function,
    check_riemann_vacuum,
)


def _conform(check, component, *args) -> None:
    """Run a check; a failure becomes a one-line pytest failure without a traceback."""
    try:
        check(component, *args)
    except ConformanceError as exc:
        pytest.fail(str(exc), pytrace=False)


@pytest.mark.gsph_variants
class TestRiemannSolverConformance:
    """Every Riemann solver: the star-function contract, positivity, consistency, mirror
    symmetry, the vacuum flag, Sod star state within ``sod_tolerance``, and a Sod run."""

    def test_metadata(self, riemann_solver):
        _conform(check_metadata, riemann_solver)

    def test_star_function(self, riemann_solver):
        _conform(check_riemann_star_function, riemann_solver)

    def test_positivity(self, riemann_solver):
        _conform(check_riemann_positivity, riemann_solver)

    def test_consistency(self, riemann_solver):
        _conform(check_riemann_consistency, riemann_solver)

    def test_mirror_symmetry(self, riemann_solver):
        _conform(check_riemann_mirror_symmetry, riemann_solver)

    def test_vacuum(self, riemann_solver):
        _conform(check_riemann_vacuum, riemann_solver)

    def test_sod_star_state(self, riemann_solver):
        _conform(check_riemann_sod, riemann_solver)

    @pytest.mark.gsph_variants(False)
    def test_sod_run(self, riemann_solver):
        _conform(check_riemann_sod_run, riemann_solver)


@pytest.mark.gsph_variants
class TestKernelConformance:
    """Every kernel: cacheable functions, normalisation, compact support, the gradient,
    positivity where declared, and a Sod run."""

    def test_metadata(self, kernel):
        _conform(check_metadata, kernel)

    def test_functions(self, kernel):
        _conform(check_kernel_functions, kernel)

    def test_normalisation(self, kernel):
        _conform(check_kernel_normalisation, kernel)

    def test_compact_support(self, kernel):
        _conform(check_kernel_compact_support, kernel)

    def test_gradient(self, kernel):
        _conform(check_kernel_gradient, kernel)

    def test_positivity(self, kernel):
        _conform(check_kernel_positivity, kernel)

    @pytest.mark.gsph_variants(False)
    def test_sod_run(self, kernel):
        _conform(check_kernel_sod_run, kernel)


@pytest.mark.gsph_variants
class TestMethodConformance:
    """Every method (and parameter variant): the contract, a uniform state stays uniform
    (1D, and 2D where supported), and Sod completes with bounded errors."""

    def test_metadata(self, method):
        _conform(check_metadata, method)

    def test_contract(self, method):
        _conform(check_method_contract, method)

    @pytest.mark.parametrize("dimension", [1, 2], ids=["1d", "2d"])
    def test_uniform_state(self, method, dimension):
        if dimension not in getattr(type(method), "dimensions", (1, 2, 3)):
            pytest.skip(f"method {method.name!r} has no {dimension}D form")
        _conform(check_method_uniform, method, dimension)

    def test_sod_run(self, method):
        _conform(check_method_sod_run, method)


@pytest.mark.gsph_variants
class TestIntegratorConformance:
    """Every integrator: first order at least, the stage count, fixed particles, a Sod run."""

    def test_metadata(self, integrator):
        _conform(check_metadata, integrator)

    def test_convergence(self, integrator):
        _conform(check_integrator_convergence, integrator)

    def test_fixed_particles(self, integrator):
        _conform(check_integrator_fixed_particles, integrator)

    @pytest.mark.gsph_variants(False)
    def test_sod_run(self, integrator):
        _conform(check_integrator_sod_run, integrator)


@pytest.mark.gsph_variants
class TestProblemConformance:
    """Every problem (and parameter variant): validates as a run, valid initial
    conditions, and an exact solution (if any) that matches them at t = 0."""

    def test_metadata(self, problem):
        _conform(check_metadata, problem)

    def test_config(self, problem):
        _conform(check_problem_config, problem)

    def test_initial_conditions(self, problem):
        _conform(check_problem_initial_conditions, problem)

    def test_exact_at_t0(self, problem):
        _conform(check_problem_exact_at_t0, problem)
