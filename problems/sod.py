"""Sod shock tube (Sod 1978) and the other classic 1D Riemann problems, as presets.

Equal-mass particles on ``domain`` with the discontinuity at ``interface``; the
particle spacing follows the density so that every particle carries m = M / N.
Beyond each end, ``boundary_layers`` boundary particles keep the end states (and move
with the end velocity). Masses are equal up to the rounding of N_left.

Presets (``preset = ...``; explicit ``left``/``right``/``domain``/``interface``/``t_end``
override): ``paper`` (rho 1, p 1 | rho 0.25, p 0.175, t = 6.081 on [-20, 20]: the
paper's Figs. 3-4), ``standard`` (1, 1 | 0.125, 0.1, t = 0.2 on [-0.5, 0.5]), and every
state in :mod:`problems.riemann_states` (Toro's tests 1-5, the vacuum-generating one).
The exact solution is the exact Riemann solver's sample at (x - interface) / t.
"""

from __future__ import annotations

import numpy as np
from pydantic import ConfigDict, Field, field_validator, model_validator

from framework.components import NumbersOnly, Params, Problem
from framework.hookspecs import hookimpl
from framework.particles import ParticleSet
from problems.riemann_states import STATES

ALIASES = {"paper": "sod-paper", "standard": "sod-standard"}
PRESETS = sorted(set(ALIASES) | set(STATES))


class State(NumbersOnly):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)
    density: float = Field(gt=0)
    velocity: float = 0.0
    pressure: float = Field(gt=0)


def preset_state(name: str):
    return STATES[ALIASES.get(name, name)]


class SodParams(Params):
    preset: str = Field("paper", description=f"one of {', '.join(PRESETS)}")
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
            raise ValueError(f"unknown preset {v!r}; valid: {', '.join(PRESETS)}")
        return v

    @model_validator(mode="after")
    def _fill(self):
        s = preset_state(self.preset)
        fill = {"left": State(density=s.left[0], velocity=s.left[1], pressure=s.left[2]),
                "right": State(density=s.right[0], velocity=s.right[1], pressure=s.right[2]),
                "domain": tuple(s.domain), "interface": s.x0, "t_end": s.t_end}
        for key, value in fill.items():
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

    def default_run(self):
        return {"t_end": self.params.t_end}

    def lattice(self):
        """Positions, masses and states of fluid and boundary particles along x."""
        prm = self.params
        (a, b), x0, n = prm.domain, prm.interface, prm.n_particles
        rho_l, rho_r = prm.left.density, prm.right.density
        mass = (rho_l * (x0 - a) + rho_r * (b - x0)) / n
        n_l = min(max(int(round(rho_l * (x0 - a) / mass)), 1), n - 1)
        n_r = n - n_l
        dx_l, dx_r = (x0 - a) / n_l, (b - x0) / n_r
        nb = prm.boundary_layers
        x = np.concatenate([a - (np.arange(nb)[::-1] + 0.5) * dx_l,
                            a + (np.arange(n_l) + 0.5) * dx_l,
                            x0 + (np.arange(n_r) + 0.5) * dx_r,
                            b + (np.arange(nb) + 0.5) * dx_r])
        left = x < x0
        fixed = np.zeros(x.size, bool)
        fixed[:nb] = True
        fixed[x.size - nb:] = True
        # rho = m / dx exactly on each side; m equal on both sides up to rounding of n_l
        m = np.where(left, rho_l * dx_l, rho_r * dx_r)
        return x, m, left, fixed

    def initial_particles(self):
        prm = self.params
        x, m, left, fixed = self.lattice()
        pick = lambda attr: np.where(left, getattr(prm.left, attr), getattr(prm.right, attr))  # noqa: E731
        return ParticleSet(x.reshape(-1, 1), pick("velocity").reshape(-1, 1), m, pick("density"),
                           pressure=pick("pressure"), fixed=fixed)

    def exact(self, t, positions):
        from plugins.riemann.exact import sample  # noqa: PLC0415

        prm = self.params
        x = np.asarray(positions, float).reshape(len(positions), -1)[:, 0]
        left = (prm.left.density, prm.left.velocity, prm.left.pressure)
        right = (prm.right.density, prm.right.velocity, prm.right.pressure)
        if t <= 0:
            side = x < prm.interface
            return {"density": np.where(side, left[0], right[0]), "velocity": np.where(side, left[1], right[1]),
                    "pressure": np.where(side, left[2], right[2])}
        rho, u, p = sample((x - prm.interface) / t, left, right, prm.gamma)
        return {"density": rho, "velocity": u, "pressure": p}


@hookimpl
def gsph_register(registry):
    registry.add_problem(Sod)
