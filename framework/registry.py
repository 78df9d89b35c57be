"""The component registry: built-in plugins found in gsph's packages, then entry points.

Like pytest, gsph's own components are plugins: every public module (or package
``__init__``) under ``plugins/`` and ``problems/`` whose source defines a ``@hookimpl``
is one, registered under its module name. Third-party plugins come from the entry-point
group ``gsph`` unless ``GSPH_DISABLE_PLUGIN_AUTOLOAD=1``; one module may back several
entry points (one per component) and is registered once. A plugin that fails to import or
to register is a one-line warning naming it, never a crash.
"""

from __future__ import annotations

import functools
import importlib
import importlib.util
import os
import pkgutil
import re
import warnings
from importlib.metadata import entry_points

import pluggy

from framework import hookspecs
from framework.components import KINDS, Component

ENTRY_POINT_GROUP = "gsph"

#: the packages whose modules are the built-in plugins
BUILTIN_PACKAGES = ("plugins", "problems")

#: origin of the components of built-in plugins (third-party ones: "distribution (module)")
BUILTIN_ORIGIN = "gsph"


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
        self._plugins: dict[str, dict[str, str]] = {k: {} for k in KINDS}
        self._origin = BUILTIN_ORIGIN
        self._plugin = ""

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
        self._plugins[kind][name] = self._plugin or cls.__module__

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
        except (KeyError, TypeError):  # TypeError: a name that is no string (a list, a table)
            valid = ", ".join(self.names(kind)) or "(none registered)"
            raise UnknownComponentError(
                f"unknown {kind} {name!r}; valid: {valid} "
                f"(third-party components install as packages with a '{ENTRY_POINT_GROUP}' entry point)"
            ) from None

    def items(self, kind: str):
        self._check_kind(kind)
        return sorted(self._components[kind].items())

    def plugin(self, kind: str, name: str) -> str:
        """The plugin that registered ``name``: its module for a built-in, else
        "distribution (module)"."""
        self.get(kind, name)
        return self._plugins[kind][name]

    @staticmethod
    def _check_kind(kind: str) -> None:
        if kind not in KINDS:
            raise UnknownComponentError(f"unknown component kind {kind!r}; valid: {', '.join(KINDS)}")


def plugin_manager() -> tuple[pluggy.PluginManager, dict[str, str]]:
    """Built-ins, then (unless disabled) entry points; failures become warnings.

    Returns the manager and each plugin's label: its module for a built-in, else
    "distribution (module)".
    """
    pm = pluggy.PluginManager("gsph")
    pm.add_hookspecs(hookspecs)
    labels = {}
    builtins = builtin_plugins()
    for module in builtins:
        _register(pm, module, lambda module=module: importlib.import_module(module), f"module {module!r}")
        labels[module] = module
    if os.environ.get("GSPH_DISABLE_PLUGIN_AUTOLOAD", "") not in ("1", "true", "yes"):
        for ep in entry_points(group=ENTRY_POINT_GROUP):
            if ep.value in builtins or pm.get_plugin(ep.name) is not None or pm.is_blocked(ep.name):
                continue
            dist = getattr(ep, "dist", None)
            label = f"{dist.name if dist else ep.name} ({ep.value})"
            if _register(pm, ep.name, ep.load, f"entry point {ep.name!r} of {label}"):
                labels[ep.name] = label
    pm.check_pending()
    return pm, labels


@functools.cache
def builtin_plugins() -> tuple[str, ...]:
    """The modules under :data:`BUILTIN_PACKAGES` that define hookimpls, in walk order.

    Found from the files alone, like ``pkgutil.walk_packages`` but without importing
    anything; private ``_x`` modules and packages are skipped. A package is a plugin
    when its ``__init__`` defines the hookimpls.
    """
    found = []
    for package in BUILTIN_PACKAGES:
        spec = importlib.util.find_spec(package)
        found += [name for name, path in _walk(spec.submodule_search_locations, package + ".")
                  if _defines_hookimpl(path)]
    return tuple(found)


def _walk(paths, prefix: str):
    """(module name, source file) of each public module under ``paths``, recursively."""
    for info in pkgutil.iter_modules(paths, prefix):
        if info.name.rpartition(".")[2].startswith("_"):
            continue
        spec = info.module_finder.find_spec(info.name)
        if spec is None or not spec.origin or not spec.origin.endswith(".py"):
            continue
        yield info.name, spec.origin
        if info.ispkg:
            yield from _walk(spec.submodule_search_locations, info.name + ".")


def _defines_hookimpl(path: str) -> bool:
    """Whether a line of the module at ``path`` decorates with ``hookimpl`` (bare, as an
    attribute or called); a regular expression, since parsing every module is slow."""
    with open(path, encoding="utf-8") as fh:
        return _HOOKIMPL.search(fh.read()) is not None


_HOOKIMPL = re.compile(r"^[ \t]*@(?:\w+\.)*hookimpl\b", re.MULTILINE)


def _register(pm: pluggy.PluginManager, name: str, load, where: str) -> bool:
    """Load and register one plugin; False if it is already registered (under another entry
    point) or failed, which is one :class:`PluginWarning` line."""
    try:
        plugin = load()
        if pm.is_registered(plugin):
            return False
        pm.register(plugin, name=name)
        return True
    except Exception as exc:  # noqa: BLE001 - a broken plugin must not break the others
        warnings.warn(f"gsph plugin {where} failed to load: {type(exc).__name__}: {_first_line(exc)}",
                      PluginWarning, stacklevel=3)
        return False


def _first_line(exc: Exception, limit: int = 200) -> str:
    """An exception's message cut to its first line and ``limit`` characters (pluggy's
    messages carry the plugin manager's repr)."""
    lines = str(exc).strip().splitlines()
    text = lines[0] if lines else ""
    return text if len(text) <= limit else text[: limit - 3] + "..."


@functools.cache
def _loaded() -> tuple[pluggy.PluginManager, dict[str, str]]:
    return plugin_manager()


def get_plugin_manager() -> pluggy.PluginManager:
    """The process-wide plugin manager (its ``hook`` calls every plugin's hooks)."""
    return _loaded()[0]


@functools.cache
def get_registry() -> Registry:
    registry = Registry()
    pm, labels = _loaded()
    builtins = set(builtin_plugins())
    for impl in pm.hook.gsph_register.get_hookimpls():
        registry._plugin = labels.get(impl.plugin_name, impl.plugin_name)
        registry._origin = BUILTIN_ORIGIN if impl.plugin_name in builtins else registry._plugin
        try:
            impl.function(registry=registry)
        except Exception as exc:  # noqa: BLE001 - a plugin whose registration fails must not break the others
            warnings.warn(f"gsph plugin {registry._plugin!r} failed to register: "
                          f"{type(exc).__name__}: {_first_line(exc)}", PluginWarning, stacklevel=2)
    registry._origin, registry._plugin = BUILTIN_ORIGIN, ""
    return registry


def get_component(kind: str, name: str) -> type[Component]:
    """The component class registered as ``name`` of ``kind``."""
    return get_registry().get(kind, name)


def component_names(kind: str) -> list[str]:
    return get_registry().names(kind)
