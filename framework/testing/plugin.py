"""gsph's pytest plugin: options, component fixtures over the registry and their parametrisation.

Fixtures (session-scoped; one parameter per registered component, test id = its name)
    ``kernel``, ``riemann_solver``, ``method``, ``integrator``, ``problem``: an instance
    of the component with its default ``Params``. Marked ``@pytest.mark.gsph_variants``,
    a test also runs over parameter variants: each other value of each ``Literal``
    parameter, one at a time (``hllc[wave_speeds=davis]``), plus
    ``gsph_variants(extra={"two-shock": [{"iterations": 0}]})``.
    A test that parametrizes one of these names itself keeps its own values.

Options: ``--gsph-conformance`` (collect the suite, :mod:`framework.testing.suite`),
``--gsph-kind KIND`` and ``--gsph-name NAME`` (restrict the fixtures).
"""

from __future__ import annotations

import fnmatch
from dataclasses import dataclass
from pathlib import Path

import pytest

#: the conformance suite's test module, collected by --gsph-conformance
SUITE = Path(__file__).resolve().with_name("suite.py")

#: fixture name -> component kind
FIXTURES = {"kernel": "kernel", "riemann_solver": "riemann", "method": "method",
            "integrator": "integrator", "problem": "problem"}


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
    from framework.components import KINDS  # noqa: PLC0415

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
        from framework.components import KINDS  # noqa: PLC0415
        from framework.registry import get_registry  # noqa: PLC0415

        registry = get_registry()
        kinds = config.getoption("gsph_kind") or KINDS
        known = [n for k in kinds for n in registry.names(k)]
        for pattern in names:
            if not any(fnmatch.fnmatchcase(n, pattern) for n in known):
                raise pytest.UsageError(f"--gsph-name {pattern!r} matches no registered "
                                        f"{'/'.join(kinds)} component; registered: {', '.join(sorted(set(known)))}")
    if config.getoption("gsph_conformance"):
        if config.args_source == pytest.Config.ArgsSource.ARGS:
            config.args.append(str(SUITE))
        else:
            config.args = [str(SUITE)]


class _Parametrize:
    """Parametrizes the component fixtures at collection time (registered by pytest_configure
    with the --gsph-kind/--gsph-name selection)."""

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
