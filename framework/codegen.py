"""Compose hot loops from components as small generated modules that numba caches.

numba's disk cache reloads a jitted function in a new process only when the jitted
functions it calls are *module globals* (closures and dispatcher arguments are
compiled again each time; docs/performance.md). So a loop is written once as a
plain Python function whose component calls use placeholder globals (``W``, ``DW``,
``STAR``, ...), and :func:`bind` writes one module per combination, e.g.::

    from plugins.kernels.cubic_spline import w_1d as W
    from plugins.riemann.hllc import star as STAR
    @numba.njit(cache=True, parallel=True, error_model="numpy")
    def derivatives(...): <the loop's source>

into the cache folder (``$GSPH_CACHE_DIR``, default ``~/.cache/gsph/jit``). Its file
name is a hash of its text, which embeds :func:`framework.jitcache.sources_hash` of the
loops' and the bound components' modules (their files and every gsph or same-package
module they import, transitively), so an edited component or helper never loads a
stale compiled loop; numba's own cache entries carry the same kind of stamp. A
generated file whose text is not what it should be (truncated, edited) is reported,
written again and reloaded. Where the folder cannot be written, the module is compiled
from its text without caching (:func:`framework.jitcache.unwritable` warns once).
"""

from __future__ import annotations

import builtins
import dis
import hashlib
import importlib.util
import inspect
import os
import re
import sys
import tempfile
import textwrap
import types
import warnings
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from framework import jitcache

jitcache.install_with_numba()

_loaded: dict[str, types.ModuleType] = {}
_bound: dict[tuple, types.ModuleType] = {}


@dataclass(frozen=True)
class JitFunction:
    """A module-level numba function, plus compile-time constants appended to its
    arguments when it is bound into a generated loop.

    ``JitFunction(star_iterated, (3,))`` binds ``STAR(a, ..., g)`` to
    ``star_iterated(a, ..., g, 3)``.
    """

    function: Any
    constants: tuple = ()


class Placeholder:
    """A global that :func:`bind` replaces by a component's numba function."""

    def __init__(self, name: str):
        self.name = name

    def __call__(self, *args):
        raise RuntimeError(f"{self.name} is bound per combination by framework.codegen.bind; "
                           "call the generated loop instead")


# Placeholders used by the built-in loops (imported there only so linters see them).
W = Placeholder("W")
DW = Placeholder("DW")
STAR = Placeholder("STAR")


def cache_dir() -> Path:
    path = Path(os.environ.get("GSPH_CACHE_DIR", Path.home() / ".cache" / "gsph" / "jit"))
    path.mkdir(parents=True, exist_ok=True)
    return path


def bind(key: str, functions: Iterable[Callable], bindings: dict[str, Any],
         parallel: bool = True) -> types.ModuleType:
    """Return a module holding ``functions`` compiled with ``bindings`` as globals.

    ``bindings`` maps a placeholder name to a :class:`JitFunction` (or a numba
    dispatcher) or to a compile-time constant (int, float, bool, str).
    """
    functions = tuple(functions)
    memo = (key, functions, tuple(sorted((k, _binding_id(v)) for k, v in bindings.items())), parallel)
    if memo in _bound:
        return _bound[memo]
    text = _module_text(key, functions, bindings, parallel)
    digest = hashlib.sha256(text.encode()).hexdigest()[:16]
    stem = re.sub(r"[^0-9A-Za-z]+", "_", key).strip("_")[:80] + "_" + digest
    if stem in _loaded:
        _bound[memo] = _loaded[stem]
        return _loaded[stem]
    name = f"gsph_jit.{stem}"
    try:
        path = cache_dir() / f"{stem}.py"
        if not path.exists():
            _write(path, text)
        elif path.read_bytes() != text.encode():
            warnings.warn(f"generated module {path} does not hold its expected text (truncated or edited); "
                          "writing it again", jitcache.CacheWarning, stacklevel=2)
            _write(path, text)
    except OSError as exc:
        jitcache.unwritable(os.environ.get("GSPH_CACHE_DIR", "~/.cache/gsph/jit"), exc)
        module = types.ModuleType(name)
        sys.modules[name] = module
        exec(compile(text.replace("cache=True", "cache=False"), f"<{name}>", "exec"), module.__dict__)  # noqa: S102
    else:
        spec = importlib.util.spec_from_file_location(name, path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        spec.loader.exec_module(module)
    _loaded[stem] = _bound[memo] = module
    return module


def _write(path: Path, text: str) -> None:
    """Write atomically: a sibling temporary file renamed over ``path`` (none left on failure)."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _binding_id(value):
    if isinstance(value, JitFunction):
        return (id(value.function), value.constants)
    return value if isinstance(value, (bool, int, float, str)) else id(value)


def _module_text(key: str, functions: tuple[Callable, ...], bindings: dict[str, Any],
                 parallel: bool) -> str:
    generated = {f.__name__ for f in functions}
    imports: dict[str, str] = {}
    body: list[str] = []
    depends: set[tuple[str, str]] = {(__name__, __file__)}
    for f in functions:
        depends.add((f.__module__, inspect.getsourcefile(f)))
        for name in sorted(_global_names(f.__code__)):
            if name in bindings or name in generated or name in imports:
                continue
            if name in f.__globals__:
                obj = f.__globals__[name]
                if isinstance(obj, types.ModuleType):
                    imports[name] = f"import {obj.__name__} as {name}"
                else:
                    imports[name] = f"from {f.__module__} import {name}"
            elif not hasattr(builtins, name):
                raise NameError(f"loop {f.__qualname__} uses {name!r}, which is neither a global "
                                f"of {f.__module__} nor bound ({sorted(bindings)})")
        decorator = f"@numba.njit(cache=True, parallel={parallel}, error_model='numpy')"
        body.append(decorator + "\n" + textwrap.dedent(inspect.getsource(f)))
    binds: list[str] = []
    for name, value in sorted(bindings.items()):
        if isinstance(value, (bool, int, float, str)):
            binds.append(f"{name} = {value!r}")
            continue
        jf = value if isinstance(value, JitFunction) else JitFunction(value)
        py = getattr(jf.function, "py_func", jf.function)
        module, attr = py.__module__, py.__name__
        depends.add((module, inspect.getsourcefile(py)))
        if getattr(sys.modules.get(module), attr, None) is not jf.function:
            raise ValueError(f"{name} must be bound to a module-level numba function; "
                             f"{module}.{attr} is not it (closures cannot be cached)")
        if not jf.constants:
            binds.append(f"from {module} import {attr} as {name}")
            continue
        n_args = len(inspect.signature(py).parameters) - len(jf.constants)
        args = ", ".join(f"a{i}" for i in range(n_args))
        consts = ", ".join(repr(c) for c in jf.constants)
        binds.append(f"from {module} import {attr} as _{name}_impl\n"
                     f"@numba.njit(cache=True, inline='always')\n"
                     f"def {name}({args}):\n    return _{name}_impl({args}, {consts})")
    header = (f"# generated by framework.codegen for {key!r}; do not edit\n"
              f"# sources: {_sources_hash(depends)}\n"
              "import numba\n")
    return header + "\n".join(sorted(imports.values()) + binds) + "\n\n\n" + "\n\n".join(body)


def _global_names(code: types.CodeType) -> set[str]:
    names = {ins.argval for ins in dis.get_instructions(code) if ins.opname == "LOAD_GLOBAL"}
    for const in code.co_consts:
        if isinstance(const, types.CodeType):
            names |= _global_names(const)
    return names


def _sources_hash(depends: set[tuple[str, str]]) -> str:
    """:func:`framework.jitcache.sources_hash` of the modules a generated module depends on,
    with the numba version."""
    import numba  # noqa: PLC0415

    return hashlib.sha256(f"{numba.__version__} {jitcache.sources_hash(depends)}".encode()).hexdigest()[:16]
