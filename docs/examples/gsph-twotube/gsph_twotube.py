"""Two shock tubes side by side, and Lax's shock tube as a preset of gsph's ``sod``.

``two-tube``: three uniform states A | B | C on ``domain`` with interfaces x_1 < x_2 at
t = 0. Until the waves of the two Riemann problems meet, the exact solution is each
problem's self-similar solution on its side of the midpoint (x_1 + x_2) / 2; they meet at
t_meet = (x_2 - x_1) / (s_1 - s_2), s_1 the fastest wave of (A, B) and s_2 the slowest of
(B, C) (never if s_1 <= s_2), after which ``exact`` returns None. The default is two Sod
tubes facing each other (1, 0, 1 | 0.125, 0, 0.1 | 1, 0, 1) on [0, 1]: their shocks run
into the low-density gas and meet at t = 0.14.

Built from gsph's public blocks only: the equal-mass lattice with boundary layers
(``framework.arrangements.tube``), ``framework.components.State`` for the states, and the
exact Riemann profile and wave pattern (``problems.analytic.riemann``). ``gsph_register``
also adds the preset ``lax`` to ``sod`` (Lax 1954: 0.445, 0.698, 3.528 | 0.5, 0, 0.571 on
[0, 1], t = 0.13; Toro 2009 uses the same states).
"""

import numpy as np
from pydantic import Field, model_validator

from framework.arrangements import tube
from framework.components import Params, Problem, State
from framework.hookspecs import hookimpl
from framework.particles import ParticleSet
from problems.analytic.riemann import riemann_profile, riemann_waves

SOD_LEFT, SOD_RIGHT = State(density=1.0, pressure=1.0), State(density=0.125, pressure=0.1)
LAX = {"left": {"density": 0.445, "velocity": 0.698, "pressure": 3.528},
       "right": {"density": 0.5, "velocity": 0.0, "pressure": 0.571},
       "domain": (0.0, 1.0), "interface": 0.5, "t_end": 0.13}


class TwoTubeParams(Params):
    n_particles: int = Field(400, ge=3, description="fluid particles (boundary ones excluded)")
    left: State = Field(SOD_LEFT, description="state A, left of the first interface")
    middle: State = Field(SOD_RIGHT, description="state B, between the interfaces")
    right: State = Field(SOD_LEFT, description="state C, right of the second interface")
    domain: tuple[float, float] = (0.0, 1.0)
    interfaces: tuple[float, float] = (0.25, 0.75)
    t_end: float = Field(0.1, gt=0)
    gamma: float = Field(1.4, gt=1.0, description="adiabatic index")
    boundary_layers: int = Field(12, ge=0, description="fixed particles beyond each end")

    @model_validator(mode="after")
    def _ordered(self):
        (a, b), (x1, x2) = self.domain, self.interfaces
        if not a < x1 < x2 < b:
            raise ValueError(f"need domain[0] < interfaces[0] < interfaces[1] < domain[1], got "
                             f"{self.domain} and {self.interfaces}")
        return self


class TwoTube(Problem):
    name = "two-tube"
    description = "Two shock tubes side by side: three states, exact until their waves meet (Toro 2009 ch. 4)"
    dimension = 1
    Params = TwoTubeParams

    @property
    def states(self) -> tuple[State, State, State]:
        return self.params.left, self.params.middle, self.params.right

    def default_run(self):
        return {"t_end": self.params.t_end}

    def meeting_time(self) -> float:
        """When the fastest wave of (A, B) meets the slowest of (B, C); inf if never."""
        a, b, c = (s.primitive for s in self.states)
        first, second = riemann_waves(a, b, self.params.gamma), riemann_waves(b, c, self.params.gamma)
        fastest = max(first.right_speeds) if first.right != "none" else first.u_star
        slowest = min(second.left_speeds) if second.left != "none" else second.u_star
        x1, x2 = self.params.interfaces
        return (x2 - x1) / (fastest - slowest) if fastest > slowest else np.inf

    def initial_particles(self):
        prm = self.params
        t = tube((prm.domain[0], *prm.interfaces, prm.domain[1]), [s.density for s in self.states],
                 prm.n_particles, prm.boundary_layers)
        density, velocity, pressure = (np.array([getattr(s, f) for s in self.states])[t.segment]
                                       for f in ("density", "velocity", "pressure"))
        return ParticleSet(t.x, velocity, t.mass, density, pressure=pressure, fixed=t.fixed)

    def exact(self, t, positions):
        if t >= self.meeting_time():
            return None
        prm = self.params
        x = np.asarray(positions, float).reshape(len(positions), -1)[:, 0]
        (x1, x2), (a, b, c) = prm.interfaces, (s.primitive for s in self.states)
        first = riemann_profile(x, t, a, b, x1, prm.gamma)
        second = riemann_profile(x, t, b, c, x2, prm.gamma)
        near = x < 0.5 * (x1 + x2)
        return {key: np.where(near, first[key], second[key]) for key in first}


@hookimpl
def gsph_register(registry):
    registry.add_problem(TwoTube)
    registry.get("problem", "sod").add_preset("lax", LAX)
