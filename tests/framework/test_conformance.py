"""The conformance suite (framework.testing) over every registered component, gsph's own
and the installed example plugin; its failures on deliberately broken components; the
example plugin package installed, listed, used and uninstalled."""

import importlib.metadata
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import numba
import numpy as np
import pytest

import framework
from framework.components import JitFunction, RiemannSolver
from framework.registry import builtin_plugins, get_registry
from framework.testing import (  # noqa: F401  (collected here: the suite over every component)
    ConformanceError,
    TestIntegratorConformance,
    TestKernelConformance,
    TestMethodConformance,
    TestProblemConformance,
    TestRiemannSolverConformance,
    check_integrator_convergence,
    check_kernel_normalisation,
    check_problem_initial_conditions,
    check_riemann_positivity,
    check_riemann_sod,
    component_cases,
)
from plugins.integrators.euler import Euler
from plugins.kernels.cubic_spline import CubicSpline, shape
from plugins.riemann.pvrs import PVRS
from problems.sod import Sod
from tests.conftest import ROOT

EXAMPLE = ROOT / "docs" / "examples" / "gsph-lucy"
INSTALL_HINT = "make test installs it (or: pip install --no-deps ./docs/examples/gsph-lucy)"


# -- the fixtures cover the registry -------------------------------------------------------------

@pytest.mark.parametrize("kind", ["kernel", "riemann", "method", "integrator", "problem"])
def test_fixtures_cover_every_registered_component(kind):
    names = {case.name for case in component_cases(kind)}
    assert names == set(get_registry().names(kind))
    registry = get_registry()
    builtin = {name for name in registry.names(kind) if registry.plugin(kind, name) in builtin_plugins()}
    assert builtin and builtin <= names


def test_variants_are_each_literal_value_once():
    ids = [case.id for case in component_cases("riemann", variants=True) if case.name in ("hllc", "exact")]
    assert ids == ["exact", "hllc", "hllc[wave_speeds=davis]", "hllc[wave_speeds=einfeldt]"]
    ids = [case.id for case in component_cases("method", variants=True, names=["gsph-method2"])]
    assert ids == ["gsph-method2", "gsph-method2[density=summation]", "gsph-method2[axes=eigen]"]
    extra = component_cases("riemann", variants=True, extra={"two-shock": [{"iterations": 0}]}, names=["two-*"])
    assert [case.id for case in extra] == ["two-shock", "two-shock[iterations=0]"]


def test_plugin_import_is_light():
    """pytest imports the plugin in every session: no numpy, numba, scipy or xarray until used."""
    code = ("import sys, framework.testing\n"
            "heavy = [m for m in ('numpy', 'numba', 'scipy', 'xarray', 'pydantic') if m in sys.modules]\n"
            "assert not heavy, heavy\n")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert res.returncode == 0, res.stderr


# -- deliberately broken components ------------------------------------------------------------

@numba.njit(cache=True)
def unfloored_star(rho_l, u_l, p_l, rho_r, u_r, p_r, gamma):
    """PVRS (9.20) without its floor at 0: negative p_star in strong expansions."""
    a = 0.5 * (np.sqrt(gamma * p_l / rho_l) + np.sqrt(gamma * p_r / rho_r))
    rho = 0.5 * (rho_l + rho_r)
    return 0.5 * (p_l + p_r) + 0.5 * (u_l - u_r) * rho * a, 0.5 * (u_l + u_r) + 0.5 * (p_l - p_r) / (rho * a)


class Unfloored(RiemannSolver):
    name = "unfloored"
    description = "PVRS without its pressure floor (a deliberately broken test solver, 2024)"
    sod_tolerance = 0.82

    def star_function(self):
        return JitFunction(unfloored_star)


@numba.njit(cache=True)
def heavy_w(r, h):
    """The 1D cubic spline, 1 % too heavy."""
    return 1.01 * (2.0 / 3.0) * shape(r / h) / h


class Heavy(CubicSpline):
    name = "heavy"
    description = "A cubic spline 1 % too heavy (a deliberately broken test kernel)"
    dimensions = (1,)

    def functions(self, dimension):
        return JitFunction(heavy_w), super().functions(dimension)[1]


class Lazy(Euler):
    name = "lazy"
    description = "Euler that forgets the energy (a deliberately broken test integrator)"

    def advance(self, state, dt, evolved, rhs):
        super().advance(state, dt, tuple(f for f in evolved if f != "total_energy"), rhs)


class ColdSod(Sod):
    name = "cold-sod"
    description = "A Sod tube with one particle at negative pressure (a deliberately broken test problem)"

    def initial_particles(self):
        state = super().initial_particles()
        state.pressure[300] = -1e-3
        return state


@pytest.mark.parametrize("check, component, message", [
    (check_riemann_positivity, Unfloored(),
     "riemann 'unfloored' (unregistered class Unfloored) fails positivity: p_star = -"),
    (check_kernel_normalisation, Heavy(), "kernel 'heavy' (unregistered class Heavy) fails normalisation: the "
     "integral of W over 1D is 1.01"),
    (check_integrator_convergence, Lazy(), "integrator 'lazy' (unregistered class Lazy) fails convergence"),
    (check_problem_initial_conditions, ColdSod(), "problem 'cold-sod' (unregistered class ColdSod) fails valid "
     "initial conditions: particle 300 has pressure = -0.001"),
], ids=["solver", "kernel", "integrator", "problem"])
def test_checks_fail_clearly_on_broken_components(check, component, message):
    with pytest.raises(ConformanceError) as err:
        check(component)
    text = str(err.value)
    assert message in text and "\n" not in text
    print(text)


def test_broken_solver_message_names_the_state_and_the_fix():
    with pytest.raises(ConformanceError) as err:
        check_riemann_positivity(Unfloored())
    text = str(err.value)
    for part in ("left (rho, u, p) = (", "right = (", "gamma = 1.4", "random states",
                 "floor negative estimates at 0.0"):
        assert part in text, part
    check_riemann_sod(Unfloored())  # its Sod star state is as good as PVRS's: only positivity fails
    check_riemann_positivity(PVRS())


BROKEN_PLUGIN = '''
import numba
from framework.components import JitFunction, RiemannSolver
from framework.hookspecs import hookimpl


@numba.njit(cache=True)
def star(rho_l, u_l, p_l, rho_r, u_r, p_r, gamma):
    a = 0.5 * ((gamma * p_l / rho_l) ** 0.5 + (gamma * p_r / rho_r) ** 0.5)
    rho = 0.5 * (rho_l + rho_r)
    return 0.5 * (p_l + p_r) + 0.5 * (u_l - u_r) * rho * a, 0.5 * (u_l + u_r) + 0.5 * (p_l - p_r) / (rho * a)


class Broken(RiemannSolver):
    name = "broken"
    description = "PVRS without its pressure floor (deliberately broken, 2024)"

    def star_function(self):
        return JitFunction(star)


@hookimpl
def gsph_register(registry):
    registry.add_riemann_solver(Broken)
'''


def fake_distribution(site: Path, dist: str, module: str, body: str, entry_point: str) -> None:
    """A module plus its .dist-info in ``site``: real entry-point discovery without pip."""
    site.mkdir(exist_ok=True)
    (site / f"{module}.py").write_text(body)
    info = site / f"{module}-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {dist}\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(f"[gsph]\n{entry_point} = {module}\n")


def test_conformance_command_fails_on_an_installed_broken_solver(tmp_path):
    """`python -m framework.testing --name broken` reports the failure, one line, exit code 1."""
    site = tmp_path / "site"
    fake_distribution(site, "throwaway-broken", "throwaway_broken", BROKEN_PLUGIN, "riemann.broken")
    res = subprocess.run([sys.executable, "-m", "framework.testing", "--name", "broken", "-q",
                          "-k", "metadata or positivity or consistency"],
                         capture_output=True, text=True, cwd=tmp_path, timeout=600,
                         env={**_env(), "PYTHONPATH": f"{site}:{ROOT}", "COLUMNS": "1000"})
    out = res.stdout
    assert res.returncode == 1, out + res.stderr
    assert "1 failed, 2 passed" in out
    failed = [line for line in out.splitlines() if line.startswith("FAILED")]
    assert len(failed) == 1 and "test_positivity[broken]" in failed[0]
    assert "riemann 'broken' (throwaway-broken (throwaway_broken)) fails positivity: p_star = -" in failed[0]
    assert "Traceback" not in out


def test_pytest_option_runs_the_suite_from_anywhere(tmp_path):
    res = subprocess.run([sys.executable, "-m", "pytest", "--gsph-conformance", "--gsph-kind", "integrator",
                          "-k", "not sod_run", "-q", "-p", "no:cacheprovider"],
                         capture_output=True, text=True, cwd=tmp_path, timeout=600, env=_env())
    assert res.returncode == 0, res.stdout + res.stderr
    n = len(get_registry().names("integrator"))
    assert f"{3 * n} passed" in res.stdout  # each integrator x metadata, convergence, fixed particles
    res = subprocess.run([sys.executable, "-m", "framework.testing", "--name", "no-such-solver"],
                         capture_output=True, text=True, cwd=tmp_path, timeout=600, env=_env())
    assert res.returncode == 4
    assert "--gsph-name 'no-such-solver' matches no registered" in res.stderr and "hllc" in res.stderr


def _env() -> dict:
    import os

    return {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTEST_ADDOPTS")}


# -- the example plugin package ------------------------------------------------------------------

def test_example_plugin_installed_and_current():
    try:
        dist = importlib.metadata.distribution("gsph-lucy")
    except importlib.metadata.PackageNotFoundError:
        pytest.fail(f"the example plugin gsph-lucy is not installed: {INSTALL_HINT}", pytrace=False)
    installed = Path(dist.locate_file("gsph_lucy.py"))
    assert installed.read_text() == (EXAMPLE / "gsph_lucy.py").read_text(), (
        f"the installed gsph_lucy.py ({installed}) differs from docs/examples: {INSTALL_HINT}")
    assert "lucy" in {case.name for case in component_cases("kernel")}, INSTALL_HINT


def test_example_plugin_listed_with_description_and_origin(gsph):
    res = gsph("list")
    assert res.returncode == 0, res.stderr
    line = next((l for l in res.stdout.splitlines() if "lucy" in l), None)
    assert line is not None, f"gsph list does not show lucy: {INSTALL_HINT}"
    assert "Lucy quartic kernel, support 2h (Lucy 1977)" in line
    assert line.rstrip().endswith("[gsph-lucy (gsph_lucy)]")


def test_example_plugin_in_a_study():
    """A kernel comparison study: Lucy's kernel is as accurate as the cubic spline on Sod."""
    ds = framework.compare({
        "study": {"name": "kernels", "grid": 0, "particles": False},
        "base": {"problem": {"name": "sod", "n_particles": 200}, "method": "gsph-method2", "riemann": "hllc",
                 "run": {"snapshots": 1}},
        "matrix": {"kernel": ["cubic-spline", "lucy"]},
    })
    assert list(ds["kernel_name"].values) == ["cubic-spline", "lucy"]
    assert list(ds["status"].values) == ["completed", "completed"]
    cubic, lucy = (float(v) for v in ds["L1_density_weighted"].values)
    assert 0.0 < lucy < 0.02 and abs(lucy / cubic - 1) < 0.2
    runs = [__import__("json").loads(str(c)) for c in ds["config"].values]
    assert runs[1]["kernel"] == {"name": "lucy"}


def _wheel_without_isolation() -> bool:
    """Whether the environment's setuptools can build a wheel without fetching anything."""
    try:
        import setuptools
    except ImportError:
        return False
    version = tuple(int(p) for p in setuptools.__version__.split(".")[:2])
    if version >= (70, 1):
        return True
    try:
        import wheel  # noqa: F401
    except ImportError:
        return False
    return True


def test_install_then_uninstall_in_a_throwaway_venv(tmp_path):
    """pip install the example into a fresh venv (that sees this environment's packages
    except the example itself): `gsph list` shows it; pip uninstall: it is gone."""
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True, timeout=120)
    python = venv / "bin" / "python"
    site = Path(subprocess.run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                               capture_output=True, text=True, check=True).stdout.strip())
    shadow = tmp_path / "shadow"  # this environment's site-packages, minus the example plugin
    shadow.mkdir()
    here = Path(sysconfig.get_paths()["purelib"])
    for entry in here.iterdir():
        if not entry.name.lower().replace("-", "_").startswith("gsph_lucy"):
            (shadow / entry.name).symlink_to(entry)
    (site / "gsph-test-shadow.pth").write_text(f"{ROOT}\n{shadow}\n")
    source = tmp_path / "gsph-lucy"
    shutil.copytree(EXAMPLE, source, ignore=shutil.ignore_patterns("build", "*.egg-info", "__pycache__"))
    env = {**_env(), "PYTHONNOUSERSITE": "1"}
    env.pop("VIRTUAL_ENV", None)

    def listed() -> str:
        res = subprocess.run([str(python), "-m", "framework.cli", "list"], capture_output=True, text=True,
                             env=env, timeout=300)
        assert res.returncode == 0 and "cubic-spline" in res.stdout, res.stderr
        return next((l for l in res.stdout.splitlines() if "lucy" in l), "")

    assert listed() == ""
    install = [str(python), "-m", "pip", "install", "--quiet", "--no-deps", "--no-input", str(source)]
    if _wheel_without_isolation():
        install.insert(-1, "--no-build-isolation")
    res = subprocess.run(install, capture_output=True, text=True, env=env, timeout=600)
    assert res.returncode == 0, res.stdout + res.stderr
    assert (site / "gsph_lucy.py").exists()
    line = listed()
    assert "Lucy quartic kernel" in line and line.rstrip().endswith("[gsph-lucy (gsph_lucy)]")
    res = subprocess.run([str(python), "-m", "pip", "uninstall", "--yes", "gsph-lucy"],
                         capture_output=True, text=True, env=env, timeout=300)
    assert res.returncode == 0, res.stdout + res.stderr
    assert not (site / "gsph_lucy.py").exists()
    assert listed() == ""
