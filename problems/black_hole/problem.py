r"""The black-hole problem plugin: parameters, presets, initial particles, gravity, per-step boundaries.

Black-hole accretion with a standing shock, the paper's 2D test (its Figs. 5-6). Inviscid
gas of constant specific angular momentum lambda falls in the disc plane onto a black hole
described by the Paczynski-Wiita potential (units r_g = 2GM/c^2 = 1, c = 1); its analytic
solution (:mod:`problems.black_hole.analytic`) has a standing shock at r_s = 14.68 for the
defaults gamma = 4/3, lambda = 1.9, E = 0.003. The 2D SPH density is the surface density
Sigma and the pressure a 2D pressure, which are exactly the variables of the analytic
"flat" (constant-thickness) flow.

Gravity (a source term only this problem declares)
    g = -grad phi = -r_hat / (2 (r - 1)^2),   phi = -1 / (2 (r - 1))  [A1],
    added to dv/dt, and g . v to dU/dt (U the specific total energy).

Outer boundary (buffer rings): particles enter in rings on the analytic inflow
(:mod:`problems.black_hole.inflow`). An injected ring alone would feel pressure from the
inside only and expand outward, and particles near r_b would miss half their kernel. So
the rings that are about to enter are already present outside r_b as ``buffer_rings``
*fixed* particles (``ParticleSet.fixed``: the method leaves their state alone). After every
step each buffer particle is put exactly on its analytic trajectory with the analytic state
there; a ring turns into fluid (fixed = False) once it crosses r_b, and a new ring is
created at the outer end of the buffer at the same moment. Fluid particles therefore always
see a full kernel of exact inflow outside r_b, and the inflow keeps its analytic mass rate
whatever happens inside. Fluid particles that leave through the buffer (r > r_b + the
buffer width) are removed as outflow.

Inner boundary: the sink at ``r_absorb`` and its ghost layer, or a reflecting wall before
``absorb_from`` (:mod:`problems.black_hole.sink`). Post-shock particles split radially in
two where the analytic ring lattice is ``split_aspect`` times longer radially than
azimuthally. One sector (``sectors`` = n > 1) simulates 0 <= theta < 2 pi / n with
rotational-periodic images (:mod:`problems.black_hole.sector`). Ids are stable
(``ParticleSet.append`` hands out fresh ones), so the output shows arrivals and removals as
NaN where a particle is absent.

Initial state (``initial``): ``"pre-shock"`` fills r_absorb < r <= r_b with the
supersonic analytic inflow (the shock-free branch, itself a steady solution),
``"shocked"`` with the analytic shocked solution (rings placed along its
trajectories, so the lattice carries its mass flux), ``"empty"`` starts with one
injected ring and the buffer only.

Presets: ``fast`` (test suite: 64 particles per ring, ~1300 fluid particles, from
the pre-shock state to t = 500) and ``paper`` (benchmark: 128 per ring, ~5000-6000
fluid particles, from the analytic shocked state to t = 1500). The output variables
are listed in :mod:`problems.black_hole.diagnostics`.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from framework.components import Params, Problem
from framework.particles import ParticleSet
from problems.black_hole.diagnostics import BlackHoleDiagnostics
from problems.black_hole.inflow import Inflow
from problems.black_hole.sector import SectorImages
from problems.black_hole.sink import SinkGhosts, reflect

#: preset -> defaults of the fields left unset
PRESETS = {
    "fast": {"n_azimuth": 64, "t_end": 500.0, "n_bins": 48, "absorb_from": 0.0, "initial": "pre-shock",
             "split_aspect": 0.0},
    "paper": {"n_azimuth": 128, "t_end": 1500.0, "n_bins": 64, "absorb_from": 0.0, "initial": "shocked",
              "split_aspect": 1.5},
}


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



class BlackHole(BlackHoleDiagnostics, Problem):
    name = "black-hole"
    description = ("2D accretion onto a black hole (Paczynski-Wiita) with a standing shock; "
                   "injection at r_b, absorption inside the inner sonic point (Molteni & Bilello Figs. 5-6; "
                   "Molteni, Toth & Kuznetsov 1999)")
    dimension = 2
    Params = BlackHoleParams
    #: the buffer rings and the sector images (IMAGE_REACH) are sized for a 2 h support
    max_kernel_support = 2.0
    default_kernel = "cubic-spline"
    #: measured at t = 200-300 from the shocked state (gsph-pairwise, N = 64): the kernel gradient
    #: holds the shock at +2.0 %, the linearly exact one at +5.3 % (docs/discretisation.md)
    method_defaults = {"gradient": "kernel"}
    output_variables = ("particle_kind", "radial_mach", "specific_angular_momentum", "mach_profile",
                        "angular_momentum_profile", "surface_density_profile", "mass_flux_profile",
                        "bernoulli_profile", "bin_count", "enclosed_mass", "shock_radius",
                        "shock_radius_steepest", "n_injected", "n_absorbed", "n_outflow", "n_split", "n_removed",
                        "n_fluid", "n_buffer", "n_ghost", "fluid_mass", "injected_mass", "absorbed_mass",
                        "outflow_mass", "azimuthal_mode_amplitude")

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
        prm = self.params
        self.sector_images = SectorImages(prm.sectors)
        self.sink = SinkGhosts(prm.r_absorb, prm.sink_layer, self.sector_images.angle)
        self._t_prev = 0.0

    @property
    def inflow(self) -> Inflow:
        if self._inflow is None:
            self._inflow = Inflow(self.params)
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
        self.sector_images.update(state)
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
        if self.sink.ids.size:
            self.sink.move(state, t - self._t_prev)
        self._t_prev = t
        self.sector_images.wrap(state)
        x = state.fields["position"]
        r = np.sqrt(np.einsum("ij,ij->i", x, x))
        fluid = ~state.fixed
        absorbed = fluid & (r < prm.r_absorb)
        if t < prm.absorb_from and absorbed.any():
            reflect(state, absorbed, r, prm.r_absorb)
            absorbed[:] = False
        outflow = fluid & (r > inflow.r_out)
        if absorbed.any() or outflow.any():
            m = state.fields["mass"]
            self.counters["n_absorbed"] += int(absorbed.sum())
            self.counters["n_outflow"] += int(outflow.sum())
            self.masses["absorbed_mass"] += float(m[absorbed].sum())
            self.masses["outflow_mass"] += float(m[outflow].sum())
            if prm.sink_layer > 0:
                self.sink.add(state, absorbed, r)
                absorbed[:] = False
            state.keep(~(absorbed | outflow))
        if prm.split_aspect > 0:
            self._split(state)
        # 2. buffer rings on their analytic trajectories; 3. those past r_b become fluid
        self._place_buffer(state, t)
        crossed = [(j, i0) for j, i0 in self._rings if j * inflow.period - t <= 0.0]
        if crossed:
            ids = state.ids
            for _j, i0 in crossed:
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
        self.sector_images.update(state)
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
            self.sink.add(state, np.isin(np.arange(len(state)), inner), r_all)
            self.sink.table["v_in"][-inner.size:] = np.maximum(-np.sum(x_all[inner] * v, axis=1) / r_all[inner], 1e-3)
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
