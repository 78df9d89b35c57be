"""Everyday use: switching components with --set, helpful config errors, geometry checked
before anything is written, snapshot times, failing states kept, file modes, plugin
warnings, report headers and `gsph plot` of a single run."""

import json
import os
import stat
import warnings

import numpy as np
import pytest
import xarray as xr
from pydantic import ValidationError

from framework.config import ConfigWarning, RunConfig, describe_validation_error
from framework.hookspecs import hookimpl
from framework.output import exact_solution
from framework.registry import get_plugin_manager
from framework.scheduler import Simulation
from framework.writer import SnapshotWriter, write_netcdf
from tests.conftest import ROOT
from tests.framework.test_registry import _fake_distribution

SOD = str(ROOT / "problems" / "sod.toml")
TINY = ["--set", "problem.preset=standard", "--set", "problem.n_particles=60", "--set", "run.snapshots=2"]


def load(path):
    with xr.open_dataset(path, engine="netcdf4") as ds:
        return ds.load()


# -- 1. --set <kind>.name=... drops the parameters of the replaced component ---------------------
def test_switching_the_method_with_set_drops_its_parameters_with_one_notice(tmp_path, gsph):
    out = tmp_path / "m2.nc"
    res = gsph("run", SOD, "--set", "method.name=gsph-method2", "--set", "riemann.name=exact", *TINY,
               "-o", str(out))
    assert res.returncode == 0, res.stderr
    notice = res.stderr.strip().splitlines()
    assert len(notice) == 1 and "method.alpha" in notice[0] and "method.beta" in notice[0], res.stderr
    ds = load(out)
    assert ds.attrs["method"] == "gsph-method2" and ds.attrs["riemann"] == "exact"


def test_switching_back_to_a_method_without_solver_drops_the_riemann_section():
    base = {"problem": {"name": "sod"}, "method": {"name": "gsph-method2", "axes": "eigen"},
            "riemann": {"name": "exact"}}
    with pytest.warns(ConfigWarning, match=r"dropped riemann, method\.axes"):
        cfg = RunConfig.load(base, ["method.name=av-sph"])
    assert cfg.riemann is None and "axes" not in cfg.method
    with warnings.catch_warnings():
        warnings.simplefilter("error", ConfigWarning)  # nothing to drop, nothing said
        RunConfig.load(base, ["riemann.name=hllc"])


def test_every_invalid_key_is_listed_in_the_one_line():
    with pytest.raises(ValidationError) as err:
        RunConfig.load(SOD, ["method.gamma=2", "problem.n_particle=3", "run.cfl=3", "kernel.foo=1"])
    line = describe_validation_error(err.value)
    assert "\n" not in line and "more)" not in line, line
    for key in ("method.gamma", "problem.n_particle", "run.cfl", "kernel.foo"):
        assert key in line, line


# -- 2. unknown keys suggest the closest valid names ---------------------------------------------
@pytest.mark.parametrize("override, suggestion", [
    ("problem.n_particle=3", "did you mean 'n_particles'?"),
    ("run.cfll=0.2", "did you mean 'cfl'?"),
    ("method.alpah=2", "did you mean 'alpha'?"),
    ("problem.left.densty=1", "did you mean 'density'?"),
])
def test_unknown_key_suggests_the_closest_names(override, suggestion):
    with pytest.raises(ValidationError) as err:
        RunConfig.load(SOD, [override])
    assert suggestion in describe_validation_error(err.value)


def test_the_study_error_suggests_with_the_same_function():
    from framework.study import StudyConfig, StudyError

    study = {"base": {"problem": {"name": "sod", "n_particles": 50}},
             "matrix": {"method": ["av-sph", "gsph-method2"], "method.axis": ["eigen"]}}
    with pytest.raises(StudyError, match="did you mean 'axes'"):
        StudyConfig.load(study)
    with pytest.raises(StudyError, match="study.gird: unknown key, did you mean 'grid'"):
        StudyConfig.load({**study, "matrix": {}, "study": {"gird": 3}})


# -- 3. a periodic box too small for the kernel: exit 2 before anything is written ---------------
def test_too_small_periodic_box_names_the_parameter_and_writes_nothing(tmp_path, gsph):
    out = tmp_path / "box.nc"  # (an existing non-netCDF file would be refused before the geometry)
    res = gsph("run", SOD, "--set", "problem.name=sod-2d", "--set", "problem.rows=2", *TINY, "-o", str(out))
    assert res.returncode == 2, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "problem.rows" in lines[-1] and "Traceback" not in res.stderr, res.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == []


# -- 4. snapshot times ----------------------------------------------------------------------------
@pytest.mark.parametrize("times, words", [("[0.0, 3.0, 1.0]", "strictly increasing"),
                                          ("[0.0, 0.1, 0.1]", "strictly increasing"),
                                          ("[0.0, 7.0]", "after run.t_end"),
                                          ("[-1.0, 0.1]", ">= 0")])
def test_unsorted_or_out_of_range_snapshot_times_exit_2(times, words, tmp_path, gsph):
    res = gsph("run", SOD, *TINY, "--set", f"run.snapshots={times}", "-o", str(tmp_path / "x.nc"))
    lines = res.stderr.strip().splitlines()
    assert res.returncode == 2 and len(lines) == 1, res.stderr
    assert "run.snapshots" in lines[0] and words in lines[0], lines[0]
    assert not list(tmp_path.iterdir())


def test_a_time_list_ending_before_t_end_still_stores_the_final_state():
    ds = Simulation({"problem": {"name": "sod", "n_particles": 60}, "method": "av-sph",
                     "run": {"t_end": 0.02, "snapshots": [0.0, 0.01]}}).run()
    assert ds.attrs["status"] == "completed"
    assert list(ds["time"].values) == [0.0, 0.01, 0.02] and ds.attrs["final_time"] == 0.02


# -- 5. an instability keeps the failing state and every step's diagnostics ----------------------
class Poison:
    """Makes particle 50's energy negative after step 12: step 13 fails in the predictor stage."""

    @hookimpl
    def gsph_after_step(self, simulation):
        if simulation.step == 12:
            simulation.state.fields["total_energy"][50] = -50.0
            simulation.method.refresh(simulation.state)


def test_instability_keeps_the_failed_state_and_every_completed_step(tmp_path):
    cfg = {"problem": {"name": "sod", "preset": "standard", "n_particles": 100}, "method": "av-sph",
           "run": {"snapshots": 3}}
    out = tmp_path / "bad.nc"
    plugin = Poison()
    get_plugin_manager().register(plugin)
    try:
        mem = Simulation(cfg, writer=SnapshotWriter(out)).run()
    finally:
        get_plugin_manager().unregister(plugin)
    disk = load(out)
    assert disk.attrs["status"] == "failed" and "step 13" in disk.attrs["message"]
    assert disk.attrs["steps"] == disk.sizes["step"] == 12 and disk.sizes["time"] == 1  # t = 0 only
    assert float(disk["step_time"].values[-1]) == disk.attrs["final_time"]
    assert disk.attrs["failed_step"] == 13 and disk.attrs["failed_time"] > disk.attrs["final_time"]
    assert disk["failed_internal_energy"].values[50] < 0 and disk["failed_position"].dims == ("particle", "axis")
    assert np.all(disk["pressure"].values >= 0)  # the snapshots never hold the unphysical state
    assert disk.sizes == mem.sizes and set(disk.data_vars) == set(mem.data_vars)
    resumed = Simulation.resume(out)  # from the last snapshot, not the failed state
    assert resumed.step == 0 and len(resumed.snapshots) == 1


# -- 6. output files follow the umask --------------------------------------------------------------
def test_output_files_follow_the_umask(tmp_path):
    old = os.umask(0o022)
    try:
        run_file, plain = tmp_path / "run.nc", tmp_path / "plain.nc"
        ds = Simulation({"problem": {"name": "sod", "n_particles": 40}, "method": "av-sph",
                         "run": {"t_end": 0.01, "snapshots": 2}}, writer=SnapshotWriter(run_file)).run()
        write_netcdf(ds, plain)
    finally:
        os.umask(old)
    for path in (run_file, plain):
        assert stat.S_IMODE(path.stat().st_mode) == 0o644, path


# -- 7. one module behind several entry points; a broken plugin is one line ----------------------
LUCY_AND_RUSANOV = '''
from framework.hookspecs import hookimpl
from plugins.kernels.cubic_spline import CubicSpline
from plugins.riemann.hll import HLL

class Lucy(CubicSpline):
    name = "throwaway-lucy"
    description = "Throwaway kernel"

class Rusanov(HLL):
    name = "throwaway-rusanov"
    description = "Throwaway solver"

@hookimpl
def gsph_register(registry):
    registry.add_kernel(Lucy)
    registry.add_riemann_solver(Rusanov)
'''


def _distribution(tmp_path, name, module, body, entry_points):
    """A package with a .dist-info on sys.path whose entry points all name ``module``."""
    _fake_distribution(tmp_path, name, module, body)
    (tmp_path / f"{module}-0.1.dist-info" / "entry_points.txt").write_text(
        "[gsph]\n" + "".join(f"{ep} = {module}\n" for ep in entry_points))


def test_one_module_may_back_several_entry_points(tmp_path, gsph):
    _distribution(tmp_path, "throwaway-multi", "throwaway_multi", LUCY_AND_RUSANOV,
                  ["riemann.rusanov", "kernel.lucy"])
    res = gsph("list", env={"PYTHONPATH": f"{tmp_path}:{ROOT}"})
    assert res.returncode == 0 and res.stderr == "", res.stderr
    assert "throwaway-lucy" in res.stdout and "throwaway-rusanov" in res.stdout


def test_a_broken_plugin_is_one_short_line(tmp_path, gsph):
    _distribution(tmp_path, "throwaway-broken", "throwaway_broken", "raise RuntimeError('no licence\\nmore')\n",
                  ["kernel.broken"])
    res = gsph("list", env={"PYTHONPATH": f"{tmp_path}:{ROOT}"})
    assert res.returncode == 0, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and len(lines[0]) < 300, res.stderr
    for part in ("'kernel.broken'", "throwaway-broken", "RuntimeError", "no licence"):
        assert part in lines[0], lines[0]


# -- 8. the report names the Dataset variable of each column --------------------------------------
def test_report_legend_maps_every_column_to_its_variable():
    from framework.study import compare, table

    ds = compare({"study": {"grid": 16}, "base": {"problem": {"name": "sod", "preset": "standard", "n_particles": 40},
                                                  "method": "av-sph", "run": {"t_end": 0.02, "snapshots": 1}},
                  "matrix": {"problem.n_particles": [40]}})
    for norm, weighted in (("L1", True), ("L2", False), ("Linf", True)):
        text = table(ds, norm=norm, weighted=weighted)
        legend = next(line for line in text.splitlines() if line.startswith("variables: "))
        header = text.splitlines()[0]
        for pair in legend.removeprefix("variables: ").split(", "):
            column, name = pair.split(" = ")
            assert column in header and name in ds, pair
        suffix = "_weighted" if weighted and norm != "Linf" else ""
        assert f"{norm} v = {norm}_velocity{suffix}" in legend
        assert f"{ds[f'{norm}_velocity{suffix}'].values[0]:.3e}" in text


def test_readme_numbers_name_their_variable():
    text = (ROOT / "README.md").read_text()
    assert "L1(v)" not in text and "L1(rho)" not in text
    assert "`L1_velocity`, the output's per-particle mean" in text and "`L1_density` falls" in text


# -- 9. gsph plot of a single run; the exact solution of an output ------------------------------
@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("runs")
    cases = {"sod": {"problem": {"name": "sod", "preset": "standard", "n_particles": 60}, "method": "av-sph",
                     "run": {"t_end": 0.05, "snapshots": 3}},
             "sod-2d": {"problem": {"name": "sod-2d", "preset": "standard", "n_particles": 40, "rows": 24},
                        "method": "av-sph", "run": {"t_end": 0.02, "snapshots": 2}}}
    paths = {}
    for name, cfg in cases.items():
        paths[name] = tmp / f"{name}.nc"
        assert Simulation(cfg, writer=SnapshotWriter(paths[name])).run().attrs["status"] == "completed"
    return paths


def test_exact_solution_of_an_output_rebuilds_the_problem(runs):
    from framework.registry import get_component

    ds = load(runs["sod"])
    cfg = json.loads(ds.attrs["config"])
    problem = get_component("problem", "sod")(cfg["problem"])  # a config section, name included
    x = np.linspace(-0.4, 0.4, 9)[:, None]
    exact = exact_solution(ds, 0.05, x)
    for field, values in problem.exact(0.05, x).items():
        np.testing.assert_array_equal(exact[field], values)
    at_particles = exact_solution(ds)  # the last snapshot's fluid particles
    assert at_particles["density"].shape == (int((~ds["boundary"].values.astype(bool)).sum()),)
    assert exact_solution(load(runs["sod-2d"]), 0.02, np.zeros((1, 2)))["density"].shape == (1,)


@pytest.mark.parametrize("case, options", [("sod", ["--field", "rho"]), ("sod", ["--field", "v", "--time", "0.02"]),
                                           ("sod-2d", [])])
def test_gsph_plot_draws_a_single_run(runs, case, options, tmp_path, capsys):
    from framework.cli import main

    png = tmp_path / f"{case}.png"
    assert main(["plot", str(runs[case]), *options, "-o", str(png)]) == 0, capsys.readouterr().err
    data = png.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000


def test_gsph_plot_of_a_run_rejects_an_unknown_field(runs, tmp_path, capsys):
    from framework.cli import main

    assert main(["plot", str(runs["sod"]), "--field", "vorticity", "-o", str(tmp_path / "x.png")]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "density" in err and not list(tmp_path.iterdir())
