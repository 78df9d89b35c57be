"""Output layout: changing particle sets stored ragged and compressed, fixed sets dense in
whole-snapshot chunks; open_run / snapshot read every layout (and old files) alike."""

import subprocess
import sys

import netCDF4
import numpy as np
import pytest
import xarray as xr

from framework.config import RunConfig
from framework.hookspecs import hookimpl
from framework.output import open_run, snapshot
from framework.registry import get_plugin_manager
from framework.scheduler import Simulation
from framework.writer import SnapshotWriter
from tests.conftest import ROOT

BLACK_HOLE = ["run.t_end=6", "run.snapshots=4"]
SOD = {"problem": {"name": "sod", "preset": "standard", "n_particles": 200}, "method": {"name": "av-sph"},
       "run": {"snapshots": 5}}


def black_hole():
    return RunConfig.load(ROOT / "problems" / "black_hole" / "black_hole.toml", BLACK_HOLE)


def assert_bitwise(a, b, names=None):
    for name in names or a.variables:
        x, y = a[name].values, b[name].values
        assert x.dtype == y.dtype and x.shape == y.shape and x.tobytes() == y.tobytes(), name


class StopAtStep:
    def __init__(self, step):
        self.step = step

    @hookimpl
    def gsph_after_step(self, simulation):
        if simulation.step == self.step:
            raise KeyboardInterrupt


def interrupted(cfg, out, step, ragged=None):
    plugin = StopAtStep(step)
    get_plugin_manager().register(plugin)
    try:
        return Simulation(cfg, writer=SnapshotWriter(out, ragged=ragged)).run(progress=False)
    finally:
        get_plugin_manager().unregister(plugin)


@pytest.fixture(scope="module")
def bh_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("bh") / "bh.nc"
    return Simulation(black_hole(), writer=SnapshotWriter(out)).run(progress=False), out


def test_changing_particle_set_is_ragged_compressed_and_reads_back_bitwise(bh_run, tmp_path):
    mem, out = bh_run
    with netCDF4.Dataset(out) as nc:
        assert "record" in nc.dimensions and "particle_id" in nc.variables
        assert nc.variables["row_size"].sample_dimension == "record"
        assert nc.variables["density"].filters()["zlib"]
        assert nc.variables["position"].chunking()[0] >= int(nc.variables["row_size"][0])
    disk = open_run(out)
    assert disk.sizes == mem.sizes
    assert_bitwise(mem, disk)
    dense = tmp_path / "dense.nc"
    mem.to_netcdf(dense, engine="netcdf4")  # the layout files had before: readable alike
    assert_bitwise(open_run(dense), disk)
    for t in mem["time"].values:
        got, want = snapshot(out, t), snapshot(mem, t)
        assert set(got.data_vars) == set(want.data_vars) and got.sizes == want.sizes
        assert_bitwise(want, got)
        assert_bitwise(snapshot(dense, t), got)
        assert np.all(np.isfinite(got["density"].values))
    assert out.stat().st_size < 0.5 * dense.stat().st_size


def test_resume_from_a_ragged_file_is_bitwise_the_resume_from_a_dense_one(bh_run, tmp_path):
    """The ragged file loses nothing a resume needs: it continues exactly like one from the
    dense layout, and like the uninterrupted run to round-off (from the first step after the
    resume one velocity component of two fluid particles differs by a few ulp; both runs keep
    their particles in id order, so it is not the storage order)."""
    full, _ = bh_run
    resumed = {}
    for ragged in (True, False):
        out = tmp_path / f"part_{ragged}.nc"
        part = interrupted(black_hole(), out, 20, ragged)
        assert part.attrs["status"] == "interrupted" and 1 < open_run(out).sizes["time"] < full.sizes["time"]
        Simulation.resume(out, writer=SnapshotWriter(out, ragged=ragged)).run(progress=False)
        resumed[ragged] = open_run(out)
        assert resumed[ragged].attrs["status"] == "completed"
    fields = ["position", "velocity", "density", "pressure", "specific_total_energy", "smoothing_length",
              "mass", "dt", "total_energy", "time", "particle"]
    assert_bitwise(resumed[False], resumed[True], fields)
    assert_bitwise(full, resumed[True], ["position", "density", "pressure", "mass", "time", "particle"])
    np.testing.assert_allclose(resumed[True]["velocity"].values, full["velocity"].values, rtol=1e-12, atol=1e-15)


def test_fixed_particle_set_is_dense_compressed_in_whole_snapshot_chunks(tmp_path):
    out = tmp_path / "sod.nc"
    mem = Simulation(SOD, writer=SnapshotWriter(out)).run(progress=False)
    n = mem.sizes["particle"]
    with netCDF4.Dataset(out) as nc:
        assert "record" not in nc.dimensions
        for name in ("position", "velocity", "density"):
            var = nc.variables[name]
            assert var.filters()["zlib"] and var.chunking()[:2] == [1, max(n, 256)], name
    with xr.open_dataset(out, engine="netcdf4") as raw:  # plain xarray sees the documented view
        assert raw["position"].dims == ("time", "particle", "axis")
    assert_bitwise(mem, open_run(out))


def test_io_time_is_apart_from_loop_time(tmp_path):
    ds = Simulation(SOD, writer=SnapshotWriter(tmp_path / "io.nc")).run(progress=False)
    assert ds.attrs["io_time"] > 0
    np.testing.assert_allclose(ds.attrs["wall_time"],
                               ds.attrs["startup_time"] + ds.attrs["loop_time"] + ds.attrs["io_time"], rtol=1e-12)
    assert Simulation(SOD).run(progress=False).attrs["io_time"] == 0.0


def test_not_a_gsph_output_fails_with_one_line(tmp_path):
    text = tmp_path / "notes.nc"
    text.write_text("not netCDF\n")
    other = tmp_path / "other.nc"
    xr.Dataset({"a": ("x", np.arange(3.0))}).to_netcdf(other, engine="netcdf4")
    for path in (text, other, tmp_path / "missing.nc"):
        with pytest.raises(ValueError, match="is not the output of a gsph run") as info:
            open_run(path)
        assert "\n" not in str(info.value)
        with pytest.raises(ValueError, match="is not the output of a gsph run"):
            snapshot(path)


def test_interrupted_file_describes_what_it_stores(tmp_path):
    out = tmp_path / "stop.nc"
    cfg = {**SOD, "run": {"snapshots": 5}}
    mem = interrupted(cfg, out, 150)
    disk = open_run(out)
    assert mem.attrs["steps"] == 150
    assert disk.attrs["steps"] == int(disk["snapshot_step"].values[-1]) == disk.sizes["step"] < 150
    assert disk.attrs["final_time"] == float(disk["time"].values[-1])


def test_resume_of_a_run_without_snapshot_is_refused_in_one_line(tmp_path):
    out = tmp_path / "none.nc"
    interrupted({**SOD, "run": {"snapshots": 1}}, out, 3)
    assert open_run(out).sizes["time"] == 0
    with pytest.raises(ValueError, match="holds no snapshot"):
        Simulation.resume(out)
    res = subprocess.run([sys.executable, "-m", "framework.cli", "run", "--resume", str(out)], cwd=ROOT,
                         capture_output=True, text=True)
    assert res.returncode != 0 and "holds no snapshot" in res.stderr and "Traceback" not in res.stderr, res.stderr
    assert len(res.stderr.strip().splitlines()) == 1, res.stderr
