"""Registry: built-ins found in gsph's packages, third-party entry points, helpful errors."""

import importlib
import pkgutil
import sys
import warnings

import pytest

from framework import registry as registry_module
from framework.registry import (
    BUILTIN_ORIGIN,
    BUILTIN_PACKAGES,
    PluginWarning,
    Registry,
    UnknownComponentError,
    builtin_plugins,
    get_plugin_manager,
    get_registry,
)
from tests.conftest import ROOT


def _modules_with_hookimpls():
    """Every public module under the built-in packages that holds a hookimpl, found by importing them."""
    found = set()
    for package in BUILTIN_PACKAGES:
        for info in pkgutil.walk_packages(importlib.import_module(package).__path__, package + "."):
            if any(part.startswith("_") for part in info.name.split(".")):
                continue
            module = importlib.import_module(info.name)
            if any(getattr(value, "gsph_impl", None) is not None for value in vars(module).values()):
                found.add(info.name)
    return found


def test_every_builtin_module_is_registered_exactly_once():
    modules = builtin_plugins()
    assert len(modules) == len(set(modules))
    assert set(modules) == _modules_with_hookimpls()
    pm = get_plugin_manager()
    registered = [pm.get_name(plugin) for plugin in pm.get_plugins()]
    for module in modules:
        assert registered.count(module) == 1
        assert pm.get_plugin(module) is sys.modules[module]


def test_every_builtin_loads_and_registers():
    with warnings.catch_warnings():
        warnings.simplefilter("error", PluginWarning)
        get_registry.cache_clear()
        registry = get_registry()
    plugins = set()
    for kind in registry_module.KINDS:
        for name, cls in registry.items(kind):
            if cls.origin == BUILTIN_ORIGIN:
                assert registry.plugin(kind, name) == cls.__module__
                plugins.add(cls.__module__)
    assert plugins == set(builtin_plugins())


def test_a_package_init_with_a_hookimpl_is_a_plugin(tmp_path, monkeypatch):
    root = tmp_path / "throwaway_builtins"
    (root / "solver").mkdir(parents=True)
    (root / "__init__.py").write_text("")
    (root / "plain.py").write_text('"""@hookimpl in a docstring line is not a decorator."""\n')
    hook = "from framework.hookspecs import hookimpl\n\n@hookimpl\ndef gsph_register(registry):\n    pass\n"
    (root / "solver" / "__init__.py").write_text(hook)
    (root / "solver" / "helpers.py").write_text("")
    (root / "_private.py").write_text(hook)
    (root / "flat.py").write_text(hook.replace("@hookimpl", "@framework.hookspecs.hookimpl(tryfirst=True)"))
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(registry_module, "BUILTIN_PACKAGES", ("throwaway_builtins",))
    builtin_plugins.cache_clear()
    try:
        assert builtin_plugins() == ("throwaway_builtins.flat", "throwaway_builtins.solver")
        assert "throwaway_builtins.solver" not in sys.modules  # found without importing
    finally:
        builtin_plugins.cache_clear()


def test_an_entry_point_naming_a_builtin_module_is_not_registered_again(tmp_path, gsph):
    _fake_distribution(tmp_path, "throwaway-stale", "throwaway_stale", "")
    (tmp_path / "throwaway_stale-0.1.dist-info" / "entry_points.txt").write_text(
        "[gsph]\nkernel.cubic-spline = plugins.kernels.cubic_spline\n")
    res = gsph("list", env={"PYTHONPATH": f"{tmp_path}:{ROOT}"})
    assert res.returncode == 0, res.stderr
    assert "warning" not in res.stderr
    line = next(line for line in res.stdout.splitlines() if "cubic-spline" in line)
    assert line.endswith("[plugins.kernels.cubic_spline]")


def test_plugin_of_an_unknown_name_lists_valid_ones():
    with pytest.raises(UnknownComponentError, match="unknown riemann 'roe'; valid: exact, hll"):
        get_registry().plugin("riemann", "roe")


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
    assert "[plugins.kernels.cubic_spline]" in res.stdout and "[problems.sod]" in res.stdout  # built-ins: the module
    assert "[gsph]" not in res.stdout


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
