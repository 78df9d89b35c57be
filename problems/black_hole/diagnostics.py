r"""Diagnostics of the black-hole problem: the radial profiles, counters and analytic curves it outputs.

Per snapshot (``snapshot_variables``), on ``n_bins`` geometric radial bins between
r_absorb and r_b, azimuthally averaged over the fluid particles of each bin:
``mach_profile`` (mean radial Mach number v_in / a), ``angular_momentum_profile``
(mean x v_y - y v_x), ``surface_density_profile`` (bin mass / bin area),
``mass_flux_profile`` (sum m v_in / bin width = 2 pi r <Sigma v_in>),
``bernoulli_profile`` (mean v^2/2 + a^2/(gamma-1) + phi), ``bin_count``,
``enclosed_mass`` (fluid mass inside each bin edge); the measured shock radius
``shock_radius`` (outermost inward crossing of M = 1, linear between bin centres)
and ``shock_radius_steepest`` (largest rise of M between adjacent bins); the
bookkeeping counters ``n_injected`` (every particle that became fluid, the
initial fill included), ``n_absorbed``, ``n_outflow``, ``n_split``, ``n_removed``,
``n_fluid``, ``n_buffer``, ``n_ghost`` and the masses ``fluid_mass``,
``injected_mass``, ``absorbed_mass``, ``outflow_mass``; ``azimuthal_mode_amplitude``
(A_k, k = 1-4, of the post-shock mass: 0 while the flow is axisymmetric); per particle
``particle_kind`` (0 fluid, 1 buffer, 2 ghost, 3 sector image), ``radial_mach`` and
``specific_angular_momentum``. Masses and fluxes are the full disc's in a sector run.
``static_variables`` stores the analytic curves (``analytic_*`` on ``analytic_radius``)
and the analytic scalars.
"""

from __future__ import annotations

import numpy as np

from problems.black_hole.analytic import potential
from problems.black_hole.measurement import measure_shock_radius, steepest_jump_radius

#: azimuthal wavenumbers of the post-shock asymmetry diagnostic
AZIMUTHAL_MODES = np.arange(1, 5)


class BlackHoleDiagnostics:
    """The output variables of :class:`problems.black_hole.problem.BlackHole` (a mixin: it reads
    the problem's ``params``, ``inflow``, ``counters``, ``masses``, ``sink``,
    ``sector_images`` and ``split_radii``)."""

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
        kind[np.isin(state.ids, self.sink.ids)] = 2.0
        kind[np.isin(state.ids, self.sector_images.ids)] = 3.0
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
            "radius": (("radius",), np.sqrt(edges[1:] * edges[:-1]), {
                **length, "long_name": "radial bin centre (geometric)"}),
            "radius_edge": (("radius_edge",), edges, {**length, "long_name": "radial bin edge"}),
            "analytic_radius": (("analytic_radius",), rr, {**length, "long_name": "radius of the analytic curves"}),
            "analytic_mach": (("analytic_radius",), prof.mach, {
                "units": "1", "long_name": "analytic radial Mach number"}),
            "analytic_angular_momentum": (("analytic_radius",), lam, {
                "units": "code length code velocity", "long_name": "analytic specific angular momentum"}),
            "analytic_surface_density": (("analytic_radius",), prof.density, {
                "units": "code mass / code length^2", "long_name": "analytic surface density"}),
            "analytic_mass_flux": (("analytic_radius",), prof.mass_flux, {
                "units": "code mass / code time", "long_name": "analytic inward mass flux 2 pi r Sigma v"}),
            "analytic_bernoulli": (("analytic_radius",), bern, {
                "units": "code velocity^2", "long_name": "analytic Bernoulli constant"}),
            "analytic_shock_radius": scalar(sol.shock_radius, length, "analytic standing-shock radius (outer, stable)"),
            "analytic_inner_shock_radius": scalar(sol.inner_shock_radius, length,
                                                  "analytic inner (unstable) shock radius"),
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
