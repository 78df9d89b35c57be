"""gsph's pytest plugin and conformance suite for components: the public names of its modules.

pytest loads this package through gsph's ``pytest11`` entry point whenever gsph is
installed, so any test suite (gsph's own, or a plugin package's) can use:

Fixtures (:mod:`~framework.testing.plugin`)
    ``kernel``, ``riemann_solver``, ``method``, ``integrator``, ``problem``: every
    registered component, one test each; ``@pytest.mark.gsph_variants`` adds each other
    value of each ``Literal`` parameter (and ``extra={name: [params, ...]}``).

Conformance suite (:mod:`~framework.testing.suite`; docs/plugins.md)
    ``python -m framework.testing [--kind KIND] [--name NAME] [pytest options]``
    ``pytest --gsph-conformance [--gsph-kind KIND] [--gsph-name NAME]``
    Every check is also a plain function ``check_<kind>_<property>(component)`` (in
    ``<kind>_checks``) that raises :class:`ConformanceError` with a one-line message
    naming the component, the property and the first offending input.

Imports stay light (pytest imports this plugin in every session): numpy, scipy and the
registry are imported by the functions that need them.
"""

from framework.testing.cli import main
from framework.testing.common_checks import SOD_BOUNDS, SOD_RUN, ConformanceError, check_metadata, label, pairing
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
from framework.testing.method_checks import (
                                                 UNIFORM_LATTICE,
                                                 UNIFORM_TOLERANCE,
                                                 check_method_contract,
                                                 check_method_sod_run,
                                                 check_method_uniform,
)
from framework.testing.plugin import (
                                                 FIXTURES,
                                                 Case,
                                                 component_cases,
                                                 integrator,
                                                 kernel,
                                                 method,
                                                 parameter_variants,
                                                 problem,
                                                 pytest_addoption,
                                                 pytest_configure,
                                                 riemann_solver,
)
from framework.testing.problem_checks import (
                                                 check_problem_config,
                                                 check_problem_exact_at_t0,
                                                 check_problem_initial_conditions,
)
from framework.testing.riemann_checks import (
                                                 GAMMAS,
                                                 check_riemann_consistency,
                                                 check_riemann_mirror_symmetry,
                                                 check_riemann_positivity,
                                                 check_riemann_sod,
                                                 check_riemann_sod_run,
                                                 check_riemann_star_function,
                                                 check_riemann_vacuum,
)
from framework.testing.suite import (
                                                 TestIntegratorConformance,
                                                 TestKernelConformance,
                                                 TestMethodConformance,
                                                 TestProblemConformance,
                                                 TestRiemannSolverConformance,
)

__all__ = [
    "FIXTURES", "GAMMAS", "SOD_BOUNDS", "SOD_RUN", "UNIFORM_LATTICE", "UNIFORM_TOLERANCE",
    "Case", "ConformanceError", "component_cases", "label", "main", "pairing", "parameter_variants",
    "pytest_addoption", "pytest_configure", "integrator", "kernel", "method", "problem", "riemann_solver",
    "check_metadata",
    "check_riemann_star_function", "check_riemann_positivity", "check_riemann_consistency",
    "check_riemann_mirror_symmetry", "check_riemann_vacuum", "check_riemann_sod", "check_riemann_sod_run",
    "check_kernel_functions", "check_kernel_normalisation", "check_kernel_compact_support",
    "check_kernel_gradient", "check_kernel_positivity", "check_kernel_sod_run",
    "check_method_contract", "check_method_uniform", "check_method_sod_run",
    "check_integrator_convergence", "check_integrator_fixed_particles", "check_integrator_sod_run",
    "check_problem_config", "check_problem_initial_conditions", "check_problem_exact_at_t0",
    "TestRiemannSolverConformance", "TestKernelConformance", "TestMethodConformance",
    "TestIntegratorConformance", "TestProblemConformance",
]
