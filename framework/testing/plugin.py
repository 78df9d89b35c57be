"""gsph's pytest plugin: component fixtures over the registry, and the conformance suite.

pytest loads this module through gsph's ``pytest11`` entry point whenever gsph is
installed, so any test suite (gsph's own, or a plugin package's) can use:

Fixtures (session-scoped; one parameter per registered component, test id = its name)
    ``kernel``, ``riemann_solver``, ``method``, ``integrator``, ``problem``: an instance
    of the component with its default ``Params``. Marked ``@pytest.mark.gsph_variants``,
    a test also runs over parameter variants: each other value of each ``Literal``
    parameter, one at a time (``hllc[wave_speeds=davis]``), plus
    ``gsph_variants(extra={"two-shock": [{"iterations": 0}]})``.
    A test that parametrizes one of these names itself keeps its own values.

Conformance suite (the ``Test*Conformance`` classes below; docs/plugins.md)
    ``python -m framework.testing [--kind KIND] [--name NAME] [pytest options]``
    ``pytest --gsph-conformance [--gsph-kind KIND] [--gsph-name NAME]``
    Every check is also a plain function ``check_<kind>_<property>(component)`` that
    raises :class:`ConformanceError` with a one-line message naming the component, the
    property and the first offending input.

Module imports stay light (pytest imports this plugin in every session): numpy, scipy
and the registry are imported by the functions that need them.
"""

from __future__ import annotations

import argparse
import fnmatch
import math
import os
import re
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

from framework.components import KINDS

#: fixture name -> component kind
FIXTURES = {"kernel": "kernel", "riemann_solver": "riemann", "method": "method",
            "integrator": "integrator", "problem": "problem"}

#: the partners a component is paired with in the run checks: each method with one
#: solver, each solver, kernel and integrator with one method (one numba compile each)
PAIRING = {"method": "gsph-method2", "riemann": "hllc", "kernel": "cubic-spline", "integrator": "euler"}
#: the short Sod run of the run checks: the paper's tube at low resolution
SOD_RUN = {"name": "sod", "preset": "paper", "n_particles": 100}
#: bounds on its volume-weighted L1 errors at t = 6.081 (the built-ins reach at most
#: about half of each) and on the relative energy drift
SOD_BOUNDS = {"L1_density_weighted": 0.04, "L1_velocity_weighted": 0.06,
              "L1_pressure_weighted": 0.04, "energy_drift": 0.01}
#: lattice of the uniform-state run per dimension
UNIFORM_LATTICE = {1: 16, 2: 8}
UNIFORM_TOLERANCE = 1e-10
GAMMAS = (1.4, 5.0 / 3.0, 1.1, 3.0)


class ConformanceError(AssertionError):
    """A component breaks the gsph contract; the message says which part and where."""


# -- selecting components ------------------------------------------------------------------------

@dataclass(frozen=True)
class Case:
    """One component with one set of parameters (only the non-default ones)."""

    kind: str
    name: str
    params: tuple = ()

    @property
    def id(self) -> str:
        if not self.params:
            return self.name
        return f"{self.name}[{','.join(f'{k}={v}' for k, v in self.params)}]"

    def instantiate(self):
        from framework.registry import get_component  # noqa: PLC0415

        cls = get_component(self.kind, self.name)
        return cls(dict(self.params))


def parameter_variants(cls) -> list[dict]:
    """Each non-default value of each ``Literal`` parameter of ``cls.Params`` (optional ones
    included), one at a time."""
    from typing import Literal, get_args, get_origin  # noqa: PLC0415

    out = []
    for field, info in cls.Params.model_fields.items():
        options = [info.annotation, *get_args(info.annotation)]
        literal = next((a for a in options if get_origin(a) is Literal), None)
        if literal is not None:
            out += [{field: value} for value in get_args(literal) if value != info.default]
    return out


def component_cases(kind: str, variants: bool = False, extra: dict | None = None,
                    kinds: list[str] | None = None, names: list[str] | None = None) -> list[Case]:
    """The cases of every registered component of ``kind``, filtered by ``kinds`` and by
    ``names`` (shell patterns), with parameter variants if ``variants``."""
    from framework.registry import get_registry  # noqa: PLC0415

    if kinds and kind not in kinds:
        return []
    cases = []
    for name, cls in get_registry().items(kind):
        if names and not any(fnmatch.fnmatchcase(name, pattern) for pattern in names):
            continue
        cases.append(Case(kind, name))
        if variants:
            for params in parameter_variants(cls) + list((extra or {}).get(name, ())):
                cases.append(Case(kind, name, tuple(sorted(params.items()))))
    return cases


# -- pytest hooks and fixtures ---------------------------------------------------------------------

def pytest_addoption(parser):
    group = parser.getgroup("gsph", "gsph components (framework.testing)")
    group.addoption("--gsph-conformance", action="store_true", default=False,
                    help="run gsph's conformance suite over the registered components (alone, "
                    "unless test paths are given too)")
    group.addoption("--gsph-kind", action="append", default=[], choices=KINDS, metavar="KIND",
                    help=f"only components of this kind in the gsph fixtures ({', '.join(KINDS)}; repeatable)")
    group.addoption("--gsph-name", action="append", default=[], metavar="NAME",
                    help="only components with this name (shell pattern; repeatable)")


def pytest_configure(config):
    config.addinivalue_line(
        "markers", "gsph_variants(enabled=True, extra=None): run gsph's component fixtures over "
        "parameter variants too (each Literal value; extra = {name: [params, ...]})")
    config.pluginmanager.register(_Parametrize(config), "gsph-parametrize")
    names = config.getoption("gsph_name")
    if names:
        from framework.registry import get_registry  # noqa: PLC0415

        registry = get_registry()
        kinds = config.getoption("gsph_kind") or KINDS
        known = [n for k in kinds for n in registry.names(k)]
        for pattern in names:
            if not any(fnmatch.fnmatchcase(n, pattern) for n in known):
                raise pytest.UsageError(f"--gsph-name {pattern!r} matches no registered "
                                        f"{'/'.join(kinds)} component; registered: {', '.join(sorted(set(known)))}")
    if config.getoption("gsph_conformance"):
        suite = str(Path(__file__).resolve())
        if config.args_source == pytest.Config.ArgsSource.ARGS:
            config.args.append(suite)
        else:
            config.args = [suite]


class _Parametrize:
    """Parametrizes the component fixtures at collection time (registered by pytest_configure;
    a class, not a module function, so it runs once when this module is also a test module)."""

    def __init__(self, config):
        self.kinds = config.getoption("gsph_kind")
        self.names = config.getoption("gsph_name")

    def pytest_generate_tests(self, metafunc):
        direct = set()
        for marker in metafunc.definition.iter_markers("parametrize"):
            argnames = marker.args[0] if marker.args else marker.kwargs.get("argnames", ())
            if isinstance(argnames, str):
                argnames = [a.strip() for a in argnames.split(",")]
            direct.update(argnames)
        marker = metafunc.definition.get_closest_marker("gsph_variants")
        variants = marker is not None and (marker.args[0] if marker.args else marker.kwargs.get("enabled", True))
        extra = marker.kwargs.get("extra") if marker is not None else None
        for fixture, kind in FIXTURES.items():
            if fixture not in metafunc.fixturenames or fixture in direct or not _is_ours(metafunc, fixture):
                continue
            cases = component_cases(kind, variants, extra, self.kinds, self.names)
            metafunc.parametrize(fixture, cases, ids=[c.id for c in cases], indirect=True, scope="session")

    def pytest_collection_modifyitems(self, config, items):
        """With --gsph-kind/--gsph-name, drop the tests left without a component."""
        if not (self.kinds or self.names):
            return
        keep, drop = [], []
        for item in items:
            empty = any(m.kwargs.get("reason", "").startswith("got empty parameter set")
                        for m in item.iter_markers("skip"))
            fixtures = getattr(item, "fixturenames", ())
            (drop if empty and any(f in fixtures for f in FIXTURES) else keep).append(item)
        if drop:
            config.hook.pytest_deselected(items=drop)
            items[:] = keep


def _is_ours(metafunc, fixture: str) -> bool:
    """True if the closest definition of ``fixture`` is this plugin's (not a user's own)."""
    defs = getattr(metafunc, "_arg2fixturedefs", {}).get(fixture)
    if not defs:
        return False
    func = getattr(defs[-1], "func", None)
    return getattr(func, "__module__", None) == __name__ and getattr(func, "__name__", None) == fixture


def _component(request, fixture: str):
    case = getattr(request, "param", None)
    if not isinstance(case, Case):
        pytest.fail(f"fixture {fixture!r} is parametrized by gsph's pytest plugin, which is not active "
                    "(install gsph, or run pytest -p framework.testing)", pytrace=False)
    return case.instantiate()


@pytest.fixture(scope="session")
def kernel(request):
    """Every registered kernel (:class:`framework.components.Kernel` instance)."""
    return _component(request, "kernel")


@pytest.fixture(scope="session")
def riemann_solver(request):
    """Every registered Riemann solver (:class:`framework.components.RiemannSolver` instance)."""
    return _component(request, "riemann_solver")


@pytest.fixture(scope="session")
def method(request):
    """Every registered method (:class:`framework.components.Method` instance)."""
    return _component(request, "method")


@pytest.fixture(scope="session")
def integrator(request):
    """Every registered integrator (:class:`framework.components.Integrator` instance)."""
    return _component(request, "integrator")


@pytest.fixture(scope="session")
def problem(request):
    """Every registered problem (:class:`framework.components.Problem` instance)."""
    return _component(request, "problem")


# -- shared checks ---------------------------------------------------------------------------------

def label(component) -> str:
    """``riemann 'hllc' [wave_speeds=davis] (gsph)`` for messages: kind, name, the parameters
    that differ from the defaults, and the origin (or the class, if it is not registered)."""
    cls = type(component)
    changed = {k: getattr(component.params, k) for k in sorted(component.params.model_fields_set)}
    params = f" [{', '.join(f'{k}={v}' for k, v in changed.items())}]" if changed else ""
    from framework.registry import UnknownComponentError, get_registry  # noqa: PLC0415

    try:
        registered = get_registry().get(cls.kind, cls.name) is cls
    except UnknownComponentError:
        registered = False
    origin = cls.origin if registered else f"unregistered class {cls.__qualname__}"
    return f"{cls.kind} {cls.name!r}{params} ({origin})"


def _fail(component, prop: str, detail: str):
    raise ConformanceError(f"{label(component)} fails {prop}: {detail}")


def check_metadata(component) -> None:
    """A kebab-case ``name``, a one-line ``description``, ``Params`` that forbid unknown keys
    and validate with their defaults."""
    from framework.components import Params  # noqa: PLC0415

    cls = type(component)
    if not re.fullmatch(r"[a-z0-9]+(-[a-z0-9]+)*", cls.name or ""):
        _fail(component, "metadata", f"name {cls.name!r} must be a kebab-case config key (e.g. 'wendland-c2')")
    if not cls.description or "\n" in cls.description:
        _fail(component, "metadata", "description must be one non-empty line (what it is, with its citation)")
    if not issubclass(cls.Params, Params) or cls.Params.model_config.get("extra") != "forbid":
        _fail(component, "metadata", "Params must subclass framework.components.Params (extra='forbid')")
    try:
        cls.Params()
    except Exception as exc:  # noqa: BLE001
        _fail(component, "metadata", f"Params() with the defaults does not validate: {exc}")


def _check_module_level(component, prop: str, jf, what: str) -> None:
    """A :class:`JitFunction` around a module-level ``numba.njit(cache=True)`` function."""
    import importlib  # noqa: PLC0415

    from framework.components import JitFunction  # noqa: PLC0415

    if not isinstance(jf, JitFunction):
        _fail(component, prop, f"{what} must return framework.components.JitFunction, got {type(jf).__name__}")
    py = getattr(jf.function, "py_func", None)
    if py is None:
        _fail(component, prop, f"{what}: {jf.function!r} is not a numba.njit function")
    try:
        module = importlib.import_module(py.__module__)
    except ImportError:
        module = None
    if getattr(module, py.__name__, None) is not jf.function:
        _fail(component, prop, f"{what}: {py.__qualname__} must be a module-level function of "
              f"{py.__module__} (closures cannot be bound by framework.codegen nor cached)")
    if type(getattr(jf.function, "_cache", None)).__name__ == "NullCache":
        _fail(component, prop, f"{what}: {py.__qualname__} must be numba.njit(cache=True)")


def _sod_run(component, sections: dict) -> None:
    """Run the short Sod tube with ``sections`` (the PAIRING for the others) and check SOD_BOUNDS."""
    import framework  # noqa: PLC0415
    from framework.registry import get_component  # noqa: PLC0415

    cfg = {kind: {"name": name} for kind, name in PAIRING.items()}
    cfg.update(sections)
    if "riemann" not in get_component("method", cfg["method"]["name"]).requires:
        cfg.pop("riemann")
    cfg["problem"] = dict(SOD_RUN)
    cfg["run"] = {"snapshots": 2, "progress": False}
    ds = framework.run(cfg)
    where = ", ".join(f"{k} {v['name']}" for k, v in cfg.items() if k not in ("problem", "run"))
    if ds.attrs["status"] != "completed":
        _fail(component, "the Sod run", f"{ds.attrs['status']} ({where}): {ds.attrs['message']}")
    bad = [f"{key} = {ds.attrs[key]:.4g} (bound {bound:g})" for key, bound in SOD_BOUNDS.items()
           if not abs(ds.attrs[key]) <= bound]
    if bad:
        _fail(component, "the Sod run", f"errors at t = {ds.attrs['final_time']:.4g} with N = "
              f"{cfg['problem']['n_particles']} ({where}) beyond the bounds: {'; '.join(bad)}")


def _section(component) -> dict:
    return {"name": type(component).name, **component.params.model_dump(mode="json")}


# -- Riemann solvers -----------------------------------------------------------------------------

def _states(n: int, seed: int, decades: float = 3.0, machs: float = 20.0, gamma: float = 1.4):
    """``n`` random left/right states: density and pressure over +-``decades`` decades,
    velocities up to ``machs`` sound speeds."""
    import numpy as np  # noqa: PLC0415

    rng = np.random.default_rng(seed)
    rho_l, rho_r, p_l, p_r = 10.0 ** rng.uniform(-decades, decades, (4, n))
    u_l = rng.uniform(-machs, machs, n) * np.sqrt(gamma * p_l / rho_l)
    u_r = rng.uniform(-machs, machs, n) * np.sqrt(gamma * p_r / rho_r)
    return rho_l, u_l, p_l, rho_r, u_r, p_r


def _state_text(states, i: int, gamma: float) -> str:
    rl, ul, pl, rr, ur, pr = (float(a[i]) for a in states)
    return f"left (rho, u, p) = ({rl:.6g}, {ul:.6g}, {pl:.6g}), right = ({rr:.6g}, {ur:.6g}, {pr:.6g}), gamma = {gamma:.6g}"


def _first(mask) -> int:
    import numpy as np  # noqa: PLC0415

    return int(np.flatnonzero(mask)[0])


def check_riemann_star_function(solver) -> None:
    """``star_function()`` is a module-level cached numba function, and ``solve`` agrees
    with it on a few states."""
    import numpy as np  # noqa: PLC0415

    jf = solver.star_function()
    _check_module_level(solver, "the star function contract", jf, "star_function()")
    states = _states(16, 1)
    p, u = solver.solve(*states, 1.4)
    for i in range(16):
        ps, us = jf.function(*(float(a[i]) for a in states), 1.4, *jf.constants)
        if not (np.isclose(ps, p[i], rtol=1e-13, atol=0) and np.isclose(us, u[i], rtol=1e-13, atol=1e-300)):
            _fail(solver, "the star function contract", f"solve() gives ({float(p[i])!r}, {float(u[i])!r}) but the "
                  f"star function ({float(ps)!r}, {float(us)!r}) for {_state_text(states, i, 1.4)}")


def check_riemann_positivity(solver, n: int = 20_000) -> None:
    """p_star >= 0 and both outputs finite on random states (ratios up to 1e6, velocities up
    to 20 sound speeds), for gamma in 1.4, 5/3, 1.1, 3."""
    import numpy as np  # noqa: PLC0415

    for k, gamma in enumerate(GAMMAS):
        states = _states(n, 10 + k, gamma=gamma)
        p, u = solver.solve(*states, gamma)
        bad = ~(np.isfinite(p) & np.isfinite(u))
        if bad.any():
            i = _first(bad)
            _fail(solver, "positivity", f"(p_star, u_star) = ({float(p[i])!r}, {float(u[i])!r}) is not finite for "
                  f"{_state_text(states, i, gamma)} ({bad.sum()} of {n} random states)")
        bad = ~(p >= 0.0)
        if bad.any():
            i = _first(bad)
            _fail(solver, "positivity", f"p_star = {p[i]:.6g} < 0 for {_state_text(states, i, gamma)} "
                  f"({bad.sum()} of {n} random states); floor negative estimates at 0.0, the vacuum flag")


def check_riemann_consistency(solver, n: int = 5_000) -> None:
    """Equal states return their own pressure and velocity (to 1e-10 of the conserved scale)."""
    import numpy as np  # noqa: PLC0415

    for k, gamma in enumerate(GAMMAS):
        rho, u, p, *_ = _states(n, 20 + k, gamma=gamma)
        p_star, u_star = solver.solve(rho, u, p, rho, u, p, gamma)
        a = np.sqrt(gamma * p / rho)
        bad = ~((np.abs(p_star - p) <= 1e-10 * (p + rho * u * u)) & (np.abs(u_star - u) <= 1e-10 * (np.abs(u) + a)))
        if bad.any():
            i = _first(bad)
            _fail(solver, "consistency", f"equal states (rho, u, p) = ({rho[i]:.6g}, {u[i]:.6g}, {p[i]:.6g}), "
                  f"gamma = {gamma:.6g} give p_star = {p_star[i]:.12g}, u_star = {u_star[i]:.12g} "
                  f"instead of their own p and u")


def check_riemann_mirror_symmetry(solver, n: int = 20_000) -> None:
    """Swapping the states and negating the velocities gives the same p_star and -u_star
    (to 1e-12; the built-ins are exact)."""
    import numpy as np  # noqa: PLC0415

    for k, gamma in enumerate(GAMMAS):
        states = _states(n, 30 + k, gamma=gamma)
        rl, ul, pl, rr, ur, pr = states
        p, u = solver.solve(*states, gamma)
        p_m, u_m = solver.solve(rr, -ur, pr, rl, -ul, pl, gamma)
        scale = np.sqrt(gamma * pl / rl) + np.sqrt(gamma * pr / rr) + np.abs(ul) + np.abs(ur)
        bad = ~((np.abs(p_m - p) <= 1e-12 * np.abs(p)) & (np.abs(u_m + u) <= 1e-12 * scale))
        if bad.any():
            i = _first(bad)
            _fail(solver, "mirror symmetry", f"{_state_text(states, i, gamma)} gives (p_star, u_star) = "
                  f"({p[i]:.15g}, {u[i]:.15g}) but the mirrored problem ({p_m[i]:.15g}, {u_m[i]:.15g}); "
                  "expected (p_star, -u_star)")


def check_riemann_vacuum(solver, n: int = 2_000) -> None:
    """Vacuum data (u_R - u_L >= 2 (a_L + a_R)/(gamma - 1)) give p_star == 0.0 exactly and a
    finite u_star between the vacuum fronts; just below the threshold, finite and p_star >= 0;
    a side with rho = p = 0 gives p_star == 0.0 and a finite u_star."""
    import numpy as np  # noqa: PLC0415

    gamma = 1.4
    rng = np.random.default_rng(40)
    rho_l, rho_r, p_l, p_r = 10.0 ** rng.uniform(-3, 3, (4, n))
    a_l, a_r = np.sqrt(gamma * p_l / rho_l), np.sqrt(gamma * p_r / rho_r)
    u_l = rng.uniform(-20, 20, n) * a_l
    critical = 2 * (a_l + a_r) / (gamma - 1)
    u_r = u_l + critical * (1 + 10.0 ** rng.uniform(-10, 1, n))
    states = (rho_l, u_l, p_l, rho_r, u_r, p_r)
    p, u = solver.solve(*states, gamma)
    front_l, front_r = u_l + 2 * a_l / (gamma - 1), u_r - 2 * a_r / (gamma - 1)
    slack = 1e-10 * (np.abs(u_l) + np.abs(u_r) + critical)
    bad = ~((p == 0.0) & np.isfinite(u) & (u >= front_l - slack) & (u <= front_r + slack))
    if bad.any():
        i = _first(bad)
        _fail(solver, "the vacuum flag", f"vacuum-generating {_state_text(states, i, gamma)} gives "
              f"(p_star, u_star) = ({float(p[i])!r}, {float(u[i])!r}); expected p_star == 0.0 and u_star between the "
              f"vacuum fronts [{front_l[i]:.6g}, {front_r[i]:.6g}] (docs/riemann.md)")
    u_r = u_l + critical * (1 - 10.0 ** rng.uniform(-10, -1, n))
    states = (rho_l, u_l, p_l, rho_r, u_r, p_r)
    p, u = solver.solve(*states, gamma)
    bad = ~(np.isfinite(p) & np.isfinite(u) & (p >= 0.0))
    if bad.any():
        i = _first(bad)
        _fail(solver, "the vacuum flag", f"near-vacuum {_state_text(states, i, gamma)} gives "
              f"(p_star, u_star) = ({float(p[i])!r}, {float(u[i])!r}); expected finite values and p_star >= 0")
    p, u = solver.solve([1.0, 0.0], [0.5, 0.0], [1.0, 0.0], [0.0, 1.0], [0.0, -0.5], [0.0, 1.0], gamma)
    if not (np.all(p == 0.0) and np.all(np.isfinite(u))):
        _fail(solver, "the vacuum flag", f"a vacuum side (rho = p = 0) gives p_star = {p.tolist()}, "
              f"u_star = {u.tolist()}; expected p_star == 0.0 and finite u_star")


def check_riemann_sod(solver) -> None:
    """p_star and u_star on the two Sod problems within ``sod_tolerance`` (relative) of the
    exact solver's."""
    from framework.registry import get_component  # noqa: PLC0415
    from problems.riemann_states import STATES  # noqa: PLC0415

    tol = float(solver.sod_tolerance)
    exact = get_component("riemann", "exact")().star_function()
    star = solver.star_function()
    for key in ("sod-standard", "sod-paper"):
        state = STATES[key]
        p_e, u_e = exact.function(*state.left, *state.right, state.gamma, *exact.constants)
        p, u = star.function(*state.left, *state.right, state.gamma, *star.constants)
        for what, value, ref in (("p_star", p, p_e), ("u_star", u, u_e)):
            err = abs(value / ref - 1.0)
            if not err <= tol:
                _fail(solver, "agreement with the exact solver on Sod",
                      f"{what} = {value:.6g} on {key}, exact {ref:.6g}: relative error {err:.3g} exceeds its "
                      f"sod_tolerance = {tol:g} (declare RiemannSolver.sod_tolerance if it is less accurate)")


def check_riemann_sod_run(solver) -> None:
    """A short Sod run of gsph-method2 with this solver completes within SOD_BOUNDS."""
    _sod_run(solver, {"riemann": _section(solver)})


# -- kernels -------------------------------------------------------------------------------------

def _kernel_functions(kernel, dimension: int):
    w, dw = kernel.functions(dimension)
    return (lambda r, h: w.function(r, h, *w.constants)), (lambda r, h: dw.function(r, h, *dw.constants))


def check_kernel_functions(kernel) -> None:
    """``functions(d)`` returns two cacheable module-level numba functions for every declared
    dimension, and ``support`` is positive."""
    if not kernel.support > 0:
        _fail(kernel, "the kernel contract", f"support = {kernel.support!r} must be > 0 (in units of h)")
    if not set(kernel.dimensions) <= {1, 2, 3} or not kernel.dimensions:
        _fail(kernel, "the kernel contract", f"dimensions = {kernel.dimensions!r} must be a non-empty subset of (1, 2, 3)")
    for d in kernel.dimensions:
        pair = kernel.functions(d)
        if len(pair) != 2:
            _fail(kernel, "the kernel contract", f"functions({d}) must return (w, dw_dr)")
        for jf, what in zip(pair, ("w", "dw_dr")):
            _check_module_level(kernel, "the kernel contract", jf, f"functions({d}) {what}")


def check_kernel_normalisation(kernel) -> None:
    """The integral of W over its dimension is 1 (to 1e-6) for two smoothing lengths."""
    from scipy import integrate  # noqa: PLC0415

    shell = {1: lambda r: 2.0, 2: lambda r: 2.0 * math.pi * r, 3: lambda r: 4.0 * math.pi * r * r}
    for d in kernel.dimensions:
        w, _ = _kernel_functions(kernel, d)
        for h in (0.6, 1.7):
            edges = [kernel.support * h * k / 8 for k in range(9)]
            total = sum(integrate.quad(lambda r: w(r, h) * shell[d](r), a, b, epsabs=1e-13, epsrel=1e-12,
                                       limit=200)[0] for a, b in zip(edges[:-1], edges[1:]))
            if not abs(total - 1.0) <= 1e-6:
                _fail(kernel, "normalisation", f"the integral of W over {d}D is {total:.9g} for h = {h} (expected 1)")


def check_kernel_compact_support(kernel) -> None:
    """W = 0 and dW/dr = 0 for r >= support * h; W != 0 just inside."""
    import numpy as np  # noqa: PLC0415

    h = 0.8
    edge = kernel.support * h
    for d in kernel.dimensions:
        w, dw = _kernel_functions(kernel, d)
        for r in np.concatenate([[edge], np.linspace(edge, 2.0 * edge, 41)]):
            if w(float(r), h) != 0.0 or dw(float(r), h) != 0.0:
                _fail(kernel, "compact support", f"{d}D: W = {w(float(r), h):.3g}, dW/dr = {dw(float(r), h):.3g} "
                      f"at r = {r:.6g} >= support * h = {edge:.6g}; both must be 0 there")
        if w(edge * (1 - 1e-3), h) == 0.0:
            _fail(kernel, "compact support", f"{d}D: W = 0 already at r = 0.999 support * h; "
                  f"declare the true support (support = {kernel.support})")


def check_kernel_gradient(kernel) -> None:
    """dW/dr agrees with central finite differences of W inside the support."""
    import numpy as np  # noqa: PLC0415

    h = 0.7
    for d in kernel.dimensions:
        w, dw = _kernel_functions(kernel, d)
        r = np.linspace(0.01, 0.99, 99) * kernel.support * h
        eps = 1e-6 * h
        fd = np.array([(w(x + eps, h) - w(x - eps, h)) / (2 * eps) for x in r])
        analytic = np.array([dw(x, h) for x in r])
        scale = np.max(np.abs(analytic)) + 1e-300
        bad = ~(np.abs(analytic - fd) <= 1e-6 * scale + 1e-6 * np.abs(fd))
        if bad.any():
            i = _first(bad)
            _fail(kernel, "the gradient", f"{d}D: dW/dr = {analytic[i]:.9g} at r = {r[i]:.6g}, h = {h}, but "
                  f"finite differences of W give {fd[i]:.9g}")


def check_kernel_positivity(kernel) -> None:
    """For kernels that declare ``positive = True``: W > 0 for 0 <= r < support * h."""
    import numpy as np  # noqa: PLC0415

    if not kernel.positive:
        return
    h = 1.1
    for d in kernel.dimensions:
        w, _ = _kernel_functions(kernel, d)
        r = np.linspace(0.0, 0.999, 1000) * kernel.support * h
        values = np.array([w(x, h) for x in r])
        bad = ~(values > 0.0)
        if bad.any():
            i = _first(bad)
            _fail(kernel, "positivity", f"{d}D: W = {values[i]:.6g} at r = {r[i]:.6g} < support * h; the kernel "
                  "declares positive = True (set positive = False for kernels with negative lobes)")


def check_kernel_sod_run(kernel) -> None:
    """A short Sod run of gsph-method2 + hllc with this kernel completes within SOD_BOUNDS."""
    if 1 not in kernel.dimensions:
        pytest.skip("the Sod run check is 1D; this kernel has no 1D form")
    _sod_run(kernel, {"kernel": _section(kernel)})


# -- methods -------------------------------------------------------------------------------------

def check_method_contract(method) -> None:
    """``evolved`` names particle fields with position first; ``requires`` names the kernel."""
    from framework.particles import FIELDS  # noqa: PLC0415

    evolved = tuple(method.evolved)
    if not evolved or evolved[0] != "position" or not set(evolved) <= set(FIELDS):
        _fail(method, "the method contract", f"evolved = {evolved!r} must start with 'position' and name "
              f"particle fields ({', '.join(FIELDS)})")
    if "kernel" not in method.requires:
        _fail(method, "the method contract", f"requires = {method.requires!r} must include 'kernel'")


def _method_sections(method) -> dict:
    sections = {"method": _section(method)}
    if "riemann" in method.requires:
        sections["riemann"] = {"name": PAIRING["riemann"]}
    return sections


def check_method_uniform(method, dimension: int = 1) -> None:
    """A uniform periodic state, at rest and in uniform motion, keeps its density, pressure,
    internal energy and velocity (to 1e-10) and moves rigidly."""
    import numpy as np  # noqa: PLC0415

    import framework  # noqa: PLC0415

    n = UNIFORM_LATTICE[dimension]
    for velocity in ((), (0.6, -0.4)[:dimension]):
        cfg = {**_method_sections(method), "kernel": {"name": PAIRING["kernel"]},
               "integrator": {"name": PAIRING["integrator"]},
               "problem": {"name": "uniform", "dimension": dimension, "n_per_axis": n, "velocity": velocity,
                           "t_end": 0.2},
               "run": {"snapshots": 2, "progress": False}}
        ds = framework.run(cfg)
        what = f"{dimension}D uniform state {'at rest' if not velocity else f'moving at {velocity}'}"
        if ds.attrs["status"] != "completed":
            _fail(method, "the uniform state", f"{what}: run {ds.attrs['status']}: {ds.attrs['message']}")
        first, last = ds.isel(time=0), ds.isel(time=-1)
        t = float(last["time"])
        for field in ("density", "pressure", "internal_energy"):
            v0, v1 = first[field].values, last[field].values
            ref = abs(float(np.mean(v0)))
            spread = max(np.ptp(v0), np.ptp(v1)) / ref
            change = np.max(np.abs(v1 - v0)) / ref
            if not (spread <= UNIFORM_TOLERANCE and change <= UNIFORM_TOLERANCE):
                _fail(method, "the uniform state", f"{what}: {field} varies by {spread:.3g} across particles and "
                      f"changes by {change:.3g} (relative) up to t = {t:.3g}; expected <= {UNIFORM_TOLERANCE:g}")
        u = np.zeros(dimension)
        u[: len(velocity)] = velocity
        c = math.sqrt(1.4 * float(np.mean(first["pressure"])) / float(np.mean(first["density"])))
        dv = np.max(np.abs(last["velocity"].values - u))
        if not dv <= UNIFORM_TOLERANCE * (c + np.max(np.abs(u))):
            _fail(method, "the uniform state", f"{what}: the velocity changes by {dv:.3g} up to t = {t:.3g}")
        shift = last["position"].values - first["position"].values - u * t
        shift -= np.round(shift)  # the box has unit length
        if not np.max(np.abs(shift)) <= UNIFORM_TOLERANCE:
            _fail(method, "the uniform state", f"{what}: particles move by {np.max(np.abs(shift)):.3g} relative to the "
                  f"uniform flow up to t = {t:.3g}")


def check_method_sod_run(method) -> None:
    """A short Sod run (paired with hllc if the method uses a solver) completes within SOD_BOUNDS."""
    if 1 not in getattr(type(method), "dimensions", (1, 2, 3)):
        pytest.skip("the Sod run check is 1D; this method has no 1D form")
    _sod_run(method, _method_sections(method))


# -- integrators ---------------------------------------------------------------------------------

def _oscillator(integrator, dt: float, t_end: float = 1.0):
    """x'' = -x for free particles and U' = -U, advanced by ``integrator``; particle 0 is fixed
    (its velocity and U keep their values, the method zeroes its rates)."""
    import numpy as np  # noqa: PLC0415

    from framework.particles import ParticleSet  # noqa: PLC0415

    x0 = np.array([[0.3], [1.0], [-2.0], [0.5]])
    v0 = np.array([[0.25], [0.0], [0.0], [0.0]])
    fixed = np.array([True, False, False, False])
    state = ParticleSet(x0, v0, 1.0, 1.0, pressure=1.0, fixed=fixed)
    state.require("total_energy")
    state.total_energy[:] = 2.0
    evolved = ("position", "velocity", "total_energy")
    state.require_rates(evolved)
    calls = [0]

    def rates():
        state.rates["velocity"][:] = -state.position
        state.rates["total_energy"][:] = -state.total_energy
        state.rates["velocity"][state.fixed] = 0.0
        state.rates["total_energy"][state.fixed] = 0.0

    def rhs():
        calls[0] += 1
        rates()

    rates()
    steps = int(round(t_end / dt))
    for _ in range(steps):
        integrator.advance(state, dt, evolved, rhs)
        rates()
    return state, calls[0] / steps, x0, v0


def check_integrator_convergence(integrator) -> None:
    """On x'' = -x, U' = -U the error at t = 1 falls at least linearly with dt, and
    ``rhs()`` is called ``evaluations_per_step - 1`` times per step."""
    import numpy as np  # noqa: PLC0415

    errors = []
    for dt in (0.02, 0.01):
        state, calls, x0, _ = _oscillator(integrator, dt)
        if calls != integrator.evaluations_per_step - 1:
            _fail(integrator, "the integrator contract", f"rhs() was called {calls:g} times per step; "
                  f"evaluations_per_step = {integrator.evaluations_per_step} means "
                  f"{integrator.evaluations_per_step - 1} (the rates at the start of a step are given)")
        free = ~state.fixed
        err = max(np.max(np.abs(state.position[free, 0] - x0[free, 0] * math.cos(1.0))),
                  np.max(np.abs(state.velocity[free, 0] + x0[free, 0] * math.sin(1.0))),
                  np.max(np.abs(state.total_energy[free] - 2.0 * math.exp(-1.0))))
        errors.append(err)
    order = math.log2(errors[0] / errors[1]) if errors[1] > 0 else math.inf
    if not (errors[1] < 0.05 and order >= 0.9):
        _fail(integrator, "convergence", f"errors {errors[0]:.3g} (dt = 0.02) and {errors[1]:.3g} (dt = 0.01) at "
              f"t = 1 on x'' = -x, U' = -U: observed order {order:.2f}, expected >= 1")


def check_integrator_fixed_particles(integrator) -> None:
    """A fixed (boundary) particle keeps its velocity and energy and moves with its velocity."""
    state, _, x0, v0 = _oscillator(integrator, 0.05)
    x, v, u = state.position[0, 0], state.velocity[0, 0], state.total_energy[0]
    if not (v == v0[0, 0] and u == 2.0 and abs(x - (x0[0, 0] + v0[0, 0])) <= 1e-12):
        _fail(integrator, "fixed particles", f"a fixed particle with zero rates ends at x = {x:.12g}, v = {v:.12g}, "
              f"U = {u:.12g} at t = 1; expected x = {x0[0, 0] + v0[0, 0]:.12g}, v = {v0[0, 0]}, U = 2")


def check_integrator_sod_run(integrator) -> None:
    """A short Sod run of gsph-method2 + hllc with this integrator completes within SOD_BOUNDS."""
    _sod_run(integrator, {"integrator": _section(integrator)})


# -- problems ------------------------------------------------------------------------------------

def check_problem_config(problem) -> None:
    """The problem validates as a run with its defaults and a positive default end time."""
    from framework.config import RunConfig  # noqa: PLC0415

    t_end = problem.default_run().get("t_end")
    if not (isinstance(t_end, (int, float)) and math.isfinite(t_end) and t_end > 0):
        _fail(problem, "the problem contract", f"default_run()['t_end'] = {t_end!r} must be a positive number")
    box = problem.periodic_box()
    if len(box) != problem.dimension or any(not (b >= 0) for b in box):
        _fail(problem, "the problem contract", f"periodic_box() = {list(box)} must give {problem.dimension} "
              "periods >= 0 (0: not periodic)")
    try:
        RunConfig.load({"problem": _section(problem)})
    except Exception as exc:  # noqa: BLE001
        _fail(problem, "the problem contract", f"a run with its defaults does not validate: {exc}")


def check_problem_initial_conditions(problem) -> None:
    """Initial particles: the problem's dimension, finite positions and velocities, positive
    finite masses, densities and pressures (or internal energies), unique ids; fluid
    particles inside ``domain_bounds()``."""
    import numpy as np  # noqa: PLC0415

    state = problem.initial_particles()
    n, d = len(state), problem.dimension
    if n == 0:
        _fail(problem, "valid initial conditions", "no initial particles")
    if state.position.shape != (n, d) or state.velocity.shape != (n, d):
        _fail(problem, "valid initial conditions", f"positions {state.position.shape} and velocities "
              f"{state.velocity.shape} must be ({n}, {d}) for a {d}D problem")
    thermal = "pressure" if "pressure" in state.fields else "internal_energy"
    if thermal not in state.fields:
        _fail(problem, "valid initial conditions", "particles need a pressure (or internal_energy) field")
    checks = [("position", np.isfinite(state.position).all(axis=1)), ("velocity", np.isfinite(state.velocity).all(axis=1))]
    for field in ("mass", "density", thermal):
        values = state.fields[field]
        checks.append((field, np.isfinite(values) & (values > 0)))
    for field, ok in checks:
        if not ok.all():
            i = _first(~ok)
            _fail(problem, "valid initial conditions", f"particle {int(state.ids[i])} has {field} = "
                  f"{np.asarray(state.fields[field][i]).tolist()!r} (must be finite{'' if field in ('position', 'velocity') else ' and > 0'}; "
                  f"{int((~ok).sum())} of {n} particles)")
    if np.unique(state.ids).size != n:
        _fail(problem, "valid initial conditions", "particle ids are not unique")
    bounds = problem.domain_bounds()
    if bounds is not None:
        periodic = np.asarray(problem.periodic_box()) > 0
        x = state.position[~state.fixed]
        out = np.any(((x < bounds[0]) | (x > bounds[1])) & ~periodic, axis=1)
        if out.any():
            i = _first(out)
            _fail(problem, "valid initial conditions", f"fluid particle at {x[i].tolist()} lies outside "
                  f"domain_bounds() = ({list(bounds[0])}, {list(bounds[1])})")


def check_problem_exact_at_t0(problem) -> None:
    """If the problem has an exact solution: at t = 0 it equals the initial density, velocity
    (x component) and pressure of the fluid particles (to 1e-8), and later it is finite."""
    import numpy as np  # noqa: PLC0415

    state = problem.initial_particles()
    fluid = ~state.fixed
    x = state.position[fluid]
    exact = problem.exact(0.0, x)
    if exact is None:
        pytest.skip(f"problem {problem.name!r} has no exact solution")
    initial = {"density": state.density[fluid], "velocity": state.velocity[fluid, 0]}
    if "pressure" in state.fields:
        initial["pressure"] = state.pressure[fluid]
    for field, values in initial.items():
        if field not in exact:
            _fail(problem, "the exact solution", f"exact() has no {field!r} (it must give density, velocity, pressure)")
        ref = np.asarray(exact[field], float)
        scale = np.max(np.abs(values)) + 1e-300
        bad = ~(np.abs(ref - values) <= 1e-8 * scale)
        if bad.any():
            i = _first(bad)
            _fail(problem, "the exact solution", f"at t = 0 exact {field} = {ref[i]:.9g} at x = {x[i].tolist()} but "
                  f"the initial particle has {values[i]:.9g}")
    later = problem.exact(float(problem.default_run()["t_end"]), x)
    for field, values in later.items():
        if not np.all(np.isfinite(values)):
            _fail(problem, "the exact solution", f"exact {field} at t_end is not finite everywhere")


# -- the conformance suite -----------------------------------------------------------------------

def _conform(check, component, *args) -> None:
    """Run a check; a failure becomes a one-line pytest failure without a traceback."""
    try:
        check(component, *args)
    except ConformanceError as exc:
        pytest.fail(str(exc), pytrace=False)


@pytest.mark.gsph_variants
class TestRiemannSolverConformance:
    """Every Riemann solver: the star-function contract, positivity, consistency, mirror
    symmetry, the vacuum flag, Sod star state within ``sod_tolerance``, and a Sod run."""

    def test_metadata(self, riemann_solver):
        _conform(check_metadata, riemann_solver)

    def test_star_function(self, riemann_solver):
        _conform(check_riemann_star_function, riemann_solver)

    def test_positivity(self, riemann_solver):
        _conform(check_riemann_positivity, riemann_solver)

    def test_consistency(self, riemann_solver):
        _conform(check_riemann_consistency, riemann_solver)

    def test_mirror_symmetry(self, riemann_solver):
        _conform(check_riemann_mirror_symmetry, riemann_solver)

    def test_vacuum(self, riemann_solver):
        _conform(check_riemann_vacuum, riemann_solver)

    def test_sod_star_state(self, riemann_solver):
        _conform(check_riemann_sod, riemann_solver)

    @pytest.mark.gsph_variants(False)
    def test_sod_run(self, riemann_solver):
        _conform(check_riemann_sod_run, riemann_solver)


@pytest.mark.gsph_variants
class TestKernelConformance:
    """Every kernel: cacheable functions, normalisation, compact support, the gradient,
    positivity where declared, and a Sod run."""

    def test_metadata(self, kernel):
        _conform(check_metadata, kernel)

    def test_functions(self, kernel):
        _conform(check_kernel_functions, kernel)

    def test_normalisation(self, kernel):
        _conform(check_kernel_normalisation, kernel)

    def test_compact_support(self, kernel):
        _conform(check_kernel_compact_support, kernel)

    def test_gradient(self, kernel):
        _conform(check_kernel_gradient, kernel)

    def test_positivity(self, kernel):
        _conform(check_kernel_positivity, kernel)

    @pytest.mark.gsph_variants(False)
    def test_sod_run(self, kernel):
        _conform(check_kernel_sod_run, kernel)


@pytest.mark.gsph_variants
class TestMethodConformance:
    """Every method (and parameter variant): the contract, a uniform state stays uniform
    (1D, and 2D where supported), and Sod completes with bounded errors."""

    def test_metadata(self, method):
        _conform(check_metadata, method)

    def test_contract(self, method):
        _conform(check_method_contract, method)

    @pytest.mark.parametrize("dimension", [1, 2], ids=["1d", "2d"])
    def test_uniform_state(self, method, dimension):
        if dimension not in getattr(type(method), "dimensions", (1, 2, 3)):
            pytest.skip(f"method {method.name!r} has no {dimension}D form")
        _conform(check_method_uniform, method, dimension)

    def test_sod_run(self, method):
        _conform(check_method_sod_run, method)


@pytest.mark.gsph_variants
class TestIntegratorConformance:
    """Every integrator: first order at least, the stage count, fixed particles, a Sod run."""

    def test_metadata(self, integrator):
        _conform(check_metadata, integrator)

    def test_convergence(self, integrator):
        _conform(check_integrator_convergence, integrator)

    def test_fixed_particles(self, integrator):
        _conform(check_integrator_fixed_particles, integrator)

    @pytest.mark.gsph_variants(False)
    def test_sod_run(self, integrator):
        _conform(check_integrator_sod_run, integrator)


@pytest.mark.gsph_variants
class TestProblemConformance:
    """Every problem (and parameter variant): validates as a run, valid initial
    conditions, and an exact solution (if any) that matches them at t = 0."""

    def test_metadata(self, problem):
        _conform(check_metadata, problem)

    def test_config(self, problem):
        _conform(check_problem_config, problem)

    def test_initial_conditions(self, problem):
        _conform(check_problem_initial_conditions, problem)

    def test_exact_at_t0(self, problem):
        _conform(check_problem_exact_at_t0, problem)


# -- python -m framework.testing ---------------------------------------------------------------

def _autoloaded() -> bool:
    """True if pytest loads this plugin by itself (gsph installed, autoload not disabled)."""
    from importlib.metadata import entry_points  # noqa: PLC0415

    if os.environ.get("PYTEST_DISABLE_PLUGIN_AUTOLOAD"):
        return False
    return any(ep.value == "framework.testing" for ep in entry_points(group="pytest11"))


def main(argv: list[str] | None = None) -> int:
    """Run the conformance suite; options other than --kind/--name go to pytest."""
    parser = argparse.ArgumentParser(
        prog="python -m framework.testing",
        description="Run gsph's conformance suite over the registered components "
                    "(built-in and installed plugins).",
        epilog="Other options are passed to pytest, e.g. -x, -q, -k positivity.")
    parser.add_argument("--kind", action="append", default=[], choices=KINDS,
                        help="only components of this kind (repeatable)")
    parser.add_argument("--name", action="append", default=[],
                        help="only components with this name, a shell pattern (repeatable)")
    args, rest = parser.parse_known_args(argv)
    pytest_args = [str(Path(__file__).resolve()), "-p", "no:cacheprovider"]
    if not _autoloaded():
        pytest_args[1:1] = ["-p", "framework.testing"]
    pytest_args += [f"--gsph-kind={k}" for k in args.kind] + [f"--gsph-name={n}" for n in args.name]
    return int(pytest.main(pytest_args + rest))


if __name__ == "__main__":
    sys.exit(main())
