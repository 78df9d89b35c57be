"""The hooks beyond registration (framework/hookspecs.py): gsph_before_step and
gsph_after_step for custom per-step diagnostics, gsph_output_variables for extra output
fields, both from a plugin object registered in-process and from an installed plugin."""

import math

import numpy as np
import pytest
import xarray as xr

from framework.hookspecs import hookimpl
from framework.registry import get_plugin_manager
from framework.scheduler import Simulation
from framework.writer import SnapshotWriter
from tests.conftest import ROOT

GAMMA = 1.4
CONFIG = {"problem": {"name": "sod", "preset": "paper", "n_particles": 100},
          "method": {"name": "gsph-method2"}, "riemann": {"name": "hllc"},
          "run": {"t_end": 1.5, "snapshots": 4, "progress": False}}


class StepDiagnostics:
    """What a user's plugin module would hold: kinetic energy and momentum per step, and the
    local Mach number (per particle) and its maximum (per snapshot) as output variables."""

    def __init__(self):
        self.before: list[tuple[int, float]] = []
        self.after: list[tuple[int, float, float, float]] = []

    @hookimpl
    def gsph_before_step(self, simulation):
        self.before.append((simulation.step, simulation.t))

    @hookimpl
    def gsph_after_step(self, simulation):
        s = simulation.state
        kinetic = 0.5 * float(np.sum(s.mass * np.sum(s.velocity**2, axis=1)))
        momentum = float(np.sum(s.mass * s.velocity[:, 0]))
        self.after.append((simulation.step, simulation.t, kinetic, momentum))

    @hookimpl
    def gsph_output_variables(self, simulation):
        s = simulation.state
        mach = np.abs(s.velocity[:, 0]) / np.sqrt(GAMMA * s.pressure / s.density)
        return {"mach": (("particle",), mach, {"units": "1", "long_name": "local Mach number |v_x| / c"}),
                "max_mach": ((), float(mach[~s.fixed].max()), {"units": "1", "long_name": "largest Mach number"})}


@pytest.fixture
def diagnostics():
    """The plugin object, registered with gsph's plugin manager for one test."""
    plugin = StepDiagnostics()
    pm = get_plugin_manager()
    pm.register(plugin, name="test-step-diagnostics")
    try:
        yield plugin
    finally:
        pm.unregister(plugin)


@pytest.fixture
def hooked_run(diagnostics, tmp_path):
    path = tmp_path / "hooked.nc"
    ds = Simulation(CONFIG, writer=SnapshotWriter(path)).run()
    assert ds.attrs["status"] == "completed", ds.attrs["message"]
    with xr.open_dataset(path, engine="netcdf4") as stored:
        return diagnostics, ds, stored.load()


def test_step_hooks_called_once_per_step_around_it(hooked_run):
    plugin, ds, _ = hooked_run
    steps = int(ds.attrs["steps"])
    assert steps > 10
    assert [s for s, _ in plugin.before] == list(range(steps))  # before step k+1: step = k
    assert [s for s, *_ in plugin.after] == list(range(1, steps + 1))
    # before sees the old time, after the new one: the diagnostics' step_time
    np.testing.assert_array_equal([t for _, t in plugin.before[1:]], ds["step_time"].values[:-1])
    np.testing.assert_array_equal([t for _, t, *_ in plugin.after], ds["step_time"].values)
    assert plugin.before[0][1] == 0.0


def test_custom_per_step_diagnostic(hooked_run):
    """Recorded after every step; equals the built-in diagnostic and the snapshots."""
    plugin, ds, _ = hooked_run
    momentum = np.array([p for *_, p in plugin.after])
    np.testing.assert_allclose(momentum, ds["total_momentum"].values[:, 0], rtol=1e-12, atol=1e-14)
    # the end pressures push with p_L - p_R = 0.825 while the waves are inside (to the
    # accuracy of the boundary particles' pressure force)
    assert momentum[-1] == pytest.approx(0.825 * 1.5, rel=0.01)
    kinetic = np.array([k for _, _, k, _ in plugin.after])
    last = ds.isel(time=-1)
    expected = 0.5 * float(np.nansum(ds["mass"].values * last["velocity"].values[:, 0] ** 2))
    assert kinetic[-1] == pytest.approx(expected, rel=1e-12)
    assert kinetic[0] > 0 and np.all(np.diff(kinetic) > 0)  # the rarefaction keeps accelerating gas


@pytest.mark.parametrize("source", ["dataset", "netcdf"])
def test_output_variables_in_the_dataset(hooked_run, source):
    _, ds, stored = hooked_run
    ds = ds if source == "dataset" else stored
    assert ds["mach"].dims == ("time", "particle")
    assert ds["max_mach"].dims == ("time",)
    for name in ("mach", "max_mach"):
        assert ds[name].attrs["units"] == "1" and ds[name].attrs["long_name"]
    assert ds.attrs["snapshot_variables"].split() == ["mach", "max_mach"]
    first = ds.isel(time=0)
    assert np.all(first["mach"].values == 0.0)  # the tube starts at rest
    last = ds.isel(time=-1)
    c = np.sqrt(GAMMA * last["pressure"].values / last["density"].values)
    np.testing.assert_allclose(last["mach"].values, np.abs(last["velocity"].values[:, 0]) / c, rtol=1e-12)
    fluid = ds["boundary"].values == 0
    assert float(last["max_mach"]) == pytest.approx(float(last["mach"].values[fluid].max()), rel=1e-12)
    # the flow behind the shock of the paper's tube is subsonic: M = u*/c* = 0.68 / 1.16
    assert 0.4 < float(last["max_mach"]) < 1.0


def test_no_hooks_no_extra_variables():
    """Without the plugin the run has only the standard schema (the fixture unregistered it)."""
    ds = Simulation({**CONFIG, "run": {**CONFIG["run"], "t_end": 0.1, "snapshots": 2}}).run()
    assert "mach" not in ds and "max_mach" not in ds
    assert ds.attrs.get("snapshot_variables", "") == ""


HOOKS_ONLY_PLUGIN = '''
"""A hooks-only plugin: no components, one output variable."""
import numpy as np
from framework.hookspecs import hookimpl

@hookimpl
def gsph_output_variables(simulation):
    s = simulation.state
    return {"entropy_function": (("particle",), s.pressure / s.density ** 1.4,
                                 {"units": "code pressure / density^gamma", "long_name": "p / rho^gamma"})}
'''


def test_installed_hooks_plugin_adds_a_variable_to_gsph_run(tmp_path, gsph):
    """An entry-point plugin with hooks only: `gsph run` writes its variable."""
    site = tmp_path / "site"
    site.mkdir()
    (site / "throwaway_entropy.py").write_text(HOOKS_ONLY_PLUGIN)
    info = site / "throwaway_entropy-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: throwaway-entropy\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[gsph]\nhooks.entropy = throwaway_entropy\n")
    cfg = tmp_path / "run.toml"
    cfg.write_text('[problem]\nname = "sod"\nn_particles = 100\n[method]\nname = "gsph-method2"\n'
                   '[riemann]\nname = "hllc"\n[run]\nt_end = 0.5\nsnapshots = 2\n')
    out = tmp_path / "run.nc"
    res = gsph("run", str(cfg), "-o", str(out), env={"PYTHONPATH": f"{site}:{ROOT}"})
    assert res.returncode == 0, res.stderr
    with xr.open_dataset(out, engine="netcdf4") as ds:
        s = ds["entropy_function"]
        assert s.dims == ("time", "particle") and s.attrs["long_name"] == "p / rho^gamma"
        fluid = ds["boundary"].values == 0
        left = fluid & (ds["position"].isel(time=0).values[:, 0] < 0)
        # isentropic left state: p / rho^gamma = 1 at t = 0, and stays 1 ahead of the rarefaction
        np.testing.assert_allclose(s.isel(time=0).values[left], 1.0, rtol=1e-12)
        assert math.isclose(float(s.isel(time=-1).values[left][0]), 1.0, rel_tol=1e-9)


def test_per_particle_output_follows_the_ids_when_storage_is_reordered():
    """A per-particle output variable is stored under each particle's id even when the
    state is kept in another order (method.reorder_every)."""
    import framework

    class IdEcho:
        @hookimpl
        def gsph_output_variables(self, simulation):
            ids = simulation.state.ids
            return {"id_echo": (("particle",), ids.astype(float), {"units": "1", "long_name": "own id"})}

    plugin = IdEcho()
    get_plugin_manager().register(plugin)
    try:
        ds = framework.run({"problem": {"name": "sod-2d", "preset": "standard", "n_particles": 60,
                                        "jitter": 0.2, "t_end": 0.02},
                            "method": {"name": "gsph-method2", "reorder_every": 1},
                            "run": {"snapshots": 3}}, progress=False)
    finally:
        get_plugin_manager().unregister(plugin)
    assert ds.attrs["status"] == "completed"
    expected = np.broadcast_to(ds["particle"].values.astype(float), ds["id_echo"].shape)
    np.testing.assert_array_equal(ds["id_echo"].values, expected)
