"""Method-comparison studies: a base run, a matrix of variants, one xarray Dataset.

A study is one TOML file validated by :class:`StudyConfig`::

    [study]
    name = "sod-methods"
    [base]                      # a whole RunConfig: [base.problem], [base.method], ...
    problem = { name = "sod", preset = "paper" }
    [matrix]                    # dotted config keys -> values; `method` means `method.name`
    method = ["av-sph", "gsph-method1"]
    riemann = ["exact", "hllc"]
    "problem.n_particles" = [200, 400]
    [[exclude]]                 # drop matrix combinations matching every key given
    method = "gsph-method1"
    riemann = "exact"
    [[include]]                 # add variants (a list value is a small matrix of its own)
    method = "gsph-method2"
    "method.axes" = "eigen"
    "problem.n_particles" = [200, 400]

Expansion (:meth:`StudyConfig.variants`): the matrix product in file order (first
key slowest), minus ``exclude`` matches, plus ``include`` entries. Keys that do not
apply to a variant are dropped (``inapplicable = "drop"``, the default): a
``riemann.*`` key for a method that uses no Riemann solver, or a ``section.param``
that the variant's component has no parameter for (``method.axes`` for ``av-sph``).
Variants that then resolve to the same RunConfig collapse into the first one. A key
that applies to no variant at all is an error (a typo, not a combination). With
``inapplicable = "error"`` nothing is dropped and such a variant is an invalid
combination. Every variant is validated as a RunConfig before anything runs.

:func:`compare` runs the variants in-process, on a local Dask cluster, or on an
existing Dask scheduler (the same :func:`run_variant` task everywhere), and
:func:`assemble` turns the results into one Dataset on a ``variant`` dimension whose
coordinates are the varied keys, dots replaced by ``_`` (``method.name`` ->
``method_name``, ``problem.n_particles`` -> ``problem_n_particles``); :func:`unstack`
gives method x solver x resolution, :func:`table` the report.

Modules: :mod:`~framework.study.config` (the TOML model and its expansion),
:mod:`~framework.study.execute` (running variants), :mod:`~framework.study.dataset`
(the Dataset), :mod:`~framework.study.report` (the table).
"""

from framework.study.config import COMPONENTS, SECTIONS, StudyConfig, StudyError, StudySection, Variant, coord_name
from framework.study.dataset import FIELDS, NONE, NORMS, PROFILE_FIELDS, assemble, error_names, load, unstack, varied
from framework.study.execute import STATUS_NOT_RUN, compare, run_variant
from framework.study.report import describe, table

__all__ = ["COMPONENTS", "FIELDS", "NONE", "NORMS", "PROFILE_FIELDS", "SECTIONS", "STATUS_NOT_RUN", "StudyConfig",
           "StudyError", "StudySection", "Variant", "assemble", "compare", "coord_name", "describe", "error_names",
           "load", "run_variant", "table", "unstack", "varied"]
