"""sod-2d at the defaults converges like the 1D tube: gsph-pairwise (quintic spline, linearly
exact gradient in 2D) on the standard preset, isotropic lattice, HLLC, t = 0.2, at N = 200, 400
and 800 along x (docs/discretisation.md). A reproduction: about 10 min of CPU."""

import numpy as np
import pytest

import framework


def l1_density(problem: str, n: int, extra: dict) -> tuple[float, float]:
    """(L1(rho) at t = 0.2 over the fluid in [-0.5, 0.5], max |rho - 1| of the undisturbed
    left state x in [-0.45, -0.25] at t = 0.15)."""
    ds = framework.run({"problem": {"name": problem, "preset": "standard", "n_particles": n, **extra},
                        "method": {"name": "gsph-pairwise"}, "riemann": {"name": "hllc"},
                        "run": {"snapshots": [0.0, 0.15, 0.2], "t_end": 0.2}}, progress=False)
    assert ds.attrs["status"] == "completed", ds.attrs["message"]
    fluid = ds["boundary"].values == 0
    mid = ds.isel(time=1)
    x, rho = mid["position"].values[fluid, 0], mid["density"].values[fluid]
    left = (x >= -0.45) & (x <= -0.25)
    return float(ds.attrs["L1_density"]), float(np.max(np.abs(rho[left] - 1.0)))


@pytest.mark.slow
def test_sod_2d_converges_at_the_defaults_like_the_1d_tube():
    """Measured: 4.95e-3 / 2.61e-3 / 1.38e-3 (1.9x per doubling), 1.43x the 1D error at N = 400,
    left state within 6e-5; the kernel gradient gave 1.58x then 1.41x."""
    errors = {}
    for n in (200, 400, 800):
        errors[n], left_dev = l1_density("sod-2d", n, {"rows": 24, "arrangement": "lattice"})
        assert left_dev < 5e-3, n
    assert errors[200] / errors[400] >= 1.6 and errors[400] / errors[800] >= 1.6, errors
    one_d, _ = l1_density("sod", 400, {})
    assert errors[400] <= 1.5 * one_d, (errors[400], one_d)
