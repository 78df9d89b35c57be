"""gsph export: ParaView files (VTU + PVD, XDMF) read back with meshio equal the run output bitwise,
one point per live particle; its one-line errors; gsph plot of a black-hole output."""

import xml.etree.ElementTree as ET

import numpy as np
import pytest

from framework.cli import main
from framework.export import snapshot
from framework.output import open_run
from framework.scheduler import Simulation
from framework.writer import SnapshotWriter

meshio = pytest.importorskip("meshio")

CASES = {
    "sod": {"problem": {"name": "sod", "preset": "standard", "n_particles": 60}, "method": "av-sph",
            "run": {"t_end": 0.05, "snapshots": 3}},
    "sod-2d": {"problem": {"name": "sod-2d", "preset": "standard", "n_particles": 40, "rows": 24},
               "method": "av-sph", "run": {"t_end": 0.02, "snapshots": 2}},
    "black-hole": {"problem": {"name": "black-hole", "preset": "fast", "n_azimuth": 16, "t_end": 300.0,
                                "initial": "empty"},
                   "method": "gsph-method2", "run": {"snapshots": 3}},
}


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("export-runs")
    paths = {}
    for name, cfg in CASES.items():
        paths[name] = tmp / f"{name}.nc"
        assert Simulation(cfg, writer=SnapshotWriter(paths[name])).run().attrs["status"] == "completed"
    return paths


def expected(ds, k):
    """The live particles of snapshot k straight from the output: position padded to 3D, fields."""
    live = np.isfinite(ds["density"].values[k])
    d = ds.sizes["axis"]
    points = np.zeros((live.sum(), 3))
    points[:, :d] = ds["position"].values[k, live]
    velocity = np.zeros((live.sum(), 3))
    velocity[:, :d] = ds["velocity"].values[k, live]
    fields = {name: ds[name].values[k, live] for name in ("density", "pressure", "internal_energy",
                                                          "smoothing_length")}
    fields.update(velocity=velocity, mass=ds["mass"].values[live], boundary=ds["boundary"].values[live],
                  particle_id=ds["particle"].values[live])
    return points, fields


def check(ds, k, t, points, data):
    assert t == float(ds["time"].values[k])
    want_points, want = expected(ds, k)
    assert points.dtype == np.float64 and points.shape == want_points.shape
    np.testing.assert_array_equal(points, want_points)
    for name, values in want.items():
        got = np.asarray(data[name]).reshape(values.shape)
        if values.dtype.kind == "f":
            assert got.dtype == np.float64, name
        np.testing.assert_array_equal(got, values, err_msg=name)


def read_xdmf(path):
    """(time, points, cells, point data) of every grid of an XDMF temporal collection."""
    steps = []
    with meshio.xdmf.TimeSeriesReader(path) as reader:
        for k in range(reader.num_steps):
            reader.mesh_grid = reader.collection[k]  # every snapshot carries its own particles
            points, cells = reader.read_points_cells()
            t, data, _ = reader.read_data(k)
            steps.append((t, points, cells, data))
    return steps


@pytest.mark.parametrize("case", list(CASES))
def test_vtu_snapshots_and_pvd_equal_the_output(runs, case, tmp_path, capsys):
    out = tmp_path / f"{case}.pvd"
    assert main(["export", str(runs[case]), "--format", "vtu", "-o", str(out)]) == 0, capsys.readouterr().err
    ds = open_run(runs[case])
    entries = ET.parse(out).getroot().find("Collection").findall("DataSet")
    assert len(entries) == ds.sizes["time"]
    counts = []
    for k, entry in enumerate(entries):
        mesh = meshio.read(tmp_path / entry.get("file"))
        assert [c.type for c in mesh.cells] == ["vertex"] and len(mesh.cells[0].data) == len(mesh.points)
        check(ds, k, float(entry.get("timestep")), mesh.points, mesh.point_data)
        counts.append(len(mesh.points))
    if case == "black-hole":  # particles are injected: the live count changes between snapshots
        assert len(set(counts)) > 1


@pytest.mark.parametrize("case", list(CASES))
def test_xdmf_time_series_equals_the_output(runs, case, tmp_path, capsys):
    out = tmp_path / f"{case}.xdmf"
    assert main(["export", str(runs[case]), "--format", "xdmf", "-o", str(out)]) == 0, capsys.readouterr().err
    ds = open_run(runs[case])
    steps = read_xdmf(out)
    assert len(steps) == ds.sizes["time"]
    for k, (t, points, cells, data) in enumerate(steps):
        assert [c.type for c in cells] == ["vertex"] and len(cells[0].data) == len(points)
        check(ds, k, t, points, data)


def test_default_paths_and_selected_times(runs, tmp_path, capsys):
    ds = open_run(runs["sod"])
    source = tmp_path / "sod.nc"
    source.write_bytes(runs["sod"].read_bytes())
    t = float(ds["time"].values[1])
    assert main(["export", str(source), "--format", "vtu", "--time", f"{t:.12g}"]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sod.nc", "sod.pvd", "sod_0001.vtu"]
    assert main(["export", str(source), "--format", "xdmf", "--time", "0", str(t)]) == 0
    assert [step[0] for step in read_xdmf(tmp_path / "sod.xdmf")] == [0.0, t]
    assert "snapshot(s) ->" in capsys.readouterr().out


def test_existing_files_are_replaced_only_with_overwrite(runs, tmp_path, capsys):
    out = tmp_path / "sod.pvd"
    assert main(["export", str(runs["sod"]), "--format", "vtu", "-o", str(out)]) == 0
    stamps = {p: p.stat().st_mtime_ns for p in tmp_path.iterdir()}
    assert main(["export", str(runs["sod"]), "--format", "vtu", "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "exists" in err[0] and "--overwrite" in err[0], err
    assert {p: p.stat().st_mtime_ns for p in tmp_path.iterdir()} == stamps
    assert main(["export", str(runs["sod"]), "--format", "vtu", "-o", str(out), "--overwrite"]) == 0


def test_snapshot_holds_every_per_particle_variable(runs):
    ds = open_run(runs["black-hole"])
    _, points, data = snapshot(ds, 1)
    per_particle = {n for n, v in ds.data_vars.items() if "particle" in v.dims and n != "position"}
    assert per_particle <= set(data) and {"radial_mach", "particle_kind"} <= set(data)
    assert all(len(v) == len(points) for v in data.values())


@pytest.mark.parametrize("args, message", [
    (["{dir}/missing.nc", "--format", "vtu"], "no such file"),
    (["{dir}/text.nc", "--format", "vtu"], "cannot read"),
    (["{dir}/other.nc", "--format", "xdmf"], "not the output of a gsph run"),
    (["{sod}", "--format", "vtk"], "invalid choice"),
    (["{sod}", "--format", "vtu", "--time", "0.0123"], "time 0.0123 is not stored"),
])
def test_bad_input_is_one_line_and_writes_nothing(runs, tmp_path, capsys, args, message):
    import xarray as xr

    (tmp_path / "text.nc").write_text("not netCDF\n")
    xr.Dataset({"a": ("x", np.arange(3.0))}).to_netcdf(tmp_path / "other.nc")
    before = set(tmp_path.iterdir())
    args = [a.format(dir=tmp_path, sod=runs["sod"]) for a in args]
    assert main(["export", *args, "-o", str(tmp_path / "out.pvd")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0], err
    assert set(tmp_path.iterdir()) == before


def test_gsph_plot_draws_a_black_hole_output(runs, tmp_path, capsys):
    pytest.importorskip("matplotlib")
    png = tmp_path / "black-hole.png"
    assert main(["plot", str(runs["black-hole"]), "-o", str(png)]) == 0, capsys.readouterr().err
    data = png.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000
