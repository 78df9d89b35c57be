"""Registry: built-ins as entry points, third-party discovery, helpful errors."""

import sys
import tomllib
import warnings

import pytest

from framework.registry import BUILTIN_PLUGINS, PluginWarning, Registry, UnknownComponentError, get_registry
from tests.conftest import ROOT


def test_builtins_are_the_pyproject_entry_points():
    eps = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["entry-points"]["gsph"]
    assert eps == BUILTIN_PLUGINS


def test_every_builtin_loads_and_registers():
    with warnings.catch_warnings():
        warnings.simplefilter("error", PluginWarning)
        get_registry.cache_clear()
        registry = get_registry()
    for ep, module in BUILTIN_PLUGINS.items():
        kind, name = ep.split(".", 1)
        assert registry.get(kind, name).__module__ == module


def test_unknown_name_lists_valid_ones():
    with pytest.raises(UnknownComponentError) as err:
        get_registry().get("kernel", "magic-kernel")
    assert "cubic-spline" in str(err.value) and "'magic-kernel'" in str(err.value)


def test_unknown_kind():
    with pytest.raises(UnknownComponentError, match="valid: kernel, riemann"):
        get_registry().names("solver")


def test_duplicate_name_warns_and_keeps_first():
    from plugins.kernels.cubic_spline import CubicSpline

    reg = Registry()
    reg.add(CubicSpline)
    impostor = type("Impostor", (CubicSpline,), {})
    with pytest.warns(PluginWarning, match="keeping"):
        reg.add(impostor)
    assert reg.get("kernel", "cubic-spline") is CubicSpline


PLUGIN = '''
from framework.components import Kernel
from framework.hookspecs import hookimpl
from plugins.kernels.cubic_spline import CubicSpline

class Wide(CubicSpline):
    name = "throwaway-wide"
    description = "Throwaway test kernel (a renamed cubic spline)"

@hookimpl
def gsph_register(registry):
    registry.add_kernel(Wide)
'''


def _fake_distribution(tmp_path, name, module, body):
    """A package plus .dist-info on sys.path: real entry-point discovery without pip."""
    (tmp_path / f"{module}.py").write_text(body)
    info = tmp_path / f"{module}-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(f"[gsph]\n{name} = {module}\n")


def test_entry_point_plugin_found_and_broken_one_warns(tmp_path, gsph):
    _fake_distribution(tmp_path, "throwaway-good", "throwaway_good", PLUGIN)
    _fake_distribution(tmp_path, "throwaway-broken", "throwaway_broken", "import does_not_exist_anywhere\n")
    env = {"PYTHONPATH": f"{tmp_path}:{ROOT}"}
    res = gsph("list", env=env)
    assert res.returncode == 0, res.stderr
    assert "throwaway-wide" in res.stdout and "Throwaway test kernel" in res.stdout
    assert "[throwaway-good" in res.stdout  # origin names the plugin
    assert "throwaway-broken" in res.stderr and "failed to load" in res.stderr
    assert "Traceback" not in res.stderr
    res = gsph("list", env={**env, "GSPH_DISABLE_PLUGIN_AUTOLOAD": "1"})
    assert "throwaway-wide" not in res.stdout and "throwaway-broken" not in res.stderr
    assert "cubic-spline" in res.stdout


def test_import_and_list_compile_nothing(tmp_path, gsph):
    """`import framework` + `gsph list` must not compile or load numba code."""
    code = (
        "import sys, numba.core.registry as r\n"
        "from framework.cli import main\n"
        "main(['list'])\n"
        "from numba.core.dispatcher import Dispatcher\n"
        "compiled = [f'{m.__name__}.{k}' for m in list(sys.modules.values()) if m and m.__name__.split('.')[0]"
        " in ('framework','plugins','problems') for k, v in vars(m).items() if isinstance(v, Dispatcher)"
        " and v.signatures]\n"
        "assert not compiled, compiled\n"
        "heavy = [m for m in ('xarray', 'matplotlib', 'dask', 'netCDF4') if m in sys.modules]\n"
        "assert not heavy, heavy\n"
    )
    import subprocess

    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert res.returncode == 0, res.stderr
