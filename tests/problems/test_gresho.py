"""Gresho-Chan vortex: the exact profile is in equilibrium, the initial state is exact, a fast
run keeps L1(v_phi) small and lowers it with resolution, and an arrangement the problem does
not offer is a one-line config error."""

import numpy as np
import pytest

import framework
from framework.registry import get_component
from framework.testing import check_problem_exact_at_t0
from problems.analytic import gresho


def test_pressure_balances_the_centrifugal_force():
    r = np.linspace(0.01, 0.6, 2000)
    e = 1e-6
    dp = (gresho.pressure(r + e) - gresho.pressure(r - e)) / (2 * e)
    inside = (np.abs(r - 0.2) > 2 * e) & (np.abs(r - 0.4) > 2 * e)
    np.testing.assert_allclose(dp[inside], (gresho.azimuthal_velocity(r) ** 2 / r)[inside], atol=1e-6)
    for edge in (0.2, 0.4):  # p is continuous where v_phi has a kink
        assert gresho.pressure(edge - 1e-12) == pytest.approx(gresho.pressure(edge + 1e-12), abs=1e-9)
    assert gresho.pressure(0.5) == pytest.approx(3.0 + 4.0 * np.log(2.0))


@pytest.mark.parametrize("arrangement", ["lattice", "hexagonal", "glass"])
def test_initial_state_is_the_exact_vortex(arrangement):
    problem = get_component("problem", "gresho")({"preset": "fast", "arrangement": arrangement})
    check_problem_exact_at_t0(problem)
    state = problem.initial_particles()
    assert state.mass.sum() == pytest.approx(1.0)
    assert problem.snapshot_variables(state, 0.0)["L1_v_phi"][1] < 1e-14


def run_fast(n):
    ds = framework.run({"problem": {"name": "gresho", "preset": "fast", "n_per_axis": n},
                        "method": "gsph-pairwise", "riemann": "hllc", "run": {"snapshots": 2}}, progress=False)
    assert ds.attrs["status"] == "completed"
    assert ds["exact_v_phi"].sizes["exact_radius"] > 100
    return float(ds["L1_v_phi"].values[-1])


def test_fast_run_error_is_bounded_and_falls_with_resolution():
    """t = 0.1: L1(v_phi) 0.025 at 32^2, 0.022 at 64^2 (measured; peak v_phi = 1)."""
    coarse, fine = run_fast(32), run_fast(64)
    assert coarse < 0.035
    assert fine < coarse


def test_unsupported_arrangement_is_a_config_error(tmp_path, gsph):
    cfg = tmp_path / "gresho.toml"
    cfg.write_text('[problem]\nname = "gresho"\npreset = "fast"\narrangement = "rows"\n')
    res = gsph("run", str(cfg), "-o", str(tmp_path / "out.nc"))
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "problem.arrangement" in lines[0], res.stderr
    assert not (tmp_path / "out.nc").exists()
