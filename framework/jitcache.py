"""Key numba's disk cache on every project module a cached function depends on, and rebuild unreadable entries.

numba checks a cached function against a hash of the one file that defines it, so an
edit to a jitted helper in another module (a ``git checkout``, a plugin update) left
the caller's old machine code in use. :func:`install` (run as soon as numba is imported
once :mod:`framework.codegen` is, see :func:`install_with_numba`, i.e. before any component
module defines its jitted functions; importing gsph does not import numba) puts a
locator in front of numba's that keeps numba's cache folder but stamps each entry with
:func:`sources_hash` of the defining module: its file and, transitively, every module
it imports at module level from gsph's packages (``framework``, ``plugins``,
``problems``) or from its own top-level package (a plugin's). Standard-library and
third-party modules (numpy, numba, ...) are not followed. A cache file that cannot be
read (truncated, garbage) is reported in a :class:`CacheWarning` naming it, deleted,
and compiled again; numba writes its files atomically (a sibling, then ``os.replace``).
A cache folder that cannot be written (a full disk, a quota) is reported once
(:func:`unwritable`) and the run goes on uncached.
"""

from __future__ import annotations

import ast
import errno
import hashlib
import importlib.machinery
import os
import sys
import warnings
from collections.abc import Iterable
from pathlib import Path

#: gsph's own top-level packages: followed from every module
PROJECT_PACKAGES = ("framework", "plugins", "problems")

_imports: dict[tuple, tuple[tuple[int, str, tuple[str, ...]], ...]] = {}
_digests: dict[tuple, str] = {}
_files: dict[str, str | None] = {}


class CacheWarning(UserWarning):
    """A compiled-cache file was unreadable (deleted, being rebuilt) or could not be written."""


_unwritable: list[str] = []


def unwritable(path: str | os.PathLike, exc: OSError) -> None:
    """Warn (once per process) that the compiled cache cannot be written at ``path``."""
    if not _unwritable:
        code = exc.errno
        cause = f"{os.strerror(code)} ({errno.errorcode.get(code, code)})" if code else str(exc)
        warnings.warn(f"cannot write the compiled cache {path}: {cause}; running uncached "
                      "(compiling again in every process)", CacheWarning, stacklevel=3)
    _unwritable.append(str(path))


def sources_hash(modules: Iterable[tuple[str, str]]) -> str:
    """Hash of the source files of ``modules`` (``(name, file)`` pairs) and of the modules
    they import, transitively, from gsph's packages or from their own top-level package."""
    found: dict[str, str] = {}
    for name, file in modules:
        found.update(_closure(name, file))
    h = hashlib.sha256()
    for name in sorted(found):  # names and contents, not paths: a moved cache stays valid
        h.update(f"{name} {_digest(found[name])}\n".encode())
    return h.hexdigest()[:16]


def _closure(name: str, file: str) -> dict[str, str]:
    """Module name -> file for ``name`` and the modules it imports, transitively."""
    allowed = set(PROJECT_PACKAGES) | {name.partition(".")[0]}
    seen, todo = {name: file}, [(name, file)]
    while todo:
        name, file = todo.pop()
        package = name if Path(file).name == "__init__.py" else name.rpartition(".")[0]
        for target in _imported_modules(file, package):
            if target in seen or target.partition(".")[0] not in allowed:
                continue
            found = _module_file(target)
            if found is not None:
                seen[target] = found
                todo.append((target, found))
    return seen


def _stat_key(file: str) -> tuple:
    st = os.stat(file)
    return file, st.st_mtime_ns, st.st_size


def _digest(file: str) -> str:
    key = _stat_key(file)
    if key not in _digests:
        _digests[key] = hashlib.sha256(Path(file).read_bytes()).hexdigest()
    return _digests[key]


def _imported_modules(file: str, package: str) -> list[str]:
    """Absolute names of the modules ``file`` imports at module level (for ``from m import
    a``: ``m`` and ``m.a``, which may be a submodule)."""
    key = _stat_key(file)
    if key not in _imports:
        found = []
        pending = list(ast.parse(Path(file).read_bytes(), file).body)
        while pending:
            node = pending.pop()
            if isinstance(node, ast.Import):
                found += [(0, alias.name, ()) for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                found.append((node.level, node.module or "", tuple(a.name for a in node.names)))
            elif isinstance(node, (ast.If, ast.Try, ast.With)):  # module-level blocks, not functions
                for field in ("body", "orelse", "finalbody", "handlers"):
                    pending += getattr(node, field, [])
            elif isinstance(node, ast.ExceptHandler):
                pending += node.body
        _imports[key] = tuple(found)
    names = []
    for level, module, attrs in _imports[key]:
        if level:
            base = package.split(".")[: len(package.split(".")) - level + 1]
            module = ".".join(base + ([module] if module else []))
        names.append(module)
        names += [f"{module}.{a}" for a in attrs if a != "*"]
    return names


def _module_file(name: str) -> str | None:
    """The source file of module ``name``, found without importing it (None if there is none)."""
    if name not in _files:
        module = sys.modules.get(name)
        file = getattr(module, "__file__", None) if module is not None else None
        if file is None:
            path, spec = None, None
            parts = name.split(".")
            for i in range(len(parts)):
                spec = importlib.machinery.PathFinder.find_spec(".".join(parts[: i + 1]), path)
                if spec is None or (i + 1 < len(parts) and not spec.submodule_search_locations):
                    spec = None
                    break
                path = spec.submodule_search_locations
            file = spec.origin if spec is not None else None
        _files[name] = file if file and file.endswith(".py") and os.path.isfile(file) else None
    return _files[name]


class _InstallAfterNumba:
    """A meta-path finder that lets numba's import run and then calls :func:`install`."""

    def find_spec(self, name, path=None, target=None):
        if name != "numba":
            return None
        sys.meta_path.remove(self)
        spec = importlib.machinery.PathFinder.find_spec(name, path)
        if spec is None or spec.loader is None:
            return spec
        exec_module = spec.loader.exec_module

        def exec_and_install(module):
            exec_module(module)
            install()

        spec.loader.exec_module = exec_and_install
        return spec


def install_with_numba() -> None:
    """:func:`install` now if numba is loaded, else right after its import (numba stays lazy)."""
    if "numba" in sys.modules:
        install()
    elif not any(isinstance(f, _InstallAfterNumba) for f in sys.meta_path):
        sys.meta_path.insert(0, _InstallAfterNumba())


def install() -> None:
    """Put the sources-hash locator first and the unreadable-file recovery into numba's cache (once)."""
    from numba.core import caching  # noqa: PLC0415 (numba is heavy; imported with the loops only)

    locators = caching.CacheImpl._locator_classes  # noqa: SLF001
    if locators and getattr(locators[0], "gsph", False):
        return

    class SourcesLocator(caching._CacheLocator):  # noqa: SLF001
        """numba's own locator for the function, stamped with :func:`sources_hash`."""

        gsph = True
        defaults = tuple(locators)

        def __init__(self, inner, stamp):
            self._inner, self._stamp = inner, stamp

        def ensure_cache_path(self):
            self._inner.ensure_cache_path()

        def get_cache_path(self):
            return self._inner.get_cache_path()

        def get_disambiguator(self):
            return self._inner.get_disambiguator()

        def get_source_stamp(self):
            return self._stamp

        @classmethod
        def from_function(cls, py_func, py_file):
            for other in cls.defaults:
                inner = other.from_function(py_func, py_file)
                if inner is not None:
                    break
            else:
                return None
            if not (py_file.endswith(".py") and os.path.isfile(py_file)):
                return inner
            return cls(inner, sources_hash([(py_func.__module__ or "__main__", py_file)]))

    locators.insert(0, SourcesLocator)
    files = caching.IndexDataCacheFile
    load_index, load_data = files._load_index, files._load_data  # noqa: SLF001

    def _load_index(self):
        try:
            return load_index(self)
        except Exception as exc:  # noqa: BLE001 (any unreadable index is rebuilt)
            _discard(self._index_path, exc)
            return {}

    def _load_data(self, name):
        try:
            return load_data(self, name)
        except OSError:
            raise
        except Exception as exc:  # noqa: BLE001 (any unreadable entry is compiled again)
            _discard(self._data_path(name), exc)
            return None

    files._load_index, files._load_data = _load_index, _load_data  # noqa: SLF001
    save_overload = caching.Cache.save_overload

    def _save_overload(self, sig, data):
        try:
            save_overload(self, sig, data)
        except OSError as exc:  # numba removed its temporary file
            unwritable(self._cache_path, exc)

    caching.Cache.save_overload = _save_overload


def _discard(path: str | os.PathLike, exc: BaseException) -> None:
    """Warn about an unreadable cache file and delete it."""
    warnings.warn(f"unreadable compiled-cache file {path} ({type(exc).__name__}: {exc}); "
                  "deleted, compiling again", CacheWarning, stacklevel=3)
    Path(path).unlink(missing_ok=True)
