"""Sod shock tube (Sod 1978) and the other classic 1D Riemann problems, as presets.

Equal-mass particles on ``domain`` with the discontinuity at ``interface``
(:func:`framework.arrangements.tube`: the particle spacing follows the density so that
every particle carries m = M / N, up to the rounding of N_left). Beyond each end,
``boundary_layers`` boundary particles keep the end states (and move with the end velocity).

Presets (``preset = ...``; explicit ``left``/``right``/``domain``/``interface``/``t_end``
override): ``paper`` (rho 1, p 1 | rho 0.25, p 0.175, t = 6.081 on [-20, 20]: the
paper's Figs. 3-4), ``standard`` (1, 1 | 0.125, 0.1, t = 0.2 on [-0.5, 0.5]), every
state in :mod:`problems.riemann_states` (Toro's tests 1-5, the vacuum-generating one),
and those plugins add (``Sod.add_preset``; ``sod-2d`` shares them).
The exact solution is the exact Riemann solver's sample at (x - interface) / t
(:func:`problems.analytic.riemann.riemann_profile`).
"""

from __future__ import annotations

import numpy as np
from pydantic import Field, field_validator, model_validator

from framework.arrangements import tube
from framework.components import Params, Problem, State
from framework.hookspecs import hookimpl
from framework.particles import ParticleSet
from problems.analytic.riemann import riemann_profile
from problems.riemann_states import STATES

ALIASES = {"paper": "sod-paper", "standard": "sod-standard"}


def preset_state(name: str):
    return STATES[ALIASES.get(name, name)]


def _values(name: str) -> dict:
    s = preset_state(name)
    return {"left": State(density=s.left[0], velocity=s.left[1], pressure=s.left[2]),
            "right": State(density=s.right[0], velocity=s.right[1], pressure=s.right[2]),
            "domain": tuple(s.domain), "interface": s.x0, "t_end": s.t_end}


#: preset name -> the values it sets; plugins add to it through ``Sod.add_preset``
PRESETS: dict[str, dict] = {name: _values(name) for name in sorted(set(ALIASES) | set(STATES))}


class SodParams(Params):
    preset: str = Field("paper", description=f"one of {', '.join(PRESETS)}, or one a plugin adds")
    n_particles: int = Field(800, gt=1, description="fluid particles (boundary ones excluded)")
    left: State | None = None
    right: State | None = None
    domain: tuple[float, float] | None = None
    interface: float | None = None
    t_end: float | None = Field(None, gt=0)
    gamma: float = Field(1.4, gt=1.0, description="adiabatic index")
    boundary_layers: int = Field(12, ge=0, description="fixed particles beyond each end")

    @field_validator("preset")
    @classmethod
    def _known(cls, v):
        if v not in PRESETS:
            raise ValueError(f"unknown preset {v!r}; valid: {', '.join(sorted(PRESETS))}")
        return v

    @model_validator(mode="after")
    def _fill(self):
        for key, value in PRESETS[self.preset].items():
            if getattr(self, key) is None:
                object.__setattr__(self, key, value)
        a, b = self.domain
        if not a < self.interface < b:
            raise ValueError(f"interface {self.interface} must lie inside domain {self.domain}")
        return self


class Sod(Problem):
    name = "sod"
    description = "1D shock tube with equal-mass particles (Sod 1978; Toro 2009 ch. 4 presets)"
    dimension = 1
    Params = SodParams
    presets = PRESETS

    def default_run(self):
        return {"t_end": self.params.t_end}

    def lattice(self):
        """Positions, masses and states of fluid and boundary particles along x."""
        prm = self.params
        (a, b), x0 = prm.domain, prm.interface
        t = tube((a, x0, b), (prm.left.density, prm.right.density), prm.n_particles, prm.boundary_layers)
        return t.x, t.mass, t.segment == 0, t.fixed

    def initial_particles(self):
        prm = self.params
        x, m, left, fixed = self.lattice()
        pick = lambda attr: np.where(left, getattr(prm.left, attr), getattr(prm.right, attr))  # noqa: E731
        return ParticleSet(x.reshape(-1, 1), pick("velocity").reshape(-1, 1), m, pick("density"),
                           pressure=pick("pressure"), fixed=fixed)

    def exact(self, t, positions):
        prm = self.params
        x = np.asarray(positions, float).reshape(len(positions), -1)[:, 0]
        return riemann_profile(x, t, prm.left.primitive, prm.right.primitive, prm.interface, prm.gamma)


@hookimpl
def gsph_register(registry):
    registry.add_problem(Sod)
