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
existing Dask scheduler (the same :func:`run_variant` task everywhere, longest
first), writes each finished one to disk at once when given an output (so a killed
study resumes where it stopped), and
:func:`assemble` turns the results into one Dataset on a ``variant`` dimension whose
coordinates are the varied keys, dots replaced by ``_`` (``method.name`` ->
``method_name``, ``problem.n_particles`` -> ``problem_n_particles``); :func:`unstack`
gives method x solver x resolution, :func:`table` the report.

Modules: :mod:`~framework.study.config` (the TOML model and its expansion),
:mod:`~framework.study.execute` (running variants), :mod:`~framework.study.cost`
(which variant to start first), :mod:`~framework.study.store` (finished variants on
disk, resume), :mod:`~framework.study.dataset` (the Dataset, the Pareto front),
:mod:`~framework.study.report` (the table).
"""

from framework.study.config import COMPONENTS, SECTIONS, StudyConfig, StudyError, StudySection, Variant, coord_name
from framework.study.cost import estimate, relative_cost
from framework.study.dataset import (
    FIELDS,
    NONE,
    NORMS,
    PARETO_COST,
    PARETO_ERROR,
    PROFILE_FIELDS,
    assemble,
    error_names,
    load,
    pareto_front,
    pareto_mask,
    unstack,
    varied,
)
from framework.study.execute import STATUS_NOT_RUN, compare, longest_first, run_variant
from framework.study.report import describe, table
from framework.study.store import StudyStore, parts_dir

__all__ = ["COMPONENTS", "FIELDS", "NONE", "NORMS", "PARETO_COST", "PARETO_ERROR", "PROFILE_FIELDS", "SECTIONS",
           "STATUS_NOT_RUN", "StudyConfig", "StudyError", "StudySection", "StudyStore", "Variant", "assemble",
           "compare", "coord_name", "describe", "error_names", "estimate", "load", "longest_first", "pareto_front",
           "pareto_mask", "parts_dir", "relative_cost", "run_variant", "table", "unstack", "varied"]
