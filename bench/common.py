"""What the benchmarks share: run configurations, the machine's state, phase timers.

The machine is shared (2 cores, load average 3-10), so every figure is reported with
the load average and the CPU share a serial loop got while it was measured, medians
are taken over repeats, and comparisons are ratios measured back to back.
"""

from __future__ import annotations

import math
import os
import time
from collections import defaultdict

import numba
import numpy as np

#: (method, riemann, method options) of the step tables
VARIANTS = (("av-sph", None, {}),
            ("gsph-method1", "exact", {}), ("gsph-method1", "hllc", {}), ("gsph-method1", "two-shock", {}),
            ("gsph-method2", "exact", {}), ("gsph-method2", "hllc", {}), ("gsph-method2", "two-shock", {}),
            ("gsph-method2", "hllc", {"axes": "eigen"}), ("gsph-pairwise", "hllc", {}),
            ("gsph-pairwise", "hllc", {"gradient": "kernel"}))

#: the set-up of the performance targets (docs/performance.md): standard Sod, N = 720,
#: fixed dt = 1e-4 to t = 0.15 (1500 steps)
SOD_720 = {"problem": {"name": "sod", "preset": "standard", "n_particles": 720},
           "run": {"t_end": 0.15, "dt": 1e-4}}


def label(method: str, riemann: str | None, options: dict) -> str:
    extra = "".join(f"[{v}]" for v in options.values())
    return f"{method}{extra}" + (f" + {riemann}" if riemann else "")


def sod_2d_shape(n_total: int) -> tuple[int, int]:
    """(n_particles per row, rows) of a sod-2d lattice with about n_total particles
    (rows = n_particles / 4, 2 x 12 boundary particles per row)."""
    k = int(round((-24 + math.sqrt(24 * 24 + 16 * n_total)) / 2))
    return k, max(1, int(round(k / 4)))


def config(dimension: int, n: int, method: str, riemann: str | None, options: dict, steps: int,
           threads: int | None = None) -> dict:
    """A standard-Sod run of about n particles in 1D or 2D for ``steps`` fixed steps.

    dt = 1e-4 * 720 / (particles along x): the targets' 1D step, scaled with the spacing."""
    if dimension == 1:
        problem = {"name": "sod", "preset": "standard", "n_particles": n}
        along = n
    else:
        along, rows = sod_2d_shape(n)
        problem = {"name": "sod-2d", "preset": "standard", "n_particles": along, "rows": rows}
    dt = 1e-4 * 720 / along
    cfg = {"problem": problem, "method": {"name": method, **options},
           "run": {"t_end": steps * dt, "dt": dt, "snapshots": 2, "progress": False}}
    if riemann is not None:
        cfg["riemann"] = {"name": riemann}
    if threads is not None:
        cfg["run"]["threads"] = threads
    return cfg


def machine() -> dict:
    """Load average, cores, numba threads and the CPU share a serial loop gets right now."""
    return {"load_average": [round(v, 2) for v in os.getloadavg()], "cores": os.cpu_count(),
            "numba_threads": numba.config.NUMBA_NUM_THREADS, "threading_layer": _layer(),
            "cpu_share": round(cpu_share(), 2), "numba": numba.__version__, "numpy": np.__version__}


def _layer() -> str:
    _spin(10)
    try:
        return numba.threading_layer()
    except ValueError:
        return "unknown"


@numba.njit(cache=True, parallel=True)
def _spin(n):
    s = 0.0
    for i in numba.prange(n):
        s += math.sqrt(i + 1.0)
    return s


@numba.njit(cache=True)
def _serial_work(n):
    s = 0.0
    for i in range(n):
        s += math.sqrt(i + 1.0)
    return s


def cpu_share(seconds: float = 0.3) -> float:
    """Process CPU time / wall time of a serial loop (1.0 on an idle core)."""
    _serial_work(10)
    n = 1
    while True:
        t0, c0 = time.perf_counter(), time.process_time()
        _serial_work(n)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        if wall > seconds or n > 1 << 34:
            return cpu / wall if wall > 0 else 1.0
        n *= 4


class Phases:
    """Exclusive wall time per named phase: wrapped callables charge their own time,
    less the time of wrapped callables they call, to their phase."""

    def __init__(self):
        self.totals: dict[str, float] = defaultdict(float)
        self.calls: dict[str, int] = defaultdict(int)
        self._stack: list[float] = []
        self.enabled = True

    def wrap(self, phase: str, fn):
        def timed(*args, **kwargs):
            if not self.enabled:
                return fn(*args, **kwargs)
            t0 = time.perf_counter()
            self._stack.append(0.0)
            try:
                return fn(*args, **kwargs)
            finally:
                elapsed = time.perf_counter() - t0
                inner = self._stack.pop()
                self.totals[phase] += elapsed - inner
                self.calls[phase] += 1
                if self._stack:
                    self._stack[-1] += elapsed
        return timed

    def reset(self) -> None:
        self.totals.clear()
        self.calls.clear()


class _JitProxy:
    """A generated module whose loops are timed by phase."""

    def __init__(self, module, phases: Phases, names: dict[str, str]):
        self._module = module
        for name, phase in names.items():
            if hasattr(module, name):
                setattr(self, name, phases.wrap(phase, getattr(module, name)))

    def __getattr__(self, name):
        return getattr(self._module, name)


#: loop name in the generated modules -> phase
LOOP_PHASES = {"density_summation": "density", "eigen_frames": "gradients", "pairwise_gradients": "gradients",
               "method1_rates": "riemann/force", "method2_rates": "riemann/force", "av_sph_rates": "riemann/force",
               "pairwise_rates": "riemann/force"}
PHASES = ("neighbours", "density", "gradients", "riemann/force", "h + EOS", "integration", "output",
          "other")


def instrument(sim, phases: Phases) -> None:
    """Time the phases of ``sim`` (a framework Simulation); call before ``sim.run``."""
    setup = sim.setup

    def timed_setup():
        setup()
        m = sim.method
        m.jit = _JitProxy(m.jit, phases, LOOP_PHASES)
        m._find_neighbours = phases.wrap("neighbours", m._find_neighbours)
        m.refresh = phases.wrap("h + EOS", m.refresh)
        m.derivatives = phases.wrap("riemann/force", m.derivatives)
        sim.integrator.advance = phases.wrap("integration", sim.integrator.advance)
        for name in ("_guard", "_record", "_snapshot"):
            setattr(sim, name, phases.wrap("output", getattr(sim, name)))
        sim.problem.add_sources = phases.wrap("other", sim.problem.add_sources)

    sim.setup = timed_setup


class StepClock:
    """A gsph plugin recording the wall time at the end of every step; phases are reset
    at the end of the first one (compilation and set-up belong to startup)."""

    def __init__(self, phases: Phases | None = None):
        from framework.hookspecs import hookimpl  # noqa: PLC0415

        self.times: list[float] = []
        self.phases = phases
        self.n_pairs = 0

        class _Plugin:
            @hookimpl
            def gsph_after_step(inner, simulation):  # noqa: N805
                self.times.append(time.perf_counter())
                neighbours = getattr(simulation.method, "neighbours", None)
                self.n_pairs = neighbours.n_pairs if neighbours is not None else 0
                if len(self.times) == 1 and self.phases is not None:
                    self.phases.reset()

        self.plugin = _Plugin()

    def __enter__(self):
        from framework.registry import get_plugin_manager  # noqa: PLC0415

        get_plugin_manager().register(self.plugin)
        return self

    def __exit__(self, *exc):
        from framework.registry import get_plugin_manager  # noqa: PLC0415

        get_plugin_manager().unregister(self.plugin)

    def step_times(self) -> np.ndarray:
        return np.diff(np.array(self.times))


def median(values) -> float:
    values = [v for v in values if v is not None and np.isfinite(v)]
    return float(np.median(values)) if values else float("nan")
