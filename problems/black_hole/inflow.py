r"""The inflow boundary: the analytic supersonic inflow, its trajectories and the ring lattice.

Particles enter at ``r_inject`` (r_b) on the supersonic branch of the analytic inflow (the
outer branch, which passes the outer sonic point at 410): inward radial speed v(r_b), sound
speed a(r_b) (hence p = Sigma a^2/gamma and e = a^2/(gamma (gamma-1))), v_phi = lambda / r_b,
Sigma(r_b) = ``sigma_inject`` (the density scale is free). They come in rings of
``n_azimuth`` equal-mass particles evenly spaced in azimuth, consecutive rings shifted by
half a spacing (a hexagonal lattice: radial spacing sqrt(3)/2 of the azimuthal one at r_b),
one ring every T = dr_b / v(r_b), so the injected mass rate N m / T is the analytic
accretion rate 2 pi r_b Sigma(r_b) v(r_b) exactly.

A ring j crosses r_b at t_j = j T and sits at r(t) = R(t_j - t), theta(t) = theta_j - A(r),
R and A tabulated once from dt = dr / v and dtheta = lambda dr / (r^2 v)
(:class:`Trajectory`); the buffer rings outside r_b and the initial fills are placed on
these trajectories.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from problems.black_hole.analytic import solve
from problems.black_hole.sector import wrap_azimuth

if TYPE_CHECKING:
    from problems.black_hole.problem import BlackHoleParams

#: radial spacing / azimuthal spacing of the injected lattice at r_b (hexagonal)
ASPECT = math.sqrt(3.0) / 2.0


class Trajectory:
    """Radius and azimuth of a fluid element along a steady radial profile v(r).

    tau(r) = int_{r_b}^r dr'/v (time before crossing r_b, negative inside) and
    A(r) = int_{r_b}^r lambda/(r'^2 v) dr' (azimuth still to sweep before r_b),
    tabulated on the profile's grid (trapezoid; interpolated linearly).
    """

    def __init__(self, r, v, a, sigma, lam, r_b, tau_offset=0.0, ang_offset=0.0):
        self.r, self.v, self.a, self.log_sigma = r, v, a, np.log(sigma)
        tau = _cumulative_trapezoid(1.0 / v, r)
        ang = _cumulative_trapezoid(lam / (r * r * v), r)
        self.tau = tau - np.interp(r_b, r, tau) + tau_offset
        self.ang = ang - np.interp(r_b, r, ang) + ang_offset

    def radius_at(self, tau):
        return np.interp(tau, self.tau, self.r)

    def tau_at(self, r):
        return np.interp(r, self.r, self.tau)

    def angle_at(self, r):
        return np.interp(r, self.r, self.ang)

    def fields_at(self, r):
        return (np.interp(r, self.r, self.v), np.interp(r, self.r, self.a),
                np.exp(np.interp(r, self.r, self.log_sigma)))


class Inflow:
    """The analytic supersonic inflow (outer branch) and the lattice it is injected on.

    ``trajectory`` follows the shock-free inflow from beyond the buffer down to
    r_absorb; ``shocked`` (built on demand) follows the analytic shocked solution
    (``profile``), the same outside the shock.
    """

    def __init__(self, prm: BlackHoleParams):
        sol = solve(prm.energy, prm.angular_momentum, prm.gamma, r_ref=prm.r_inject,
                    sigma_ref=prm.sigma_inject, require_shock=False)
        self.solution = sol
        self.gamma, self.lam = prm.gamma, prm.angular_momentum
        self.r_b, self.n, self.r_absorb = prm.r_inject, prm.n_azimuth, prm.r_absorb
        self.per_ring = prm.n_azimuth // prm.sectors  # particles of a ring inside the sector
        self.sector = 2.0 * math.pi / prm.sectors
        if not prm.r_absorb < sol.inner_sonic:
            raise ValueError(f"r_absorb = {prm.r_absorb} must lie inside the inner sonic point "
                             f"{sol.inner_sonic:.4g} (the flow must leave supersonically)")
        self.v_b = float(sol.radial_velocity(self.r_b, "outer"))
        if not (math.isfinite(self.v_b) and self.r_b < sol.outer_sonic):
            raise ValueError(f"r_inject = {self.r_b} is not on the supersonic inflow (outer sonic point "
                             f"{sol.outer_sonic:.4g})")
        self.ds_b = 2.0 * math.pi * self.r_b / self.n  # azimuthal spacing at r_b
        self.dr_b = ASPECT * self.ds_b  # radial spacing at r_b
        self.period = self.dr_b / self.v_b  # T: one ring per period
        self.mass_rate = float(sol.mass_flux(self.r_b, "outer"))  # 2 pi r_b Sigma_b v_b
        self.particle_mass = self.mass_rate * self.period / self.n
        self.r_out = self.r_b + (prm.buffer_rings + 0.5) * self.dr_b  # outer edge of the buffer
        r_hi = self.r_b + (prm.buffer_rings + 3) * self.dr_b * 1.5
        self.r_lo = max(1.0 + 0.5 * (prm.r_absorb - 1.0), 0.9 * prm.r_absorb)
        if not r_hi < sol.outer_sonic:
            raise ValueError(f"the buffer reaches r = {r_hi:.4g}, beyond the outer sonic point "
                             f"{sol.outer_sonic:.4g}: lower r_inject or raise n_azimuth")
        r = np.geomspace(self.r_lo, r_hi, 2001)
        v, a, sigma = self._branch(r, "outer")
        if not np.all(np.isfinite(v)):
            raise ValueError(f"the supersonic inflow branch does not reach from r = {self.r_lo:.4g} to r_b")
        self.trajectory = Trajectory(r, v, a, sigma, self.lam, self.r_b)
        self._shocked = None

    def _branch(self, r, branch):
        """v, a, Sigma on a branch (accretion side), from one Mach-number root per r."""
        sol = self.solution
        mach = np.asarray(sol.mach(r, branch), float)
        mdot = sol.mdot_hat_outer if branch == "outer" else sol.mdot_hat_inner
        coeff = sol.sigma_coefficient_outer if branch == "outer" else sol.sigma_coefficient_inner
        n = sol.polytropic_index
        a = (mdot / (mach * r)) ** (1.0 / (2.0 * n + 1.0))  # [A4]
        return mach * a, a, coeff * a ** (2.0 * n)

    @property
    def shocked(self) -> Trajectory:
        """Trajectory through the analytic shocked solution (inner branch inside r_s)."""
        if self._shocked is None:
            sol = self.solution
            if not sol.has_shock:
                raise ValueError(f"initial = 'shocked' needs a standing shock; (E, lambda, gamma) = "
                                 f"({sol.energy}, {sol.angular_momentum}, {sol.gamma}) has none")
            r_s = sol.shock_radius
            outer = self.trajectory
            r = np.geomspace(self.r_lo, r_s, 2001)
            r[-1] = r_s * (1.0 - 1e-12)
            v, a, sigma = self._branch(r, "inner")
            # match time and azimuth at the shock to the outer trajectory
            inner = Trajectory(r, v, a, sigma, self.lam, r_s, float(outer.tau_at(r_s)), float(outer.angle_at(r_s)))
            keep = outer.r > r_s
            self._shocked = MergedTrajectory(inner, outer, keep)
        return self._shocked

    def state(self, r, theta, trajectory=None):
        """Positions, velocities and thermodynamic state of the inflow at (r, theta)."""
        v, a, sigma = (trajectory or self.trajectory).fields_at(r)
        cos, sin = np.cos(theta), np.sin(theta)
        v_phi = self.lam / r
        position = np.column_stack([r * cos, r * sin])
        velocity = np.column_stack([-v * cos - v_phi * sin, -v * sin + v_phi * cos])
        pressure = sigma * a * a / self.gamma
        e = a * a / (self.gamma * (self.gamma - 1.0))
        return position, velocity, sigma, pressure, e

    def ring(self, j: int, t: float, trajectory=None):
        """Ring j (crossing r_b at t_j = j T) at time t: r, theta of its particles in the sector."""
        traj = trajectory or self.trajectory
        r = float(traj.radius_at(j * self.period - t))
        return np.full(self.per_ring, r), self.azimuth(np.arange(self.per_ring), j, r, traj)

    def azimuth(self, k, j, r, trajectory=None):
        """Azimuth in the sector [-SEAM, sector - SEAM) of particle k of ring j at radius r."""
        theta = (2.0 * math.pi / self.n) * (k + 0.5 * (j % 2)) - (trajectory or self.trajectory).angle_at(r)
        return wrap_azimuth(theta, self.sector)


class MergedTrajectory(Trajectory):
    """Two trajectory tables joined at the shock (inner below, outer above)."""

    def __init__(self, inner: Trajectory, outer: Trajectory, keep_outer):
        self.r = np.concatenate([inner.r, outer.r[keep_outer]])
        self.v = np.concatenate([inner.v, outer.v[keep_outer]])
        self.a = np.concatenate([inner.a, outer.a[keep_outer]])
        self.log_sigma = np.concatenate([inner.log_sigma, outer.log_sigma[keep_outer]])
        self.tau = np.concatenate([inner.tau, outer.tau[keep_outer]])
        self.ang = np.concatenate([inner.ang, outer.ang[keep_outer]])


def _cumulative_trapezoid(y, x):
    out = np.zeros_like(x)
    out[1:] = np.cumsum(0.5 * (y[1:] + y[:-1]) * np.diff(x))
    return out
