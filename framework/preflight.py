"""Checks before a run computes: a fixed dt within max_steps, the arrays within the available
memory, and a periodic box wide enough for the kernel support (naming what to change)."""

from __future__ import annotations

import contextlib
import os

import numpy as np

from framework.components import Problem
from framework.config import ConfigError


class UpFrontCheckError(ValueError):
    """A run that cannot finish, found before it allocates anything; the message names the limit."""


class GeometryError(ConfigError):
    """The problem's periodic box is too small for the kernel support; found at setup,
    before anything is written, and naming the parameters that would fix it."""


def check_up_front(sim) -> None:
    """Refuse a fixed ``dt`` that needs more than ``max_steps`` steps, and a particle
    count whose arrays (:func:`memory_estimate`) exceed the available memory."""
    cfg = sim.config.run
    if cfg.dt is not None and sim.t_end / cfg.dt > cfg.max_steps:
        raise UpFrontCheckError(f"t_end / dt = {sim.t_end:g} / {cfg.dt:g} = {sim.t_end / cfg.dt:.4g} steps "
                                f"exceeds max_steps = {cfg.max_steps}")
    n = getattr(sim.problem.params, "n_particles", None)
    available = available_memory()
    if isinstance(n, int) and available is not None:
        need = memory_estimate(n, sim.dimension, len(sim.snapshot_times))
        if need > available:
            raise UpFrontCheckError(f"n_particles = {n:.4g} needs about {need / 2**30:.3g} GiB "
                                    f"(state, rates and {len(sim.snapshot_times)} snapshots), more than "
                                    f"the {available / 2**30:.3g} GiB of memory available")


def check_geometry(sim) -> None:
    """Raise :class:`GeometryError` when the kernel support of the widest particle,
    support * h_max, is more than half the period along a periodic axis."""
    box = np.asarray(sim.problem.periodic_box(), float)
    h = sim.state.fields.get("smoothing_length")
    if h is None or not h.size:
        return
    reach = sim.kernel.support * float(np.max(h))
    axes = [k for k in range(box.size) if 0 < box[k] < 2 * reach]
    if not axes:
        return
    axis = axes[0]
    fixes = [f"raise problem.{name} (now {value})" for name, value in box_parameters(sim.problem, axis)]
    if "eta" in sim.method.params.model_fields:
        fixes.append(f"lower method.eta (now {sim.method.params.eta:g})")
    fixes.append(f"use a kernel of smaller support than kernel.name = {sim.kernel.name!r}")
    raise GeometryError(f"problem {sim.problem.name!r}: the kernel support {sim.kernel.support:g} h_max "
                        f"= {reach:.3g} exceeds half the periodic box along axis {axis} "
                        f"({box[axis] / 2:.3g}): {', or '.join(fixes)}")


def box_parameters(problem: Problem, axis: int) -> list[tuple[str, int]]:
    """The integer parameters of ``problem`` whose doubling widens its periodic box along
    ``axis`` relative to the particle spacing (m / rho)^(1/d) (e.g. sod-2d's ``rows``), with
    their values: what a too small box asks to raise."""

    def ratio(p: Problem) -> float:
        state = p.initial_particles()
        free = ~state.fixed
        spacing = (state.mass[free] / state.density[free]) ** (1.0 / p.dimension)
        return float(np.max(spacing)) / float(np.asarray(p.periodic_box(), float)[axis])

    base, found = ratio(problem), []
    for name, value in problem.params.model_dump().items():
        if not isinstance(value, int) or isinstance(value, bool) or value < 1:
            continue
        try:
            doubled = type(problem)({**problem.params.model_dump(), name: 2 * value})
            if doubled.dimension == problem.dimension and ratio(doubled) < 0.9 * base:
                found.append((name, value))
        except (ValueError, TypeError, ZeroDivisionError, IndexError):
            continue
    return found


def memory_estimate(n_particles: int, dimension: int, n_snapshots: int) -> int:
    """Bytes a run of ``n_particles`` needs at least: every particle field (float64, vectors
    with ``dimension`` components), the rates of the evolved ones, and the snapshot copies."""
    from framework.particles import FIELDS  # noqa: PLC0415 (scheduler imports stay light)

    per_particle = sum(dimension if kind == "vector" else 1 for kind, *_ in FIELDS.values())
    return 8 * n_particles * per_particle * (2 + n_snapshots)


def available_memory() -> int | None:
    """Bytes of memory available now (MemAvailable of /proc/meminfo, else free pages), or None."""
    with contextlib.suppress(OSError, ValueError):
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    with contextlib.suppress(OSError, ValueError, AttributeError):
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    return None
