"""What every conformance check shares: the error and its message, the metadata check, the short Sod run.

Every check is a plain function ``check_<kind>_<property>(component)`` that raises
:class:`ConformanceError` with a one-line message naming the component, the property and
the first offending input. Imports stay light: numpy and the registry are imported by
the functions that need them.
"""

from __future__ import annotations

import re

#: the short Sod run of the run checks: the paper's tube at low resolution
SOD_RUN = {"name": "sod", "preset": "paper", "n_particles": 100}
#: bounds on its volume-weighted L1 errors at t = 6.081 (the built-ins reach at most
#: about half of each) and on the relative energy drift
SOD_BOUNDS = {"L1_density_weighted": 0.04, "L1_velocity_weighted": 0.06,
              "L1_pressure_weighted": 0.04, "energy_drift": 0.01}
#: the integrator of the run checks (the others are the config defaults)
PAIRED_INTEGRATOR = "euler"


class ConformanceError(AssertionError):
    """A component breaks the gsph contract; the message says which part and where."""


def pairing() -> dict:
    """The partners a component is paired with in the run checks: each method with one
    solver, each solver, kernel and integrator with one method (one numba compile each)."""
    from framework.config import DEFAULTS  # noqa: PLC0415
    from framework.registry import get_component  # noqa: PLC0415

    kernel = get_component("method", DEFAULTS["method"]).default_kernel
    return {"method": DEFAULTS["method"], "riemann": DEFAULTS["riemann"], "kernel": kernel,
            "integrator": PAIRED_INTEGRATOR}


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


def fail(component, prop: str, detail: str):
    raise ConformanceError(f"{label(component)} fails {prop}: {detail}")


def check_metadata(component) -> None:
    """A kebab-case ``name``, a one-line ``description``, ``Params`` that forbid unknown keys
    and validate with their defaults."""
    from framework.components import Params  # noqa: PLC0415

    cls = type(component)
    if not re.fullmatch(r"[a-z0-9]+(-[a-z0-9]+)*", cls.name or ""):
        fail(component, "metadata", f"name {cls.name!r} must be a kebab-case config key (e.g. 'wendland-c2')")
    if not cls.description or "\n" in cls.description:
        fail(component, "metadata", "description must be one non-empty line (what it is, with its citation)")
    if not issubclass(cls.Params, Params) or cls.Params.model_config.get("extra") != "forbid":
        fail(component, "metadata", "Params must subclass framework.components.Params (extra='forbid')")
    try:
        cls.Params()
    except Exception as exc:  # noqa: BLE001
        fail(component, "metadata", f"Params() with the defaults does not validate: {exc}")


def check_module_level(component, prop: str, jf, what: str) -> None:
    """A :class:`JitFunction` around a module-level ``numba.njit(cache=True)`` function."""
    import importlib  # noqa: PLC0415

    from framework.components import JitFunction  # noqa: PLC0415

    if not isinstance(jf, JitFunction):
        fail(component, prop, f"{what} must return framework.components.JitFunction, got {type(jf).__name__}")
    py = getattr(jf.function, "py_func", None)
    if py is None:
        fail(component, prop, f"{what}: {jf.function!r} is not a numba.njit function")
    try:
        module = importlib.import_module(py.__module__)
    except ImportError:
        module = None
    if getattr(module, py.__name__, None) is not jf.function:
        fail(component, prop, f"{what}: {py.__qualname__} must be a module-level function of "
             f"{py.__module__} (closures cannot be bound by framework.codegen nor cached)")
    if type(getattr(jf.function, "_cache", None)).__name__ == "NullCache":
        fail(component, prop, f"{what}: {py.__qualname__} must be numba.njit(cache=True)")


def sod_run(component, sections: dict) -> None:
    """Run the short Sod tube with ``sections`` (the pairing() for the others) and check SOD_BOUNDS."""
    import framework  # noqa: PLC0415
    from framework.registry import get_component  # noqa: PLC0415

    cfg = {kind: {"name": name} for kind, name in pairing().items()}
    cfg.update(sections)
    if "riemann" not in get_component("method", cfg["method"]["name"]).requires:
        cfg.pop("riemann")
    cfg["problem"] = dict(SOD_RUN)
    cfg["run"] = {"snapshots": 2, "progress": False}
    ds = framework.run(cfg)
    where = ", ".join(f"{k} {v['name']}" for k, v in cfg.items() if k not in ("problem", "run"))
    if ds.attrs["status"] != "completed":
        fail(component, "the Sod run", f"{ds.attrs['status']} ({where}): {ds.attrs['message']}")
    bad = [f"{key} = {ds.attrs[key]:.4g} (bound {bound:g})" for key, bound in SOD_BOUNDS.items()
           if not abs(ds.attrs[key]) <= bound]
    if bad:
        fail(component, "the Sod run", f"errors at t = {ds.attrs['final_time']:.4g} with N = "
             f"{cfg['problem']['n_particles']} ({where}) beyond the bounds: {'; '.join(bad)}")


def config_section(component) -> dict:
    """The config section that reproduces ``component``: its name and parameters."""
    return {"name": type(component).name, **component.params.model_dump(mode="json")}


def first_index(mask) -> int:
    """The index of the first True of ``mask`` (the offending input a message names)."""
    import numpy as np  # noqa: PLC0415

    return int(np.flatnonzero(mask)[0])
