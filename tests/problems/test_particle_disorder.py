"""Particle disorder: Sod-2D on a jittered lattice runs for every method, with bounded errors.

Standard Sod (t = 0.2) in the periodic-in-y box of ``sod-2d``, 100 particles per row,
12 rows (24 for AV-SPH, whose quintic spline reaches 3h); every fluid particle displaced by up to 0.3 of the local spacing in x and y
(uniform, seeded). Each method (AV-SPH, GSPH Method 1, Method 2 with Cartesian and with
eigen axes) must complete with finite fields, and its errors are compared with those
of the same method on the undisturbed lattice:

- L1 density against the exact solution at most twice the lattice run's. The jitter
  perturbs each particle's volume by O(jitter) (local density noise of ~13 % for AV-SPH's
  summation density at 0.3), but an L1 norm over 1200 particles averages that noise,
  and the waves' widths (a few h) grow only by a fraction of the spacing; measured ratios
  0.46 (AV-SPH: its lattice run carries a 5 % summation-density bias,
  docs/reports/2026-12-stability.md)
  to 1.6 (Method 1).
- The jittered run's density against the lattice run's profile (interpolated at the
  jittered positions): L1 <= 0.05, i.e. 6 % of the density jump 0.875; measured
  0.007-0.009 (Method 2) to 0.033 (AV-SPH).
- Transverse noise: max |v_y| <= 0.5 max |v_x| (measured 0.06 for Method 2 to 0.24 for
  Method 1, whose pairwise Riemann problems along r_ik feel the disorder directly).

Measured values for jitter 0.1, 0.2, 0.3 and three seeds: docs/reports/2026-12-stability.md,
Particle disorder (regenerate with ``python tests/problems/test_particle_disorder.py``).
"""

from __future__ import annotations

import sys

import numpy as np
import pytest

import framework

N, JITTER = 100, 0.3
#: rows per method: 12, or 24 where the default kernel is the quintic spline (its 3h support
#: needs a box taller than 6h on the thin side)
ROWS = {"av-sph": 24}
METHODS = {"av-sph": {"name": "av-sph"}, "gsph-method1": {"name": "gsph-method1"},
           "gsph-method2": {"name": "gsph-method2", "axes": "cartesian"},
           "gsph-method2-eigen": {"name": "gsph-method2", "axes": "eigen"}}
RATIO_TO_LATTICE, AGAINST_LATTICE, TRANSVERSE = 2.0, 0.05, 0.5


def run(method: str, jitter: float, seed: int = 1):
    cfg = {"problem": {"name": "sod-2d", "preset": "standard", "n_particles": N, "rows": ROWS.get(method, 12),
                       "arrangement": "rows", "jitter": jitter, "seed": seed},
           "method": METHODS[method], "run": {"snapshots": 2}}
    return framework.run(cfg, progress=False)


def final_fluid(ds):
    snap, fluid = ds.isel(time=-1), ds["boundary"].values == 0
    return (snap["position"].values[fluid, 0], snap["density"].values[fluid],
            snap["velocity"].values[fluid])


def against_lattice(jittered, lattice) -> float:
    """Mean |rho - rho_lattice(x)| over the jittered run's fluid particles."""
    x_l, rho_l, _ = final_fluid(lattice)
    order = np.argsort(x_l)
    x, rho, _ = final_fluid(jittered)
    return float(np.mean(np.abs(rho - np.interp(x, x_l[order], rho_l[order]))))


_lattice: dict = {}


def lattice_run(method):
    if method not in _lattice:
        _lattice[method] = run(method, 0.0)
    return _lattice[method]


@pytest.mark.parametrize("method", sorted(METHODS))
def test_jittered_lattice_runs_with_bounded_errors(method):
    lattice, jittered = lattice_run(method), run(method, JITTER)
    for ds in (lattice, jittered):
        assert ds.attrs["status"] == "completed", ds.attrs["message"]
        for name in ("position", "velocity", "density", "pressure", "internal_energy"):
            assert np.all(np.isfinite(ds[name].values)), name
    x0 = lattice.isel(time=0)["position"].values
    assert not np.array_equal(x0, jittered.isel(time=0)["position"].values)  # the jitter is applied
    e_lat, e_jit = lattice.attrs["L1_density"], jittered.attrs["L1_density"]
    assert e_jit <= RATIO_TO_LATTICE * e_lat, (e_jit, e_lat)
    assert against_lattice(jittered, lattice) <= AGAINST_LATTICE
    _, _, v = final_fluid(jittered)
    assert np.max(np.abs(v[:, 1])) <= TRANSVERSE * np.max(np.abs(v[:, 0]))
    # the lattice run stays planar (its rows are mirror images; measured v_y <= 3.4e-7 v_x,
    # round-off and its growth): the jittered run's v_y is the disorder's
    _, _, v_lat = final_fluid(lattice)
    assert np.max(np.abs(v_lat[:, 1])) < 1e-5 * np.max(np.abs(v_lat[:, 0]))


def test_zero_jitter_is_the_lattice():
    a = framework.RunConfig.load({"problem": {"name": "sod-2d", "jitter": 0.0, "seed": 5}}).instantiate("problem")
    b = framework.RunConfig.load({"problem": {"name": "sod-2d"}}).instantiate("problem")
    np.testing.assert_array_equal(a.initial_particles().position, b.initial_particles().position)


if __name__ == "__main__":  # the measurements quoted in docs/reports/2026-12-stability.md
    print("| method | jitter | seed | steps | L1 rho vs exact | ratio to lattice | L1 rho vs lattice | "
          "L1 v vs exact | max abs v_y / max abs v_x |")
    print("|" + " --- |" * 9)
    for method in (sys.argv[1:] or METHODS):
        lat = lattice_run(method)
        _, _, v = final_fluid(lat)
        print(f"| {method} | 0 | - | {lat.attrs['steps']} | {lat.attrs['L1_density']:.4f} | 1 | 0 | "
              f"{lat.attrs['L1_velocity']:.4f} | {np.max(np.abs(v[:, 1])) / np.max(np.abs(v[:, 0])):.2g} |")
        for jitter in (0.1, 0.2, 0.3):
            for seed in ((1, 2, 3) if jitter == 0.3 else (1,)):
                ds = run(method, jitter, seed)
                _, _, v = final_fluid(ds)
                print(f"| {method} | {jitter} | {seed} | {ds.attrs['steps']} | {ds.attrs['L1_density']:.4f} | "
                      f"{ds.attrs['L1_density'] / lat.attrs['L1_density']:.2f} | {against_lattice(ds, lat):.4f} | "
                      f"{ds.attrs['L1_velocity']:.4f} | {np.max(np.abs(v[:, 1])) / np.max(np.abs(v[:, 0])):.2f} |",
                      flush=True)
