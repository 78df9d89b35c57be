"""AV-SPH on the paper's Sod problem: plateaus, conservation, output schema."""

import json

import numpy as np
import pytest
import xarray as xr

from tests.conftest import ROOT

GAMMA, T = 1.4, 6.081
RHO_L_STAR, RHO_R_STAR, U_STAR = 0.54355, 0.46251, 0.67910  # exact star values (paper's Sod)


def plateaus(t):
    """Middle halves of the two star plateaus, from the exact star values alone."""
    p_star = 1.0 * (RHO_L_STAR / 1.0) ** GAMMA  # isentropic rarefaction from (1, 1)
    tail = U_STAR - np.sqrt(GAMMA * p_star / RHO_L_STAR)
    shock = RHO_R_STAR * U_STAR / (RHO_R_STAR - 0.25)  # mass flux across the shock
    middle = lambda a, b: (a + 0.25 * (b - a), b - 0.25 * (b - a))  # noqa: E731
    return middle(tail * t, U_STAR * t), middle(U_STAR * t, shock * t)


@pytest.fixture(scope="module")
def sod_run(tmp_path_factory):
    from framework.cli import main

    out = tmp_path_factory.mktemp("sod") / "sod.nc"
    assert main(["run", str(ROOT / "problems" / "sod.toml"), "-o", str(out)]) == 0
    with xr.open_dataset(out, engine="netcdf4") as ds:
        return ds.load()


def test_output_schema(sod_run):
    ds = sod_run
    assert ds.attrs["status"] == "completed"
    assert set(ds.dims) >= {"time", "particle", "axis", "step"}
    assert list(ds["axis"].values) == ["x"]
    for name in ("position", "velocity", "mass", "density", "pressure", "internal_energy", "smoothing_length",
                 "step_time", "dt", "total_mass", "total_momentum", "total_energy", "n_active"):
        assert name in ds, name
        assert ds[name].attrs["units"] and ds[name].attrs["long_name"], name
    assert ds["position"].dims == ("time", "particle", "axis")
    assert ds["total_momentum"].dims == ("step", "axis")
    cfg = json.loads(ds.attrs["config"])
    assert cfg["problem"]["preset"] == "paper" and cfg["problem"]["n_particles"] == 800
    assert cfg["method"] == {"name": "av-sph", "eta": 1.2, "density": "summation", "reorder_every": 0,
                             "alpha": 1.0, "beta": 2.0, "epsilon": 0.01, "energy": "paper",
                             "gradient": "kernel"}
    assert cfg["integrator"] == {"name": "euler"}  # the paper's, as problems/sod.toml says
    assert cfg["run"]["t_end"] == pytest.approx(T)
    assert ds.attrs["method"] == "av-sph" and "Monaghan" in ds.attrs["method_description"]
    assert float(ds["time"][-1]) == pytest.approx(T, rel=1e-12)
    assert len(ds["time"]) == 11
    for key in ("L1_density", "L1_velocity", "L1_pressure", "energy_drift", "wall_time", "version_numba"):
        assert key in ds.attrs, key


def test_plateaus_within_two_percent(sod_run):
    ds = sod_run.isel(time=-1)
    fluid = sod_run["boundary"].values == 0
    x = ds["position"].values[fluid, 0]
    rho, v = ds["density"].values[fluid], ds["velocity"].values[fluid, 0]
    (a, b), (c, d) = plateaus(T)
    left, right = (x > a) & (x < b), (x > c) & (x < d)
    assert left.sum() > 20 and right.sum() > 20
    assert rho[left].mean() == pytest.approx(RHO_L_STAR, rel=0.02)
    assert rho[right].mean() == pytest.approx(RHO_R_STAR, rel=0.02)
    assert v[left].mean() == pytest.approx(U_STAR, rel=0.02)
    assert v[right].mean() == pytest.approx(U_STAR, rel=0.02)


def test_mass_conserved_and_energy_drift_reported(sod_run):
    m = sod_run["total_mass"].values
    assert np.all(m == m[0])
    e = sod_run["total_energy"].values
    assert abs(sod_run.attrs["energy_drift"]) == pytest.approx(abs(e[-1] - e[0]) / abs(e[0]))
    assert abs(sod_run.attrs["energy_drift"]) < 1e-4  # waves never reach the boundary particles
