"""Measurements of a black-hole run: the shock radius of a Mach profile and a run's summary numbers.

:func:`measure_shock_radius` and :func:`steepest_jump_radius` read one azimuthally averaged
Mach profile; :func:`axisymmetric_until` and :func:`summary` read a whole run's Dataset
(the variables of :mod:`problems.black_hole.diagnostics`).
"""

from __future__ import annotations

import math
import warnings

import numpy as np

#: post-shock azimuthal mode amplitude above which the flow no longer counts as axisymmetric
ASYMMETRY_ONSET = 0.02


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
    """The acceptance numbers (shock radius, angular momentum, mass flux) of a black-hole run's Dataset.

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
