"""Sod shock tube in a 2D box, periodic in y: the multi-D methods against the 1D exact solution.

The 1D ``sod`` lattice (same presets and parameters; spacing dx_K = m_1D / rho_K along
x) and ``rows`` fix the particle mass m = rho_K dx_K dy and the period W = rows * dy,
dy = sqrt(dx_L dx_R). ``arrangement`` places the particles:

- ``"rows"``: every row is the 1D lattice and all rows share dy, so the cells are
  anisotropic (dx/dy = sqrt(rho_R/rho_L) on the left, its inverse on the right);
  common rows keep the lattice mirror-symmetric about every row.
- ``"lattice"``, ``"hexagonal"``, ``"glass"`` (:mod:`framework.arrangements`): isotropic;
  each half K fills [end, interface] x [0, W) at the spacing s_K = sqrt(m / rho_K)
  with its own row count, the counts rounded so it tiles its half exactly
  (m_K = rho_K * half area / count: equal masses up to that rounding).

Boundary particles (fixed) continue the arrangement ``boundary_layers`` spacings beyond
both ends (for ``"rows"``: each row, as in 1D; otherwise copies of the half shifted by
its length, :func:`framework.arrangements.beyond`). With ``jitter`` > 0 every fluid
particle is displaced by a uniform random fraction in [-jitter, jitter] of its spacing
along each axis (seeded by ``seed``), density and pressure unchanged. Particle ids run
along y fastest: for ``"rows"`` id = column * rows + row; otherwise by x, then y.
``exact`` is the 1D exact solution along x.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from framework.arrangements import arrange, beyond
from framework.hookspecs import hookimpl
from framework.particles import ParticleSet
from problems.sod import Sod, SodParams


class Sod2DParams(SodParams):
    rows: int = Field(12, ge=1, description="rows of the 1D lattice across the periodic y direction; "
                      "they fix the period and the particle mass")
    arrangement: Literal["lattice", "hexagonal", "glass", "rows"] = Field(
        "lattice", description="particle arrangement: isotropic per half, or the 1D lattice in equal rows")
    jitter: float = Field(0.0, ge=0, lt=0.5, description="random displacement, fraction of the spacing")
    seed: int = Field(0, description="seed of the jitter")


class Sod2D(Sod):
    name = "sod-2d"
    description = "Sod shock tube in a 2D box periodic in y, equal-mass lattice (Sod 1978)"
    dimension = 2
    Params = Sod2DParams

    def spacing(self) -> tuple[float, float, float]:
        """(dx_L, dx_R, dy) of the lattice."""
        prm = self.params
        _, m, left, _ = self.lattice()
        dx_l = m[left][0] / prm.left.density
        dx_r = m[~left][0] / prm.right.density
        return dx_l, dx_r, float(np.sqrt(dx_l * dx_r))

    def initial_particles(self):
        if self.params.arrangement == "rows":
            return self.rows()
        prm = self.params
        (a, b), x0, nb = prm.domain, prm.interface, prm.boundary_layers
        dx_l, _, dy = self.spacing()
        width = prm.rows * dy
        mass = prm.left.density * dx_l * dy
        parts = []
        for lo, hi, side, rho in ((a, x0, -1, prm.left.density), (x0, b, 1, prm.right.density)):
            s = float(np.sqrt(mass / rho))
            fluid = arrange(prm.arrangement, (lo, 0.0), (hi, width), s, (False, True))
            m = rho * (hi - lo) * width / len(fluid)
            ends = beyond(fluid, (lo, 0.0), (hi, width), 0, side, nb * s)
            for x, fixed in ((fluid, False), (ends, True)):
                parts.append((x, np.full(len(x), m), np.full(len(x), s), np.full(len(x), fixed),
                              np.full(len(x), side < 0)))
        x = np.concatenate([p[0] for p in parts])
        order = np.lexsort((x[:, 1], x[:, 0]))
        x, m, s, fixed, left = (np.concatenate([p[i] for p in parts])[order] for i in range(5))
        if prm.jitter > 0:
            rng = np.random.default_rng(prm.seed)
            free = ~fixed
            x[free] += prm.jitter * s[free, None] * rng.uniform(-1.0, 1.0, (free.sum(), 2))
        return self._particles(x, m, left, fixed)

    def _particles(self, x, m, left, fixed):
        prm = self.params
        pick = lambda attr: np.where(left, getattr(prm.left, attr), getattr(prm.right, attr))  # noqa: E731
        velocity = np.stack([pick("velocity"), np.zeros(len(x))], axis=1)
        return ParticleSet(x, velocity, m, pick("density"), pressure=pick("pressure"), fixed=fixed)

    def rows(self):
        """The ``"rows"`` arrangement: the 1D lattice repeated in ``rows`` rows of spacing dy."""
        prm = self.params
        x1, m1, left1, fixed1 = self.lattice()
        dy = self.spacing()[2]
        rows = prm.rows
        x = np.repeat(x1, rows)
        y = np.tile((np.arange(rows) + 0.5) * dy, x1.size)
        left, fixed = np.repeat(left1, rows), np.repeat(fixed1, rows)
        dx = np.repeat(m1 / np.where(left1, prm.left.density, prm.right.density), rows)
        if prm.jitter > 0:
            rng = np.random.default_rng(prm.seed)
            free = ~fixed
            x[free] += prm.jitter * dx[free] * rng.uniform(-1.0, 1.0, free.sum())
            y[free] += prm.jitter * dy * rng.uniform(-1.0, 1.0, free.sum())
        return self._particles(np.stack([x, y], axis=1), np.repeat(m1, rows) * dy, left, fixed)

    def periodic_box(self):
        return np.array([0.0, self.params.rows * self.spacing()[2]])


@hookimpl
def gsph_register(registry):
    registry.add_problem(Sod2D)
