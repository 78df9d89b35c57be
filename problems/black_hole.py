r"""Black-hole accretion with a standing shock: the paper's 2D test (its Figs. 5-6).

Inviscid gas of constant specific angular momentum lambda falls in the disc plane
onto a black hole described by the Paczynski-Wiita potential (units r_g = 2GM/c^2 = 1,
c = 1); its analytic solution (:mod:`problems.analytic.black_hole`, imported lazily)
has a standing shock at r_s = 14.68 for the defaults gamma = 4/3, lambda = 1.9,
E = 0.003.  The 2D SPH density is the surface density Sigma and the pressure a 2D
pressure, which are exactly the variables of the analytic "flat" (constant-thickness)
flow.

Gravity (a source term only this problem declares)
    g = -grad phi = -r_hat / (2 (r - 1)^2),   phi = -1 / (2 (r - 1)),
    added to dv/dt, and g . v to dU/dt (U the specific total energy).

Inflow: particles enter at ``r_inject`` (r_b) on the supersonic branch of the
analytic inflow (the outer branch, which passes the outer sonic point at 410):
inward radial speed v(r_b), sound speed a(r_b) (hence p = Sigma a^2/gamma and
e = a^2/(gamma (gamma-1))), v_phi = lambda / r_b, Sigma(r_b) = ``sigma_inject``
(the density scale is free).  They come in rings of ``n_azimuth`` equal-mass
particles evenly spaced in azimuth, consecutive rings shifted by half a spacing
(a hexagonal lattice: radial spacing sqrt(3)/2 of the azimuthal one at r_b), one
ring every T = dr_b / v(r_b), so the injected mass rate N m / T is the analytic
accretion rate 2 pi r_b Sigma(r_b) v(r_b) exactly.

Outer boundary (buffer rings): an injected ring alone would feel pressure from
the inside only and expand outward, and particles near r_b would miss half their
kernel.  So the rings that are about to enter are already present outside r_b as
``buffer_rings`` *fixed* particles (``ParticleSet.fixed``: the method leaves their
state alone).  After every step each buffer particle is put exactly on its analytic
trajectory, r(t) = R(t_j - t) and theta(t) = theta_j - A(r), with the analytic
state there (R and A are tabulated once from dt = dr / v and dtheta = lambda dr /
(r^2 v)); a ring turns into fluid (fixed = False) once it crosses r_b, and a new
ring is created at the outer end of the buffer at the same moment.  Fluid
particles therefore always see a full kernel of exact inflow outside r_b, and the
inflow keeps its analytic mass rate whatever happens inside.

Inner boundary: fluid particles inside ``r_absorb`` (default 2.0, below the inner
sonic point 2.22, where the flow is supersonic again and nothing propagates back
out) are absorbed: counted, then kept for ``sink_layer`` smoothing lengths as fixed
*ghosts* that continue inward with their exit radial speed and angular momentum and
their frozen exit state (a zero-gradient supersonic outflow condition), then
deleted.  Without them the fluid would end at a vacuum edge, where the pressure
pulls gas into the hole and Method 2's one-sided interface lengths can collapse.
Fluid particles that leave through the buffer (r > r_b + the buffer width) are
removed as outflow.  Ids are stable (``ParticleSet.append`` hands out fresh ones),
so the output shows arrivals and removals as NaN where a particle is absent.
Before ``absorb_from`` (default 0) r_absorb is a reflecting wall instead: gas piles
up and a shock forms and moves out, a start-up for runs from the shock-free state.

One sector (``sectors`` = n > 1): only 0 <= theta < 2 pi / n is simulated (N / n particles
per ring); fluid leaving it through one edge re-enters through the other, rotated, and
every particle within ``IMAGE_REACH`` smoothing lengths of the sector after a rotation by
a multiple of 2 pi / n has a fixed image there (``ParticleSet.images``, refreshed by the
method at every stage).  For a rotation-invariant method this is the full disc to
round-off, without the azimuthal modes that are not multiples of n.  Masses and fluxes
in the output are the full disc's.

Initial state (``initial``): ``"pre-shock"`` fills r_absorb < r <= r_b with the
supersonic analytic inflow (the shock-free branch, itself a steady solution),
``"shocked"`` with the analytic shocked solution (rings placed along its
trajectories, so the lattice carries its mass flux), ``"empty"`` starts with one
injected ring and the buffer only.

Diagnostics (``snapshot_variables``), on ``n_bins`` geometric radial bins between
r_absorb and r_b, azimuthally averaged over the fluid particles of each bin:
``mach_profile`` (mean radial Mach number v_in / a), ``angular_momentum_profile``
(mean x v_y - y v_x), ``surface_density_profile`` (bin mass / bin area),
``mass_flux_profile`` (sum m v_in / bin width = 2 pi r <Sigma v_in>),
``bernoulli_profile`` (mean v^2/2 + a^2/(gamma-1) + phi), ``bin_count``,
``enclosed_mass`` (fluid mass inside each bin edge); the measured shock radius
``shock_radius`` (outermost inward crossing of M = 1, linear between bin centres)
and ``shock_radius_steepest`` (largest rise of M between adjacent bins); the
bookkeeping counters ``n_injected`` (every particle that became fluid, the
initial fill included), ``n_absorbed``, ``n_outflow``, ``n_removed``, ``n_fluid``,
``n_buffer`` and the masses ``fluid_mass``, ``injected_mass``, ``absorbed_mass``,
``outflow_mass``, ``n_ghost``; ``azimuthal_mode_amplitude`` (A_k, k = 1-4, of the
post-shock mass: 0 while the flow is axisymmetric); per particle ``particle_kind`` (0 fluid, 1 buffer,
2 ghost, 3 sector image), ``radial_mach`` and
``specific_angular_momentum``.  ``static_variables`` stores the analytic curves
(``analytic_*`` on ``analytic_radius``) and the analytic scalars.
:func:`summary` turns a run into the acceptance numbers of issue 7.

Presets: ``fast`` (test suite: 64 particles per ring, ~1300 fluid particles, from
the pre-shock state to t = 500) and ``paper`` (benchmark: 128 per ring, ~5000-6000
fluid particles, from the analytic shocked state to t = 1500).
"""

from __future__ import annotations

import math
import warnings
from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from framework.components import Params, Problem
from framework.hookspecs import hookimpl
from framework.particles import Images, ParticleSet, rotated

#: preset -> defaults of the fields left unset
PRESETS = {
    "fast": {"n_azimuth": 64, "t_end": 500.0, "n_bins": 48, "absorb_from": 0.0, "initial": "pre-shock",
             "split_aspect": 0.0},
    "paper": {"n_azimuth": 128, "t_end": 1500.0, "n_bins": 64, "absorb_from": 0.0, "initial": "shocked",
              "split_aspect": 1.5},
}
#: azimuthal wavenumbers of the post-shock asymmetry diagnostic
AZIMUTHAL_MODES = np.arange(1, 5)
#: post-shock azimuthal mode amplitude above which the flow no longer counts as axisymmetric
ASYMMETRY_ONSET = 0.02
#: radial spacing / azimuthal spacing of the injected lattice at r_b (hexagonal)
ASPECT = math.sqrt(3.0) / 2.0
#: a particle has rotated images where they lie within this many of its smoothing lengths of
#: the sector: two kernel supports (2 h each) and a margin, so that the images next to the
#: sector have full neighbourhoods of their own (their gradients are exact)
IMAGE_REACH = 5.0
#: a sector is -SEAM <= theta < 2 pi / sectors - SEAM: round-off never moves a particle on
#: an edge back and forth between the two edges
SEAM = 1e-9


class BlackHoleParams(Params):
    preset: Literal["fast", "paper"] = Field("fast", description="fast (tests) | paper (benchmark)")
    gamma: float = Field(4.0 / 3.0, gt=1.0, description="adiabatic index")
    angular_momentum: float = Field(1.9, gt=0, description="specific angular momentum lambda = r v_phi")
    energy: float = Field(0.003, description="Bernoulli constant E of the inflow")
    r_inject: float = Field(50.0, gt=1.0, description="injection radius r_b")
    r_absorb: float = Field(2.0, gt=1.0, description="fluid inside this radius is removed "
                            "(below the inner sonic point)")
    sigma_inject: float = Field(1.0, gt=0, description="surface density of the inflow at r_b (free scale)")
    n_azimuth: int | None = Field(None, ge=8, description="particles per injected ring")
    buffer_rings: int = Field(4, ge=1, description="fixed inflow rings kept outside r_b")
    initial: Literal["pre-shock", "empty", "shocked"] | None = Field(
        None, description="pre-shock: filled with the supersonic inflow down to r_absorb; "
        "empty: one injected ring plus the buffer; shocked: the analytic shocked solution "
        "(default: the preset's)")
    absorb_from: float | None = Field(None, ge=0, description="time at which the inner sink opens; "
                                      "before it r_absorb is a reflecting wall (start-up that lets the shock form)")
    sink_layer: float = Field(2.0, ge=0, description="absorbed particles stay as fixed ghosts carrying their "
                              "exit state inward for this many smoothing lengths (0: removed at once)")
    split_aspect: float | None = Field(None, ge=0, description="post-shock fluid particles split radially in "
                                       "two where the analytic ring lattice is more than this many times "
                                       "longer radially than azimuthally (0: never; default: the preset's)")
    sectors: int = Field(1, ge=1, description="simulate one sector of angle 2 pi / sectors with "
                         "rotational-periodic images at its two edges (1: the full disc); suppresses "
                         "azimuthal modes that are not multiples of sectors")
    n_bins: int | None = Field(None, ge=4, description="radial bins of the diagnostics")
    t_end: float | None = Field(None, gt=0, description="end time (default: the preset's)")

    @model_validator(mode="after")
    def _fill(self):
        for key, value in PRESETS[self.preset].items():
            if getattr(self, key) is None:
                object.__setattr__(self, key, value)
        if self.n_azimuth % self.sectors:
            raise ValueError(f"n_azimuth = {self.n_azimuth} must be a multiple of sectors = {self.sectors}")
        if not self.r_absorb < self.r_inject:
            raise ValueError(f"r_absorb = {self.r_absorb} must be smaller than r_inject = {self.r_inject}")
        return self


class _Trajectory:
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


class _Inflow:
    """The analytic supersonic inflow (outer branch) and the lattice it is injected on.

    ``trajectory`` follows the shock-free inflow from beyond the buffer down to
    r_absorb; ``shocked`` (built on demand) follows the analytic shocked solution
    (``profile``), the same outside the shock.
    """

    def __init__(self, prm: BlackHoleParams):
        from problems.analytic.black_hole import solve  # noqa: PLC0415 (keeps `gsph list` light)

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
        self.trajectory = _Trajectory(r, v, a, sigma, self.lam, self.r_b)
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
    def shocked(self) -> _Trajectory:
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
            inner = _Trajectory(r, v, a, sigma, self.lam, r_s, float(outer.tau_at(r_s)), float(outer.angle_at(r_s)))
            keep = outer.r > r_s
            self._shocked = _Merged(inner, outer, keep)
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


class _Merged(_Trajectory):
    """Two trajectory tables joined at the shock (inner below, outer above)."""

    def __init__(self, inner: _Trajectory, outer: _Trajectory, keep_outer):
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


def potential(r):
    """Paczynski-Wiita potential phi = -1/(2 (r - 1))."""
    return -0.5 / (np.asarray(r, float) - 1.0)


class BlackHole(Problem):
    name = "black-hole"
    description = ("2D accretion onto a black hole (Paczynski-Wiita) with a standing shock; "
                   "injection at r_b, absorption inside the inner sonic point (Molteni & Bilello Figs. 5-6; "
                   "Molteni, Toth & Kuznetsov 1999)")
    dimension = 2
    Params = BlackHoleParams
    output_variables = ("particle_kind", "radial_mach", "specific_angular_momentum", "mach_profile",
                        "angular_momentum_profile", "surface_density_profile", "mass_flux_profile",
                        "bernoulli_profile", "bin_count", "enclosed_mass", "shock_radius",
                        "shock_radius_steepest", "n_injected", "n_absorbed", "n_outflow", "n_split", "n_removed",
                        "n_fluid", "n_buffer", "n_ghost", "fluid_mass", "injected_mass", "absorbed_mass", "outflow_mass",
                        "azimuthal_mode_amplitude")

    def __init__(self, params=None):
        super().__init__(params)
        self._inflow = None
        self._static = None
        self._eta = None
        self._split_radii = None
        self._dv_dr = None  # d v_in / dr along the analytic shocked trajectory
        self._reset_counters()

    def _reset_counters(self):
        self.counters = {"n_injected": 0, "n_absorbed": 0, "n_outflow": 0, "n_split": 0}
        self.masses = {"injected_mass": 0.0, "absorbed_mass": 0.0, "outflow_mass": 0.0}
        self._rings: list[tuple[int, int]] = []  # (ring index j, first id) of the buffer rings
        self._next_ring = 0
        # sink ghosts: id, radius, azimuth, inward speed, angular momentum, radius of removal
        self._ghosts = {k: np.zeros(0, np.int64 if k == "id" else float)
                        for k in ("id", "r", "theta", "v_in", "lam", "r_end")}
        # rotated images at the sector edges: id and key = source id * sectors + shift
        self._images = {"id": np.zeros(0, np.int64), "key": np.zeros(0, np.int64)}
        self._t_prev = 0.0

    @property
    def inflow(self) -> _Inflow:
        if self._inflow is None:
            self._inflow = _Inflow(self.params)
        return self._inflow

    def default_run(self):
        return {"t_end": self.params.t_end}

    # ---------------------------------------------------------------- particles
    def _ring_set(self, rings: list[int], t: float, fixed: bool, trajectory=None) -> ParticleSet:
        inflow = self.inflow
        trajectory = trajectory or inflow.trajectory
        if rings:
            parts = [inflow.ring(j, t, trajectory) for j in rings]
            r = np.concatenate([p[0] for p in parts])
            theta = np.concatenate([p[1] for p in parts])
        else:
            r = theta = np.zeros(0)
        x, v, sigma, p, e = inflow.state(r, theta, trajectory)
        return ParticleSet(x.reshape(-1, 2), v.reshape(-1, 2), inflow.particle_mass, sigma, pressure=p,
                           internal_energy=e, fixed=np.full(r.size, fixed))

    def initial_particles(self):
        prm, inflow = self.params, self.inflow
        self._reset_counters()
        traj = inflow.shocked if prm.initial == "shocked" else inflow.trajectory
        j_min = 0
        if prm.initial != "empty":
            j_min = int(math.ceil(traj.tau_at(prm.r_absorb) / inflow.period))
            while traj.radius_at(j_min * inflow.period) <= prm.r_absorb:
                j_min += 1
        fluid = list(range(j_min, 1))
        buffer = list(range(1, prm.buffer_rings + 1))
        state = self._ring_set(fluid, 0.0, fixed=False, trajectory=traj)
        state.append(self._ring_set(buffer, 0.0, fixed=True))
        state.ids[:] = np.arange(len(state))
        state.require("total_energy")
        state.total_energy[:] = state.internal_energy + 0.5 * np.sum(state.velocity**2, axis=1)
        n_fluid = len(fluid) * inflow.per_ring
        self.counters["n_injected"] = n_fluid
        self.masses["injected_mass"] = n_fluid * inflow.particle_mass
        self._rings = [(j, n_fluid + k * inflow.per_ring) for k, j in enumerate(buffer)]
        self._next_ring = prm.buffer_rings + 1
        self._update_images(state)
        return state

    # ---------------------------------------------------------------- physics
    def add_sources(self, state):
        """Paczynski-Wiita gravity g = -r_hat / (2 (r-1)^2) on the fluid particles."""
        x, v = state.fields["position"], state.fields["velocity"]
        r = np.sqrt(np.einsum("ij,ij->i", x, x))
        g = np.where(state.fixed, 0.0, -0.5 / ((r - 1.0) ** 2 * np.maximum(r, 1e-300)))
        acc = g[:, None] * x
        state.rates["velocity"] += acc
        state.rates["total_energy"] += np.einsum("ij,ij->i", acc, v)

    def after_step(self, state, t):
        """Sinks, splits, sector edges, the buffer and new rings. Always True: the buffer
        moves every step, and the neighbour list and densities must follow it."""
        prm, inflow = self.params, self.inflow
        if not self._rings and np.any(state.fixed):
            self._rebuild_rings(state, t)  # a resumed run: recover the buffer from the particles
        # 1. sinks: ghosts move on (and leave); fluid inside r_absorb is absorbed (a reflecting
        #    wall before absorb_from); outflow through the buffer
        if self._ghosts["id"].size:
            self._move_ghosts(state, t)
        self._t_prev = t
        self._wrap(state)
        x = state.fields["position"]
        r = np.sqrt(np.einsum("ij,ij->i", x, x))
        fluid = ~state.fixed
        absorbed = fluid & (r < prm.r_absorb)
        if t < prm.absorb_from and absorbed.any():
            self._reflect(state, absorbed, r)
            absorbed[:] = False
        outflow = fluid & (r > inflow.r_out)
        if absorbed.any() or outflow.any():
            m = state.fields["mass"]
            self.counters["n_absorbed"] += int(absorbed.sum())
            self.counters["n_outflow"] += int(outflow.sum())
            self.masses["absorbed_mass"] += float(m[absorbed].sum())
            self.masses["outflow_mass"] += float(m[outflow].sum())
            if prm.sink_layer > 0:
                self._add_ghosts(state, absorbed, r)
                absorbed[:] = False
            state.keep(~(absorbed | outflow))
        if prm.split_aspect > 0:
            self._split(state)
        # 2. buffer rings on their analytic trajectories; 3. those past r_b become fluid
        self._place_buffer(state, t)
        crossed = [(j, i0) for j, i0 in self._rings if j * inflow.period - t <= 0.0]
        if crossed:
            ids = state.ids
            for j, i0 in crossed:
                turn = (ids >= i0) & (ids < i0 + inflow.per_ring)
                state.fixed[turn] = False
                self.counters["n_injected"] += int(turn.sum())
                self.masses["injected_mass"] += float(state.fields["mass"][turn].sum())
            self._rings = [ring for ring in self._rings if ring not in crossed]
        # 4. new rings at the outer end of the buffer
        new = []
        while (self._next_ring - prm.buffer_rings) * inflow.period <= t:
            new.append(self._next_ring)
            self._next_ring += 1
        if new:
            ring_set = self._ring_set(new, t, fixed=True)
            self._complete_fields(ring_set, state)
            first = state.next_id
            state.append(ring_set)
            self._rings += [(j, first + k * inflow.per_ring) for k, j in enumerate(new)]
            self._place_buffer(state, t)
        self._update_images(state)
        return True

    @property
    def split_radii(self) -> np.ndarray:
        """r_g: a fluid particle of generation g (mass m / 2^g) splits inside r_g, the outermost
        post-shock radius where the analytic ring lattice, v T radially by 2 pi r / N in azimuth,
        is more than split_aspect 2^g times longer radially than azimuthally."""
        if self._split_radii is None:
            inflow, a_max = self.inflow, self.params.split_aspect
            radii = []
            if a_max > 0:
                sol, traj = inflow.solution, inflow.shocked
                post = (traj.r > self.params.r_absorb) & (traj.r < sol.shock_radius)
                r = traj.r[post]
                aspect = traj.v[post] * inflow.period * inflow.n / (2.0 * math.pi * r)
                while np.any(aspect > a_max * 2.0 ** len(radii)):
                    radii.append(float(r[aspect > a_max * 2.0 ** len(radii)].max()))
            self._split_radii = np.array(radii)
        return self._split_radii

    def _split(self, state) -> None:
        """Split the fluid particles of generation g inside r_g (``split_radii``) in two of half
        the mass at r -/+ delta, delta = v T / 2^(g+2) (a quarter of their ring spacing on the
        analytic solution). Each child keeps the parent's lambda, internal energy and density and
        gets the analytic radial velocity slope, v_r -/+ delta dv_r/dr: mass, momentum along r
        and angular momentum are conserved exactly."""
        inflow, f, radii = self.inflow, state.fields, self.split_radii
        x, m = f["position"], f["mass"]
        r = np.sqrt(np.einsum("ij,ij->i", x, x))
        g = np.rint(np.log2(inflow.particle_mass / m)).astype(np.int64)
        limit = np.where(g < radii.size, radii[np.minimum(g, radii.size - 1)], 0.0)
        idx = np.nonzero(~state.fixed & (r < limit) & (r > self.params.r_absorb))[0]
        if idx.size == 0:
            return
        traj = inflow.shocked
        if self._dv_dr is None:
            self._dv_dr = np.gradient(traj.v, traj.r)
        rr = r[idx]
        delta = np.interp(rr, traj.r, traj.v) * inflow.period / 2.0 ** (g[idx] + 2)
        slope = np.interp(rr, traj.r, self._dv_dr)  # d v_in / dr
        n_hat = x[idx] / rr[:, None]
        t_hat = np.column_stack([-n_hat[:, 1], n_hat[:, 0]])
        v = f["velocity"][idx]
        v_r, lam = np.sum(v * n_hat, axis=1), rr * np.sum(v * t_hat, axis=1)
        halves = []
        for sign in (-1.0, 1.0):
            r_c = rr + sign * delta
            child = {name: arr[idx] for name, arr in f.items()}
            child["position"] = n_hat * r_c[:, None]
            child["velocity"] = n_hat * (v_r - sign * delta * slope)[:, None] + t_hat * (lam / r_c)[:, None]
            child["mass"] = 0.5 * m[idx]
            if "smoothing_length" in child:  # h = eta (m / rho)^(1/2)
                child["smoothing_length"] = child["smoothing_length"] / math.sqrt(2.0)
            if "total_energy" in child:
                child["total_energy"] = child["internal_energy"] + 0.5 * np.sum(child["velocity"] ** 2, axis=1)
            halves.append(child)
        fields = {name: np.concatenate([h[name] for h in halves]) for name in f}
        children = ParticleSet(fields["position"], fields["velocity"], fields["mass"], fields["density"])
        children.fields = fields  # every field the running state has, not only the four above
        parents = np.zeros(len(state), bool)
        parents[idx] = True
        state.keep(~parents)
        state.append(children)
        self.counters["n_split"] += idx.size
        self.counters["n_injected"] += 2 * idx.size

    def _add_ghosts(self, state, absorbed, r):
        """Absorbed particles become fixed ghosts: their state is frozen at the exit, so the
        fluid near the sink sees a continued supersonic outflow instead of a vacuum edge."""
        f = state.fields
        x, v = f["position"][absorbed], f["velocity"][absorbed]
        rr = r[absorbed]
        h = f["smoothing_length"][absorbed] if "smoothing_length" in f else np.zeros(rr.size)
        lam = x[:, 0] * v[:, 1] - x[:, 1] * v[:, 0]
        v_in = np.maximum(-np.sum(x * v, axis=1) / rr, 1e-3)
        floor = 1.0 + 0.1 * (self.params.r_absorb - 1.0)
        new = {"id": state.ids[absorbed], "r": rr, "theta": np.arctan2(x[:, 1], x[:, 0]), "v_in": v_in,
               "lam": lam, "r_end": np.maximum(self.params.r_absorb - self.params.sink_layer * h, floor)}
        new["theta"] = wrap_azimuth(new["theta"], self.inflow.sector)
        self._ghosts = {k: np.concatenate([self._ghosts[k], new[k]]) for k in self._ghosts}
        state.fixed[absorbed] = True

    def _move_ghosts(self, state, t) -> None:
        """Ghosts fall at their exit radial speed and keep their angular momentum; those
        past their layer are deleted."""
        g, f = self._ghosts, state.fields
        dt = t - self._t_prev
        g["r"] = g["r"] - g["v_in"] * dt
        g["theta"] = wrap_azimuth(g["theta"] + g["lam"] / np.maximum(g["r"], 1.0) ** 2 * dt, self.inflow.sector)
        done = g["r"] < g["r_end"]
        if done.any():
            state.keep(~np.isin(state.ids, g["id"][done]))
            self._ghosts = g = {k: v[~done] for k, v in g.items()}
        # storage is id-sorted: ids only grow (append) and keep() preserves order, and the
        # scheduler does not reorder storage for problems that add or remove particles
        where = np.searchsorted(state.ids, g["id"])
        cos, sin = np.cos(g["theta"]), np.sin(g["theta"])
        v_phi = g["lam"] / g["r"]
        f["position"][where] = np.column_stack([g["r"] * cos, g["r"] * sin])
        v = np.column_stack([-g["v_in"] * cos - v_phi * sin, -g["v_in"] * sin + v_phi * cos])
        f["velocity"][where] = v
        if "total_energy" in f:
            f["total_energy"][where] = f["internal_energy"][where] + 0.5 * np.sum(v * v, axis=1)

    def _reflect(self, state, inside, r):
        """Mirror the particles inside r_absorb about the wall and reverse their radial velocity."""
        f, prm = state.fields, self.params
        x, v = f["position"][inside], f["velocity"][inside]
        rr = r[inside, None]
        n_hat = x / rr
        v_r = np.sum(v * n_hat, axis=1, keepdims=True)
        f["position"][inside] = n_hat * np.minimum(2.0 * prm.r_absorb - rr, 1.5 * prm.r_absorb)
        f["velocity"][inside] = v - 2.0 * np.minimum(v_r, 0.0) * n_hat

    def _place_buffer(self, state, t):
        """Put every buffer particle on its analytic trajectory with the analytic state."""
        if not self._rings:
            return
        inflow, f = self.inflow, state.fields
        sel = np.nonzero(state.fixed)[0]
        starts = np.array([i0 for _, i0 in self._rings])
        js = np.array([j for j, _ in self._rings])
        order = np.argsort(starts)
        starts, js = starts[order], js[order]
        ids = state.ids[sel]
        ring = np.searchsorted(starts, ids, side="right") - 1
        ok = (ring >= 0) & (ids - starts[np.maximum(ring, 0)] < inflow.per_ring)
        sel, ids, ring = sel[ok], ids[ok], ring[ok]
        j = js[ring]
        r = inflow.trajectory.radius_at(j * inflow.period - t)
        x, v, sigma, p, e = inflow.state(r, inflow.azimuth(ids - starts[ring], j, r))
        if self._eta is None and "smoothing_length" in f:  # the method's h = eta (m/rho)^(1/2)
            h0 = f["smoothing_length"][sel]
            self._eta = float(np.median(h0 / np.sqrt(f["mass"][sel] / f["density"][sel]))) if h0.size else 1.2
        f["position"][sel] = x
        f["velocity"][sel] = v
        f["density"][sel] = sigma
        f["pressure"][sel] = p
        f["internal_energy"][sel] = e
        if "total_energy" in f:
            f["total_energy"][sel] = e + 0.5 * np.sum(v * v, axis=1)
        if "sound_speed" in f:
            f["sound_speed"][sel] = np.sqrt(self.gamma * p / sigma)
        if "smoothing_length" in f:
            f["smoothing_length"][sel] = self._eta * np.sqrt(f["mass"][sel] / sigma)

    # ---------------------------------------------------------------- sector images
    def _wrap(self, state) -> None:
        """Fluid particles that left the sector through one edge re-enter through the other."""
        if self.params.sectors == 1:
            return
        f, sector = state.fields, self.inflow.sector
        turns = np.floor((sector_azimuth(f["position"]) + SEAM) / sector)
        out = np.nonzero(~state.fixed & (turns >= 1))[0]
        angle = -turns[out] * sector
        for name in ("position", "velocity"):
            f[name][out] = rotated(f[name][out], np.cos(angle), np.sin(angle))

    def _update_images(self, state) -> None:
        """Rotated copies (by multiples of the sector angle) of every particle that comes
        within ``IMAGE_REACH`` smoothing lengths of the sector from outside it: fixed
        particles the method refreshes from their source (``ParticleSet.sync_images``), so
        the sector's edges are rotational-periodic. Images that are still needed keep their
        ids."""
        n = self.params.sectors
        if n == 1:
            return
        f, sector = state.fields, self.inflow.sector
        img = self._images
        src = np.nonzero(~np.isin(state.ids, img["id"]))[0]
        x = f["position"][src]
        r = np.hypot(x[:, 0], x[:, 1])
        theta = sector_azimuth(x)
        h = f["smoothing_length"][src] if "smoothing_length" in f else 1.5 * np.sqrt(f["mass"][src] / f["density"][src])
        shift = np.arange(1, n)
        phi = theta[:, None] + shift[None, :] * sector  # image azimuth, outside the sector
        gap = np.minimum(phi - sector, 2.0 * math.pi - phi)  # angle to the nearer sector edge
        dist = np.where(gap < 0.5 * math.pi, r[:, None] * np.sin(np.maximum(gap, 0.0)), r[:, None])
        i_src, i_shift = np.nonzero(dist < IMAGE_REACH * h[:, None])
        keys = state.ids[src[i_src]] * n + shift[i_shift]
        still = np.isin(img["key"], keys)
        new = ~np.isin(keys, img["key"])
        if not still.all():
            state.keep(~np.isin(state.ids, img["id"][~still]))
            img = {k: v[still] for k, v in img.items()}
        if new.any():
            rows = np.searchsorted(state.ids, keys[new] // n)
            fields = {name: arr[rows].copy() for name, arr in state.fields.items()}
            copies = ParticleSet(fields["position"], fields["velocity"], fields["mass"], fields["density"],
                                 fixed=np.ones(rows.size, bool))
            copies.fields = fields
            first = state.next_id
            state.append(copies)
            img = {"id": np.concatenate([img["id"], first + np.arange(rows.size)]),
                   "key": np.concatenate([img["key"], keys[new]])}
        self._images = img
        angle = (img["key"] % n) * sector
        state.images = Images(np.searchsorted(state.ids, img["id"]), np.searchsorted(state.ids, img["key"] // n),
                              np.cos(angle), np.sin(angle))
        state.sync_images(list(state.fields))

    @staticmethod
    def _complete_fields(new: ParticleSet, state: ParticleSet) -> None:
        """Give the new particles every field the running state has (zeros if unknown)."""
        n = len(new)
        for name, arr in state.fields.items():
            if name not in new.fields:
                new.fields[name] = np.zeros((n,) + arr.shape[1:], arr.dtype)
        for name in list(new.fields):
            if name not in state.fields:
                del new.fields[name]

    def _rebuild_rings(self, state, t):
        """Recover the buffer rings (and approximately the counters) from a resumed state."""
        inflow = self.inflow
        if self.params.sectors > 1:
            raise ValueError("a run with sectors > 1 cannot be resumed (the saved state does not tell its "
                             "images from the buffer); run it again from the start")
        x_all = state.fields["position"]
        r_all = np.hypot(x_all[:, 0], x_all[:, 1])
        inner = np.nonzero(state.fixed & (r_all < self.params.r_absorb))[0]
        if inner.size:  # sink ghosts: continue inward from where they are
            v = state.fields["velocity"][inner]
            self._add_ghosts(state, np.isin(np.arange(len(state)), inner), r_all)
            self._ghosts["v_in"][-inner.size:] = np.maximum(-np.sum(x_all[inner] * v, axis=1) / r_all[inner], 1e-3)
        self._t_prev = t
        fixed = np.nonzero(state.fixed & (r_all >= self.params.r_absorb))[0]
        x = x_all[fixed]
        j = np.rint((inflow.trajectory.tau_at(np.hypot(x[:, 0], x[:, 1])) + t) / inflow.period).astype(int)
        ids = state.ids[fixed]
        self._rings = sorted((int(jj), int(ids[j == jj].min())) for jj in np.unique(j))
        self._next_ring = max(jj for jj, _ in self._rings) + 1
        n_fluid = int(np.sum(~state.fixed))
        self.counters["n_injected"] = state.next_id - fixed.size  # every non-buffer id became fluid once
        self.counters["n_absorbed"] = self.counters["n_injected"] - n_fluid  # outflow is not told apart
        m = inflow.particle_mass
        self.masses.update(injected_mass=self.counters["n_injected"] * m,
                           absorbed_mass=self.counters["n_absorbed"] * m)

    # ---------------------------------------------------------------- diagnostics
    def bin_edges(self) -> np.ndarray:
        prm = self.params
        return np.geomspace(prm.r_absorb, prm.r_inject, prm.n_bins + 1)

    def snapshot_variables(self, state, t):
        f = state.fields
        gamma = self.gamma
        x, v, m = f["position"], f["velocity"], f["mass"]
        r = np.sqrt(np.einsum("ij,ij->i", x, x))
        v_in = -np.einsum("ij,ij->i", x, v) / np.maximum(r, 1e-300)
        c = np.sqrt(gamma * np.maximum(f["pressure"], 0.0) / f["density"])
        mach = v_in / np.where(c > 0, c, np.nan)
        lam = x[:, 0] * v[:, 1] - x[:, 1] * v[:, 0]
        bern = 0.5 * np.einsum("ij,ij->i", v, v) + c * c / (gamma - 1.0) + potential(r)
        fluid = ~state.fixed
        kind = np.where(fluid, 0.0, 1.0)
        kind[np.isin(state.ids, self._ghosts["id"])] = 2.0
        kind[np.isin(state.ids, self._images["id"])] = 3.0
        disc = float(self.params.sectors)  # masses and fluxes of the sector -> the full disc
        edges = self.bin_edges()
        nb = edges.size - 1
        k = np.searchsorted(edges, r, side="right") - 1
        inside = fluid & (k >= 0) & (k < nb)
        kk = k[inside]
        count = np.bincount(kk, minlength=nb).astype(float)
        mass = disc * np.bincount(kk, weights=m[inside], minlength=nb)

        def mean(values):
            with np.errstate(invalid="ignore", divide="ignore"):
                return np.bincount(kk, weights=values[inside], minlength=nb) / np.where(count > 0, count, np.nan)

        centres = np.sqrt(edges[1:] * edges[:-1])
        mach_p = mean(mach)
        sigma_p = np.where(count > 0, mass / (np.pi * (edges[1:] ** 2 - edges[:-1] ** 2)), np.nan)
        flux_p = np.where(count > 0, disc * np.bincount(kk, weights=(m * v_in)[inside], minlength=nb)
                          / np.diff(edges), np.nan)
        enclosed = np.concatenate([[0.0], np.cumsum(mass)])
        r_shock = measure_shock_radius(centres, mach_p, self.inflow.solution.inner_sonic)
        r_steep = steepest_jump_radius(centres, mach_p)
        n_fluid = int(fluid.sum())
        modes = self.azimuthal_modes(x[fluid], m[fluid], r[fluid])
        n_removed = self.counters["n_absorbed"] + self.counters["n_outflow"] + self.counters["n_split"]
        one, length = {"units": "1"}, {"units": "code length"}
        mass_u = {"units": "code mass"}
        scalar = lambda value, attrs, long: ((), np.float64(value), {**attrs, "long_name": long})  # noqa: E731
        out = {
            "particle_kind": (("particle",), kind, {"units": "1", "long_name": "0 fluid, 1 fixed inflow "
                              "(buffer) particle outside r_b, 2 sink ghost inside r_absorb, 3 rotated "
                              "image at a sector edge"}),
            "radial_mach": (("particle",), mach, {"units": "1", "long_name": "radial Mach number v_in / a"}),
            "specific_angular_momentum": (("particle",), lam, {"units": "code length code velocity",
                                                              "long_name": "specific angular momentum x v_y - y v_x"}),
            "mach_profile": (("radius",), mach_p, {"units": "1", "long_name": "azimuthal mean of the radial "
                                                   "Mach number v_in / a (fluid particles per bin)"}),
            "angular_momentum_profile": (("radius",), mean(lam), {
                "units": "code length code velocity", "long_name": "azimuthal mean specific angular momentum"}),
            "surface_density_profile": (("radius",), sigma_p, {
                "units": "code mass / code length^2", "long_name": "surface density: bin mass / bin area"}),
            "mass_flux_profile": (("radius",), flux_p, {
                "units": "code mass / code time", "long_name": "inward mass flux 2 pi r <Sigma v_in> = "
                "sum m v_in / bin width"}),
            "bernoulli_profile": (("radius",), mean(bern), {
                "units": "code velocity^2", "long_name": "azimuthal mean Bernoulli v^2/2 + a^2/(gamma-1) + phi"}),
            "bin_count": (("radius",), count, {"units": "1", "long_name": "fluid particles per radial bin"}),
            "enclosed_mass": (("radius_edge",), enclosed, {
                "units": "code mass", "long_name": "fluid mass between r_absorb and the bin edge"}),
            "shock_radius": scalar(r_shock, length, "measured shock radius: outermost inward crossing of "
                                   "M = 1 in mach_profile"),
            "shock_radius_steepest": scalar(r_steep, length, "measured shock radius: largest rise of "
                                            "mach_profile between adjacent bins"),
            "n_fluid": scalar(n_fluid, one, "fluid (non-buffer) particles in the domain"),
            "n_buffer": scalar(int(np.sum(kind == 1)), one, "fixed inflow particles outside r_b"),
            "n_ghost": scalar(int(np.sum(kind == 2)), one, "sink ghosts inside r_absorb"),
            "n_injected": scalar(self.counters["n_injected"], one, "particles that became fluid so far "
                                 "(initial fill and children of splits included)"),
            "n_absorbed": scalar(self.counters["n_absorbed"], one, "particles removed inside r_absorb so far"),
            "n_outflow": scalar(self.counters["n_outflow"], one, "particles removed beyond the buffer so far"),
            "n_split": scalar(self.counters["n_split"], one, "particles split in two so far"),
            "n_removed": scalar(n_removed, one, "particles removed so far (absorbed + outflow + split)"),
            "fluid_mass": scalar(disc * float(m[fluid].sum()), mass_u, "fluid mass in the domain"),
            "azimuthal_mode_amplitude": (("azimuthal_mode",), modes, {
                "units": "1", "long_name": "|sum m exp(i k theta)| / sum m over the fluid between the "
                "analytic inner sonic point and shock (0: axisymmetric)"}),
        }
        for name, long in (("injected_mass", "mass that became fluid so far"),
                           ("absorbed_mass", "mass removed inside r_absorb so far"),
                           ("outflow_mass", "mass removed beyond the buffer so far")):
            out[name] = scalar(disc * self.masses[name], mass_u, long)
        return out

    def azimuthal_modes(self, x, m, r) -> np.ndarray:
        """A_k = |sum m_j exp(i k theta_j)| / sum m_j, k = 1..4 (times ``sectors``), over the
        particles between the analytic inner sonic point and shock radius (r_absorb..r_b
        without a shock): 0 for an axisymmetric post-shock flow, of order 1/sqrt(N) for a
        random one; NaN for multiples of n_azimuth, which the N-fold lattice has anyway."""
        sol, prm = self.inflow.solution, self.params
        lo, hi = (sol.inner_sonic, sol.shock_radius) if sol.has_shock else (prm.r_absorb, prm.r_inject)
        zone = (r > lo) & (r < hi)
        theta = np.arctan2(x[zone, 1], x[zone, 0])
        total = m[zone].sum()
        if total == 0.0:
            return np.full(AZIMUTHAL_MODES.size, np.nan)
        k = prm.sectors * AZIMUTHAL_MODES
        amplitude = np.abs(np.exp(1j * k[:, None] * theta[None, :]) @ m[zone]) / total
        return np.where(k % prm.n_azimuth == 0, np.nan, amplitude)  # harmonics of the lattice itself

    def static_variables(self):
        if self._static is None:
            self._static = self._analytic_variables()
        return self._static

    def _analytic_variables(self):
        prm, inflow = self.params, self.inflow
        sol = inflow.solution
        edges = self.bin_edges()
        rr = np.geomspace(prm.r_absorb, prm.r_inject, 600)
        if sol.has_shock:  # sample both sides of the jump exactly
            rr = np.sort(np.concatenate([rr, [sol.shock_radius * (1 - 1e-9), sol.shock_radius * (1 + 1e-9)]]))
        prof = sol.profile(rr)
        lam = np.full(rr.size, prm.angular_momentum)
        bern = 0.5 * (prof.radial_velocity**2 + prof.v_phi**2) + prof.sound_speed**2 / (prm.gamma - 1) + potential(rr)
        length = {"units": "code length"}
        scalar = lambda value, attrs, long: ((), np.float64(value), {**attrs, "long_name": long})  # noqa: E731
        return {
            "radius": (("radius",), np.sqrt(edges[1:] * edges[:-1]), {**length, "long_name": "radial bin centre (geometric)"}),
            "radius_edge": (("radius_edge",), edges, {**length, "long_name": "radial bin edge"}),
            "analytic_radius": (("analytic_radius",), rr, {**length, "long_name": "radius of the analytic curves"}),
            "analytic_mach": (("analytic_radius",), prof.mach, {"units": "1", "long_name": "analytic radial Mach number"}),
            "analytic_angular_momentum": (("analytic_radius",), lam, {
                "units": "code length code velocity", "long_name": "analytic specific angular momentum"}),
            "analytic_surface_density": (("analytic_radius",), prof.density, {
                "units": "code mass / code length^2", "long_name": "analytic surface density"}),
            "analytic_mass_flux": (("analytic_radius",), prof.mass_flux, {
                "units": "code mass / code time", "long_name": "analytic inward mass flux 2 pi r Sigma v"}),
            "analytic_bernoulli": (("analytic_radius",), bern, {
                "units": "code velocity^2", "long_name": "analytic Bernoulli constant"}),
            "analytic_shock_radius": scalar(sol.shock_radius, length, "analytic standing-shock radius (outer, stable)"),
            "analytic_inner_shock_radius": scalar(sol.inner_shock_radius, length, "analytic inner (unstable) shock radius"),
            "inner_sonic_radius": scalar(sol.inner_sonic, length, "analytic inner sonic point"),
            "outer_sonic_radius": scalar(sol.outer_sonic, length, "analytic outer sonic point"),
            "injection_mass_rate": scalar(inflow.particle_mass * inflow.n / inflow.period,
                                          {"units": "code mass / code time"}, "injected mass rate N m / T"),
            "analytic_mass_accretion_rate": scalar(sol.mass_accretion_rate, {"units": "code mass / code time"},
                                                   "analytic accretion rate 2 pi r Sigma v"),
            "ring_period": scalar(inflow.period, {"units": "code time"}, "time between injected rings T"),
            "particle_mass": scalar(inflow.particle_mass, {"units": "code mass"},
                                    "mass of an injected particle (a split halves it)"),
            "azimuthal_mode": (("azimuthal_mode",), prm.sectors * AZIMUTHAL_MODES, {"units": "1",
                               "long_name": "azimuthal wavenumber k of azimuthal_mode_amplitude"}),
            "split_radius": (("split_generation",), self.split_radii, {
                **length, "long_name": "particles of generation g (mass m / 2^g) split inside split_radius[g]"}),
        }


# ---------------------------------------------------------------------- measurements
def wrap_azimuth(theta, period):
    """theta into [-SEAM, period - SEAM)."""
    return np.mod(theta + SEAM, period) - SEAM


def sector_azimuth(x) -> np.ndarray:
    """Azimuth of the positions x in [-SEAM, 2 pi - SEAM)."""
    return wrap_azimuth(np.arctan2(x[:, 1], x[:, 0]), 2.0 * math.pi)


def measure_shock_radius(centres, mach, r_min: float = 0.0) -> float:
    """Outermost radius where the radial Mach number drops through 1 going inward
    (supersonic outside, subsonic inside), linear in r between the two bins; empty
    (NaN) bins are skipped, and so are crossings whose subsonic bin lies inside
    ``r_min`` (the inner sonic point: a post-shock region must reach out from it).
    NaN if the profile never crosses."""
    ok = np.isfinite(mach)
    rc, mc = np.asarray(centres)[ok], np.asarray(mach)[ok]
    for i in range(rc.size - 1, 0, -1):
        if rc[i - 1] <= r_min:
            break
        if mc[i] >= 1.0 > mc[i - 1]:
            return float(rc[i - 1] + (1.0 - mc[i - 1]) * (rc[i] - rc[i - 1]) / (mc[i] - mc[i - 1]))
    return math.nan


def steepest_jump_radius(centres, mach) -> float:
    """Midpoint of the adjacent (non-empty) bin pair with the largest outward rise of M."""
    ok = np.isfinite(mach)
    rc, mc = np.asarray(centres)[ok], np.asarray(mach)[ok]
    if rc.size < 2:
        return math.nan
    i = int(np.argmax(np.diff(mc)))
    return float(0.5 * (rc[i] + rc[i + 1])) if mc[i + 1] > mc[i] else math.nan


def axisymmetric_until(ds, threshold: float = ASYMMETRY_ONSET) -> float:
    """Time of the first snapshot whose post-shock azimuthal mode amplitude (largest k)
    exceeds ``threshold``: where the flow stops being the axisymmetric analytic one
    (NaN if it never does, or without the diagnostic)."""
    if "azimuthal_mode_amplitude" not in ds:
        return math.nan
    amplitude = ds["azimuthal_mode_amplitude"].values
    largest = np.max(np.where(np.isnan(amplitude), -np.inf, amplitude), axis=1)
    above = np.nonzero(largest > threshold)[0]
    return float(ds["time"].values[above[0]]) if above.size else math.nan


def summary(ds, fraction: float = 1.0 / 3.0, until: float | None = None) -> dict[str, float]:
    """The acceptance numbers of issue 7 from a black-hole run's Dataset.

    Over the snapshots in the last ``fraction`` of the run (the "steady state"), or of
    its part up to time ``until`` (e.g. :func:`axisymmetric_until`):
    shock radius mean, standard deviation, min and max and its relative error
    against the analytic radius; the time-averaged post-shock angular momentum
    (bins with r_absorb < r < 0.9 r_s,measured) as the largest and the mean
    relative deviation from the injected lambda; the mass flux through every bin
    edge from mass conservation, F(r) = d(M_enclosed(r) + M_absorbed)/dt (least-squares
    slope over the window's snapshots, which averages out the passage of discrete
    rings), its largest relative deviation from the injected rate and its spread
    (max - min) / mean, and the binned 2 pi r <Sigma v> (time averaged) in the
    post-shock region likewise; the fluid mass drift over the interval;
    the bookkeeping residual max |n_injected - n_removed - n_fluid| over all
    snapshots; the largest post-shock azimuthal mode amplitude in the window and the
    run's ``axisymmetric_until``.
    """
    t = ds["time"].values
    end = t[-1] if until is None else until
    last = (t >= end - fraction * (end - t[0])) & (t <= end)
    if last.sum() < 2:
        raise ValueError("need at least two snapshots in the averaging window")
    lam0 = float(np.nanmean(ds["analytic_angular_momentum"].values))
    r_exact = float(ds["analytic_shock_radius"])
    r_sonic = float(ds["inner_sonic_radius"])
    rs = np.array([measure_shock_radius(ds["radius"].values, m, r_sonic)
                   for m in ds["mach_profile"].values[last]])
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return _summary(ds, t, last, lam0, r_exact, rs)


def _summary(ds, t, last, lam0, r_exact, rs) -> dict[str, float]:
    out = {"window_start": float(t[last][0]), "window_end": float(t[last][-1]), "window_snapshots": int(last.sum()),
           "analytic_shock_radius": r_exact,
           "shock_radius_mean": float(np.nanmean(rs)), "shock_radius_std": float(np.nanstd(rs)),
           "shock_radius_min": float(np.nanmin(rs)) if np.isfinite(rs).any() else math.nan,
           "shock_radius_max": float(np.nanmax(rs)) if np.isfinite(rs).any() else math.nan,
           "shock_detected_fraction": float(np.isfinite(rs).mean())}
    out["shock_radius_error"] = out["shock_radius_mean"] / r_exact - 1.0
    steep = ds["shock_radius_steepest"].values[last]
    out["shock_radius_steepest_mean"] = float(np.nanmean(steep))
    # angular momentum in the post-shock region
    rc = ds["radius"].values
    r_in = float(ds["radius_edge"].values[0])
    r_cut = 0.9 * (out["shock_radius_mean"] if np.isfinite(out["shock_radius_mean"]) else r_exact)
    post = (rc > r_in) & (rc < r_cut)
    lam_t = ds["angular_momentum_profile"].values[last][:, post]
    lam_mean = np.nanmean(lam_t, axis=0)
    dev = np.abs(lam_mean / lam0 - 1.0)
    out["lambda_injected"] = lam0
    out["lambda_post_max_deviation"] = float(np.nanmax(dev)) if np.isfinite(dev).any() else math.nan
    out["lambda_post_mean_deviation"] = float(np.nanmean(dev)) if np.isfinite(dev).any() else math.nan
    snap_dev = np.abs(lam_t / lam0 - 1.0)
    out["lambda_post_snapshot_max_deviation"] = (float(np.nanmax(snap_dev)) if np.isfinite(snap_dev).any()
                                                 else math.nan)
    # mass flux from mass conservation over the window, at every bin edge: the slope of
    # M_enclosed(r, t) + M_absorbed(t) in t (least squares over the window's snapshots)
    i0, i1 = np.nonzero(last)[0][[0, -1]]
    tw = t[last] - t[last].mean()
    held = ds["enclosed_mass"].values[last] + ds["absorbed_mass"].values[last][:, None]
    flux = tw @ (held - held.mean(axis=0)) / (tw @ tw)
    rate = float(ds["injection_mass_rate"])
    edges = ds["radius_edge"].values
    inner = edges < edges[-1] * (1 - 1e-9)  # the last edge is r_b itself
    out["injection_mass_rate"] = rate
    out["mass_flux_max_deviation"] = float(np.max(np.abs(flux[inner] / rate - 1.0)))
    out["mass_flux_spread"] = float((flux[inner].max() - flux[inner].min()) / flux[inner].mean())
    out["absorbed_rate"] = float(flux[0])
    with np.errstate(all="ignore"):
        binned = np.abs(np.nanmean(ds["mass_flux_profile"].values[last][:, post], axis=0) / rate - 1.0)
    out["binned_mass_flux_post_max_deviation"] = float(np.nanmax(binned)) if np.isfinite(binned).any() else math.nan
    fm = ds["fluid_mass"].values
    out["fluid_mass_drift"] = float((fm[i1] - fm[i0]) / fm[i1])
    out["fluid_mass_final"] = float(fm[-1])
    resid = ds["n_injected"].values - ds["n_removed"].values - ds["n_fluid"].values
    out["bookkeeping_residual"] = float(np.max(np.abs(resid)))
    out["particles_final"] = int(ds["n_fluid"].values[-1])
    if "azimuthal_mode_amplitude" in ds:
        out["asymmetry_max"] = float(np.nanmax(ds["azimuthal_mode_amplitude"].values[last]))
    out["axisymmetric_until"] = axisymmetric_until(ds)
    return out


@hookimpl
def gsph_register(registry):
    registry.add_problem(BlackHole)
