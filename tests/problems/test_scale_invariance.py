"""Scale invariance: the Euler equations have no intrinsic scale, and neither may a method.

Scaling lengths by L, densities by R and velocities by V (so pressures by R V^2, times
by L/V, masses by R L, specific energies by V^2) must give the same dimensionless
solution. Nothing in a run may carry an absolute scale: the AV term's epsilon h^2 is
relative to h, the exact solver's Newton tolerance is relative to p, the eigen-axis gap
is relative to |grad v| + c/h, the guards compare with 0 and the time step with a
fraction of the first step. The only absolute numbers, the density and pressure floors,
act under policy ``floor`` only; these runs use the default ``stop``.

The scale factors 1e-6 and 1e6 are not powers of two, so the scaled and unscaled runs
differ by round-off from the first step on; the bound 1e-10 (relative to each field's
largest magnitude) says that round-off is all they differ by. Measured
(docs/reports/2026-12-stability.md, Scale invariance): fields within 3e-13, time steps
within 5e-12 (a step clipped onto a snapshot time is the difference of two nearly equal
times).
"""

from __future__ import annotations

import re

import numpy as np
import pytest

import framework

N = 100
PRESETS = {"standard": ((1.0, 0.0, 1.0), (0.125, 0.0, 0.1), (-0.5, 0.5), 0.0, 0.2),
           # Toro's test 2 (u = -2 | +2): velocities enter directly, not only through p (AV-SPH
           # stops at step 131 with negative pressure: the stop must be scale-free as well)
           "toro-2": ((1.0, -2.0, 0.4), (1.0, 2.0, 0.4), (0.0, 1.0), 0.5, 0.15)}
VARIANTS = {"av-sph": ({"name": "av-sph"}, None),
            "gsph-method1-exact": ({"name": "gsph-method1"}, {"name": "exact"}),
            "gsph-method2-hllc": ({"name": "gsph-method2"}, {"name": "hllc"})}
#: (L, R, V): all small, all large, and mixed (pressures from 1e-18 to 1e18)
SCALES = [(1e-6, 1e-6, 1e-6), (1e6, 1e6, 1e6), (1e6, 1e-6, 1e-6), (1e-6, 1e6, 1e6)]
TOL = 1e-10
MESSAGE = re.compile(r"numerical instability at step (?P<step>\d+), t = \S+: particle (?P<particle>-?\d+) "
                     r"has (?P<field>\w+) = ")
#: output variable -> its dimension as powers of (L, R, V)
DIMENSIONS = {"position": (1, 0, 0), "velocity": (0, 0, 1), "density": (0, 1, 0), "pressure": (0, 1, 2),
              "internal_energy": (0, 0, 2), "specific_total_energy": (0, 0, 2), "smoothing_length": (1, 0, 0),
              "mass": (1, 1, 0), "time": (1, 0, -1), "dt": (1, 0, -1), "step_time": (1, 0, -1),
              "total_mass": (1, 1, 0), "total_energy": (1, 1, 2), "total_momentum": (1, 1, 1)}


def config(preset: str, variant: str, scale=(1.0, 1.0, 1.0), integrator="euler") -> dict:
    (rho_l, u_l, p_l), (rho_r, u_r, p_r), (a, b), x0, t_end = PRESETS[preset]
    L, R, V = scale
    state = lambda rho, u, p: {"density": rho * R, "velocity": u * V, "pressure": p * R * V * V}  # noqa: E731
    method, riemann = VARIANTS[variant]
    cfg = {"problem": {"name": "sod", "preset": preset, "n_particles": N, "left": state(rho_l, u_l, p_l),
                       "right": state(rho_r, u_r, p_r), "domain": [a * L, b * L], "interface": x0 * L,
                       "t_end": t_end * L / V},
           "method": method, "integrator": {"name": integrator}, "run": {"snapshots": 3}}
    if riemann:
        cfg["riemann"] = riemann
    return cfg


_reference: dict = {}


def reference(preset, variant, integrator):
    key = (preset, variant, integrator)
    if key not in _reference:
        _reference[key] = framework.run(config(preset, variant, integrator=integrator), progress=False)
    return _reference[key]


def relative_deviation(scaled, ref, scale, names=tuple(DIMENSIONS)) -> dict[str, float]:
    """max |scaled / unit - ref| / (magnitude of ref) per variable: its largest value, and
    for the total momentum (zero up to round-off in symmetric problems) sum m |v|_max."""
    out = {}
    for name in names:
        powers = DIMENSIONS[name]
        unit = float(np.prod([s**k for s, k in zip(scale, powers)]))
        a, b = scaled[name].values / unit, ref[name].values
        norm = np.max(np.abs(b))
        if name == "total_momentum":
            norm = float(ref["total_mass"].values[0] * np.max(np.abs(ref["velocity"].values)))
        out[name] = float(np.max(np.abs(a - b)) / norm)
    return out


CASES = ([("standard", v, s, "euler") for v in VARIANTS for s in SCALES]
         + [("toro-2", v, s, "euler") for v in VARIANTS for s in SCALES[:2]]
         + [("standard", "gsph-method2-hllc", s, "predictor-corrector") for s in SCALES[:2]])


@pytest.mark.parametrize("preset,variant,scale,integrator", CASES,
                         ids=[f"{p}-{v}-L{s[0]:g}-R{s[1]:g}-V{s[2]:g}-{i}" for p, v, s, i in CASES])
def test_dimensionless_solution_is_scale_free(preset, variant, scale, integrator):
    ref = reference(preset, variant, integrator)
    scaled = framework.run(config(preset, variant, scale, integrator), progress=False)
    assert scaled.attrs["status"] == ref.attrs["status"], scaled.attrs["message"]
    if ref.attrs["status"] == "failed":  # then the instability is scale-free too
        got, want = (MESSAGE.match(ds.attrs["message"]) for ds in (scaled, ref))
        assert [got[k] for k in ("step", "particle", "field")] == [want[k] for k in ("step", "particle", "field")]
    assert scaled.attrs["steps"] == ref.attrs["steps"] and scaled.sizes == ref.sizes
    dev = relative_deviation(scaled, ref, scale)
    worst = max(dev, key=dev.get)
    assert dev[worst] <= TOL, f"{worst} deviates by {dev[worst]:.3g} (all: {dev})"


def test_deviation_measure_detects_a_broken_scaling():
    """The comparison is not vacuous: a left pressure off by 1e-7 of its scaled value (a
    dimensionless change of 1e-7) shows up far above the bound."""
    scale = (1e-6, 1e-6, 1e-6)
    cfg = config("standard", "av-sph", scale)
    cfg["problem"]["left"]["pressure"] *= 1 + 1e-7
    wrong = framework.run(cfg, progress=False)
    snapshot_fields = ("position", "velocity", "density", "pressure")
    dev = relative_deviation(wrong, reference("standard", "av-sph", "euler"), scale, snapshot_fields)
    assert max(dev.values()) > 1e-9, dev


if __name__ == "__main__":  # print the measured deviations (docs/reports/2026-12-stability.md)
    for preset, variant, scale, integrator in CASES:
        ref = reference(preset, variant, integrator)
        dev = relative_deviation(framework.run(config(preset, variant, scale, integrator), progress=False), ref, scale)
        worst = max(dev, key=dev.get)
        print(f"{preset:9s} {variant:20s} {integrator:20s} L={scale[0]:g} R={scale[1]:g} V={scale[2]:g}: "
              f"max {dev[worst]:.2e} ({worst}); fields {max(dev[k] for k in ('position', 'velocity', 'density', 'pressure')):.2e}")
