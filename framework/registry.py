"""The component registry: built-in plugins first, then entry points (group ``gsph``).

Like pytest, gsph's own components are plugins registered from a tuple of modules
(``BUILTIN_PLUGINS``, the same modules its ``pyproject.toml`` lists as entry points),
then third-party entry points are loaded unless ``GSPH_DISABLE_PLUGIN_AUTOLOAD=1``.
A plugin that fails to import or to register is a warning naming it, never a crash.
"""

from __future__ import annotations

import functools
import importlib
import os
import warnings
from importlib.metadata import entry_points

import pluggy

from framework import hookspecs
from framework.components import KINDS, Component

ENTRY_POINT_GROUP = "gsph"

#: entry-point name -> module, exactly as in pyproject.toml's [project.entry-points.gsph]
BUILTIN_PLUGINS = {
    "kernel.cubic-spline": "plugins.kernels.cubic_spline",
    "riemann.exact": "plugins.riemann.exact",
    "riemann.hllc": "plugins.riemann.hllc",
    "riemann.hll": "plugins.riemann.hll",
    "riemann.two-shock": "plugins.riemann.two_shock",
    "riemann.pvrs": "plugins.riemann.pvrs",
    "riemann.trrs": "plugins.riemann.trrs",
    "method.av-sph": "plugins.methods.av_sph",
    "method.gsph-method1": "plugins.methods.gsph.method1",
    "method.gsph-method2": "plugins.methods.gsph.method2",
    "method.gsph-pairwise": "plugins.methods.gsph.pairwise",
    "integrator.euler": "plugins.integrators.euler",
    "integrator.predictor-corrector": "plugins.integrators.predictor_corrector",
    "problem.sod": "problems.sod",
    "problem.sod-2d": "problems.sod_2d",
    "problem.uniform": "problems.uniform",
    "problem.black-hole": "problems.black_hole",
    "problem.gresho": "problems.gresho",
}


class PluginWarning(UserWarning):
    """A plugin could not be loaded or registered; the others still work."""


class UnknownComponentError(KeyError):
    """A component name that no plugin registered."""

    def __str__(self) -> str:  # KeyError would quote the message
        return self.args[0]


class Registry:
    """Components by kind and config name; filled through ``gsph_register`` hooks."""

    def __init__(self):
        self._components: dict[str, dict[str, type[Component]]] = {k: {} for k in KINDS}
        self._origin = "gsph"

    def add(self, cls: type[Component]) -> None:
        kind, name = cls.kind, cls.name
        if kind not in self._components:
            raise ValueError(f"{cls.__qualname__}.kind is {kind!r}; expected one of {KINDS}")
        if not name:
            raise ValueError(f"{cls.__qualname__} has no `name`")
        existing = self._components[kind].get(name)
        if existing is not None and existing is not cls:
            warnings.warn(f"{kind} {name!r} is registered by both {existing.origin!r} and "
                          f"{self._origin!r}; keeping {existing.origin!r}", PluginWarning, stacklevel=2)
            return
        cls.origin = self._origin
        self._components[kind][name] = cls

    def add_kernel(self, cls):
        self._add_kind("kernel", cls)

    def add_riemann_solver(self, cls):
        self._add_kind("riemann", cls)

    def add_method(self, cls):
        self._add_kind("method", cls)

    def add_integrator(self, cls):
        self._add_kind("integrator", cls)

    def add_problem(self, cls):
        self._add_kind("problem", cls)

    def _add_kind(self, kind: str, cls) -> None:
        if cls.kind != kind:
            raise ValueError(f"{cls.__qualname__} is a {cls.kind!r} component, not a {kind!r}")
        self.add(cls)

    def names(self, kind: str) -> list[str]:
        self._check_kind(kind)
        return sorted(self._components[kind])

    def get(self, kind: str, name: str) -> type[Component]:
        self._check_kind(kind)
        try:
            return self._components[kind][name]
        except KeyError:
            valid = ", ".join(self.names(kind)) or "(none registered)"
            raise UnknownComponentError(
                f"unknown {kind} {name!r}; valid: {valid} "
                f"(third-party components install as packages with a '{ENTRY_POINT_GROUP}' entry point)"
            ) from None

    def items(self, kind: str):
        self._check_kind(kind)
        return sorted(self._components[kind].items())

    @staticmethod
    def _check_kind(kind: str) -> None:
        if kind not in KINDS:
            raise UnknownComponentError(f"unknown component kind {kind!r}; valid: {', '.join(KINDS)}")


def plugin_manager() -> tuple[pluggy.PluginManager, dict[str, str]]:
    """Built-ins, then (unless disabled) entry points; failures become warnings.

    Returns the manager and each plugin's origin ("gsph" or "distribution (module)").
    """
    pm = pluggy.PluginManager("gsph")
    pm.add_hookspecs(hookspecs)
    origins = {}
    for name, module in BUILTIN_PLUGINS.items():
        _register(pm, name, lambda module=module: importlib.import_module(module), module)
        origins[name] = "gsph"
    if os.environ.get("GSPH_DISABLE_PLUGIN_AUTOLOAD", "") not in ("1", "true", "yes"):
        for ep in entry_points(group=ENTRY_POINT_GROUP):
            if pm.get_plugin(ep.name) is None and not pm.is_blocked(ep.name):
                _register(pm, ep.name, ep.load, ep.value)
                dist = getattr(ep, "dist", None)
                origins[ep.name] = f"{dist.name if dist else ep.name} ({ep.value})"
    pm.check_pending()
    return pm, origins


def _register(pm: pluggy.PluginManager, name: str, load, where: str) -> None:
    try:
        pm.register(load(), name=name)
    except Exception as exc:  # a broken plugin must not break the others
        warnings.warn(f"gsph plugin {name!r} ({where}) failed to load: {type(exc).__name__}: {exc}",
                      PluginWarning, stacklevel=3)


@functools.cache
def _loaded() -> tuple[pluggy.PluginManager, dict[str, str]]:
    return plugin_manager()


def get_plugin_manager() -> pluggy.PluginManager:
    """The process-wide plugin manager (its ``hook`` calls every plugin's hooks)."""
    return _loaded()[0]


@functools.cache
def get_registry() -> Registry:
    registry = Registry()
    pm, origins = _loaded()
    for impl in pm.hook.gsph_register.get_hookimpls():
        registry._origin = origins.get(impl.plugin_name, impl.plugin_name)
        try:
            impl.function(registry=registry)
        except Exception as exc:
            warnings.warn(f"gsph plugin {impl.plugin_name!r} failed to register: "
                          f"{type(exc).__name__}: {exc}", PluginWarning, stacklevel=2)
    registry._origin = "gsph"
    return registry


def get_component(kind: str, name: str) -> type[Component]:
    """The component class registered as ``name`` of ``kind``."""
    return get_registry().get(kind, name)


def component_names(kind: str) -> list[str]:
    return get_registry().names(kind)
