"""The black-hole accretion scene (the paper's 2D standing shock), as one package.

``problem`` holds the problem (:class:`BlackHole`, registered here by ``gsph_register``),
``inflow`` the analytic inflow it injects, ``sink`` and ``sector`` its inner boundary and
sector images, ``diagnostics`` its output variables, ``measurement`` the numbers read from
a run, ``analytic`` the analytic solution, ``plots`` the figures; ``black_hole.toml`` is
the example run configuration (docs/black_hole.md).
"""

from framework.hookspecs import hookimpl
from problems.black_hole.analytic import potential
from problems.black_hole.diagnostics import AZIMUTHAL_MODES
from problems.black_hole.inflow import ASPECT
from problems.black_hole.measurement import (
    ASYMMETRY_ONSET,
    axisymmetric_until,
    measure_shock_radius,
    steepest_jump_radius,
    summary,
)
from problems.black_hole.problem import PRESETS, BlackHole, BlackHoleParams
from problems.black_hole.sector import IMAGE_REACH, SEAM, sector_azimuth, wrap_azimuth

BlackHole.__module__ = __name__  # the plugin's public home: what the registry and pickle name it by


@hookimpl
def gsph_register(registry):
    registry.add_problem(BlackHole)


__all__ = ["ASPECT", "ASYMMETRY_ONSET", "AZIMUTHAL_MODES", "IMAGE_REACH", "PRESETS", "SEAM", "BlackHole",
           "BlackHoleParams", "axisymmetric_until", "gsph_register", "measure_shock_radius", "potential",
           "sector_azimuth", "steepest_jump_radius", "summary", "wrap_azimuth"]
