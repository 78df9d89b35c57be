"""Tests of the installed gsph-twotube plugin: registered, exact against its own runs, and the sod preset."""

import numpy as np
import pytest

import framework
from framework.registry import get_registry

RUN = {"method": "gsph-method2", "riemann": "hllc", "run": {"snapshots": 2}}


def l1_density(ds, problem):
    """Mean |rho - rho_exact| over the fluid particles of the last snapshot."""
    fluid = ~ds["boundary"].values.astype(bool)
    x = ds["position"].values[-1][fluid]
    exact = problem.exact(float(ds["time"][-1]), x)
    return float(np.mean(np.abs(ds["density"].values[-1][fluid] - exact["density"])))


def test_registered_with_its_origin():
    registry = get_registry()
    assert registry.plugin("problem", "two-tube") == "gsph-twotube (gsph_twotube)"
    assert "lax" in registry.get("problem", "sod").presets


def test_exact_until_the_waves_meet():
    problem = framework.get_component("problem", "two-tube")()
    assert problem.meeting_time() == pytest.approx(0.1427, abs=1e-3)
    x = np.linspace(0.0, 1.0, 201)[:, None]
    at_0 = problem.exact(0.0, x)["density"]
    assert set(at_0) == {1.0, 0.125}
    mirrored = problem.exact(0.1, x)["density"]
    np.testing.assert_allclose(mirrored, mirrored[::-1], rtol=1e-12)
    assert problem.exact(0.15, x) is None


def test_a_run_matches_the_exact_solution():
    cfg = {"problem": {"name": "two-tube", "n_particles": 300}, **RUN}
    ds = framework.run(cfg, progress=False)
    assert ds.attrs["status"] == "completed", ds.attrs["message"]
    problem = framework.get_component("problem", "two-tube")(cfg["problem"])
    assert l1_density(ds, problem) < 0.02


def test_lax_is_a_sod_preset():
    cfg = {"problem": {"name": "sod", "preset": "lax", "n_particles": 300}, **RUN}
    sod = framework.get_component("problem", "sod")(cfg["problem"])
    assert sod.params.left.velocity == 0.698 and sod.default_run() == {"t_end": 0.13}
    ds = framework.run(cfg, progress=False)
    assert ds.attrs["status"] == "completed", ds.attrs["message"]
    assert l1_density(ds, sod) < 0.05


def test_a_taken_preset_name_is_an_error():
    sod = framework.get_component("problem", "sod")
    with pytest.raises(ValueError, match="already has a preset 'paper'"):
        sod.add_preset("paper", sod.presets["standard"])
    sod.add_preset("lax", sod.presets["lax"])  # the same values again: nothing changes
