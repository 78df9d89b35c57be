"""Study execution: each variant run by the same task, in this process or on Dask, with progress.

:func:`run_variant` reduces one run to metrics and final particle states (plain data).
Cost is measured without compilation: before the first variant of a component
combination runs in a process, a one-step warm-up run of it compiles (or loads from
the disk cache) every numba loop it uses; that time is ``compile_time``. The measured
runs that follow (``repeat`` of them) are timed separately (``wall_time`` =
``startup_time`` + ``loop_time``, medians; ``loop_time`` is the cost axis), and the
number of numba compilations during them is recorded (``jit_compiles``, 0 when the
warm-up did its job). :func:`compare` runs the variants, writes each finished one
through :class:`~framework.study.store.StudyStore` and stops cleanly on a signal.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import socket
import sys
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

from framework.config import ConfigError
from framework.study.config import StudyConfig
from framework.study.cost import estimate
from framework.study.dataset import FIELDS, NORMS, assemble
from framework.study.store import StudyStore

STATUS_NOT_RUN = "interrupted"

# -- running one variant (the task every executor runs) ---------------------------------------
_WARMED: set[str] = set()


def _warm_key(cfg: dict) -> str:
    """What selects compiled code: the components and their parameters, not sizes or times."""
    parts = {k: cfg.get(k) for k in ("method", "riemann", "kernel", "integrator")}
    parts["problem"] = cfg["problem"]["name"]
    parts["fixed_dt"] = cfg["run"].get("dt") is not None
    return json.dumps(parts, sort_keys=True)


class _CompileCounter:
    """Counts numba compilations (not cache loads) while installed."""

    def __init__(self):
        from numba.core import event  # noqa: PLC0415

        class Listener(event.Listener):
            def on_start(inner, ev):  # noqa: N805
                self.count += 1

            def on_end(inner, ev):  # noqa: N805
                pass

        self.count = 0
        self._cm = event.install_listener("numba:compile", Listener())

    def __enter__(self):
        self._cm.__enter__()
        return self

    def __exit__(self, *exc):
        return self._cm.__exit__(*exc)


def _warm_up(cfg: dict) -> tuple[float, int]:
    """Run one step of ``cfg`` so every loop it needs is compiled or loaded; (seconds, compiles)."""
    from framework.scheduler import Simulation  # noqa: PLC0415

    warm = json.loads(json.dumps(cfg))
    warm["run"].update(max_steps=1, snapshots=1, progress=False, output=None)
    t0 = time.perf_counter()
    with _CompileCounter() as counter:
        try:
            ds = Simulation(warm).run(progress=False)
            if ds.attrs.get("status") == "interrupted":
                raise KeyboardInterrupt
        except KeyboardInterrupt:
            raise
        except Exception:  # noqa: BLE001 - the measured run reports the failure
            pass
    return time.perf_counter() - t0, counter.count


def run_variant(payload: dict) -> dict:
    """Run one variant ``repeat`` times and reduce it to metrics and final particle states (plain data).

    Metrics and states are the first run's; every later run must reproduce them bitwise
    (else the variant fails, naming the first difference); the timings are the median
    over the runs, with the loop time's minimum and maximum. Never raises for a failing
    run: the status and message are part of the result. Importable by reference, so
    Dask workers run exactly this function.
    """
    started = time.perf_counter()
    index, cfg = payload["index"], payload["config"]
    result: dict[str, Any] = {"index": index, "status": "failed", "message": "", "metrics": {},
                              "final": None, "snapshots": None, "worker": f"{socket.gethostname()}:{os.getpid()}"}
    try:
        key = _warm_key(cfg)
        compile_time, warm_compiles = 0.0, 0
        if key not in _WARMED:
            compile_time, warm_compiles = _warm_up(cfg)
            _WARMED.add(key)
        from framework.scheduler import Simulation  # noqa: PLC0415

        repeats = int(payload.get("repeat", 1))
        timings, first = [], None
        for k in range(repeats):
            sim = Simulation(cfg)
            with _CompileCounter() as counter:
                ds = sim.run(progress=False)
            timings.append({name: float(ds.attrs.get(name, np.nan)) for name in _TIMINGS} | {"compiles": counter.count})
            if ds.attrs["status"] == "interrupted":
                result.update(status="interrupted", message=ds.attrs["message"] or "interrupted")
                return result
            if first is None:
                first = _fingerprint(ds)
                _reduce(result, ds, sim, payload)
                if result["status"] != "completed":
                    break
                continue
            differs = _first_difference(first, _fingerprint(ds))
            if differs:
                result.update(status="failed", message=f"not reproducible: repeat {k + 1} of {repeats} differs "
                              f"from repeat 1 in {differs} (metrics must agree bitwise between repeats)")
                break
        m = result["metrics"]
        m.update(_median_timings(timings, m.get("particle_steps_per_second", np.nan)))
        m.update(compile_time=compile_time, jit_compiles_warmup=warm_compiles,
                 total_time=compile_time + m["wall_time"])
    except KeyboardInterrupt:
        result.update(status="interrupted", message="interrupted")
    except Exception as exc:  # noqa: BLE001 - a broken variant must not abort the study
        result.update(status="failed", message=f"{type(exc).__name__}: {exc}")
    result["metrics"]["task_time"] = time.perf_counter() - started
    return result


_TIMINGS = ("wall_time", "startup_time", "loop_time")
_STATE = ("position", "velocity", "density", "pressure", "internal_energy", "smoothing_length")


def _reduce(result: dict, ds, sim, payload: dict) -> None:
    """Status, metrics, shock-window errors and particle states of the first run into ``result``."""
    result.update(status=ds.attrs["status"], message=ds.attrs["message"])
    m = result["metrics"]
    for name in ("steps", "final_time", "numba_threads", "particle_steps_per_second", "mass_drift",
                 "energy_drift", "momentum_drift"):
        m[name] = ds.attrs.get(name, np.nan)
    m["t_end"] = float(sim.t_end)
    for norm in NORMS:
        for field in FIELDS:
            for suffix in ("", "_weighted"):
                m[f"{norm}_{field}{suffix}"] = ds.attrs.get(f"{norm}_{field}{suffix}", np.nan)
    if ds.sizes.get("time", 0):  # a run that failed before its first snapshot has none
        problem = sim.problem
        window = _shock_window(problem, float(ds["time"].values[-1]), payload)
        if window is not None:
            from framework.metrics import run_errors  # noqa: PLC0415

            m["shock_lo"], m["shock_hi"] = window
            for name, value in run_errors(ds, problem, window=window).items():
                weighted = name.endswith("_weighted")
                m[name.removesuffix("_weighted") + ("_shock_weighted" if weighted else "_shock")] = value
        keep = ~ds["boundary"].values.astype(bool)
        result["final"] = _particles(ds.isel(time=-1), keep)
        if payload.get("snapshots"):
            result["snapshots"] = [_particles(ds.isel(time=i), keep) for i in range(ds.sizes["time"])]


def _fingerprint(ds) -> dict[str, Any]:
    """What a repeat must reproduce bitwise: the run's non-timing metrics and its last snapshot."""
    out = {name: ds.attrs.get(name) for name in ("status", "steps", "final_time", "mass_drift", "energy_drift",
                                                 "momentum_drift")}
    out.update({name: value for name, value in ds.attrs.items() if name.startswith(NORMS)})
    if ds.sizes.get("time", 0):
        last = ds.isel(time=-1)
        out.update({name: last[name].values for name in _STATE if name in last})
    return out


def _first_difference(a: dict, b: dict) -> str | None:
    for name in sorted(set(a) | set(b)):
        x, y = a.get(name), b.get(name)
        if isinstance(x, str) or isinstance(y, str) or x is None or y is None:
            same = x == y
        else:
            same = np.array_equal(np.asarray(x), np.asarray(y), equal_nan=True)
        if not same:
            return name
    return None


def _median_timings(timings: list[dict], first_rate: float) -> dict[str, Any]:
    """Median wall, start-up and loop time over the repeats, the loop time's spread, and the
    particle-step rate of the median loop time (the first run's rate times its loop time)."""
    out: dict[str, Any] = {name: float(np.median([t[name] for t in timings])) for name in _TIMINGS}
    loops = [t["loop_time"] for t in timings]
    out.update(loop_time_min=float(np.min(loops)), loop_time_max=float(np.max(loops)), repeats=len(timings),
               jit_compiles=int(sum(t["compiles"] for t in timings)))
    if out["loop_time"] != loops[0] and np.isfinite(first_rate) and out["loop_time"] > 0:
        out["particle_steps_per_second"] = float(first_rate * loops[0] / out["loop_time"])
    return out


def _particles(snap, keep) -> dict:
    out = {"time": float(snap["time"]), "position": snap["position"].values[keep],
           "velocity": snap["velocity"].values[keep]}
    for name in ("density", "pressure", "internal_energy", "smoothing_length"):
        out[name] = snap[name].values[keep]
    finite = np.isfinite(out["density"])
    return {k: (v[finite] if isinstance(v, np.ndarray) else v) for k, v in out.items()}


def _extent(problem) -> tuple[float, float]:
    """The problem's x range: its ``domain`` parameter, else the initial fluid particles'
    extent (so that the window does not move with resolution where a domain is given)."""
    domain = getattr(problem.params, "domain", None)
    if isinstance(domain, (tuple, list)) and len(domain) == 2 and all(isinstance(v, (int, float)) for v in domain):
        return float(domain[0]), float(domain[1])
    init = problem.initial_particles()
    x = init.position[~init.fixed, 0]
    return float(np.min(x)), float(np.max(x))


def _shock_window(problem, t: float, payload: dict):
    """The window of the shock-front errors: given, or around the largest exact pressure jump."""
    window = payload.get("shock_window")
    if window is None or window == "none":
        return None
    if window != "auto":
        return (float(window[0]), float(window[1]))
    if t <= 0:
        return None
    lo, hi = _extent(problem)
    fine = np.linspace(lo, hi, 8193)
    exact = problem.exact(t, fine.reshape(-1, 1))
    if exact is None:
        return None
    jump = np.abs(np.diff(np.asarray(exact["pressure"], float)))
    if not np.any(jump > 0):
        return None
    k = int(np.argmax(jump))
    centre = 0.5 * (fine[k] + fine[k + 1])
    half = payload["shock_halfwidth"] * (hi - lo)
    return (centre - half, centre + half)


# -- executors --------------------------------------------------------------------------------
def compare(study, workers: int | None = None, scheduler: str | None = None, progress: bool | None = None,
            overrides: list[str] | None = None, output: str | Path | None = None, resume: bool = False):
    """Run every variant of ``study`` (StudyConfig, dict or TOML path) -> one xarray.Dataset.

    ``workers=N`` runs the variants on a local Dask cluster of N single-threaded worker
    processes on loopback; ``scheduler="tcp://host:port"`` submits them to an existing
    Dask scheduler; without either they run in this process, in study order. On Dask
    the variants start longest first (:mod:`~framework.study.cost`), one per worker
    thread at a time. Failed variants are kept with their status and message. A stop
    signal (Ctrl-C, SIGTERM, SIGHUP) stops the study: what finished is kept, the rest
    has status ``interrupted``.

    With ``output``, each finished variant is written at once to ``output``'s parts
    directory (:mod:`~framework.study.store`), the Dataset to ``output`` at the end, and
    the parts are removed unless the study was interrupted; ``resume=True`` reuses the
    finished parts of the same variants and runs only the rest. The caller owns the
    output path (``gsph compare`` holds its lock and applies the overwrite rules).
    """
    study = StudyConfig.load(study, overrides)
    variants = study.variants()
    if workers is not None and scheduler is not None:
        raise ValueError("give workers (a local cluster) or scheduler (an existing one), not both")
    if workers is not None and (not isinstance(workers, int) or workers < 1):
        raise ValueError(f"workers must be a positive integer, got {workers!r}")
    if resume and output is None:
        raise ValueError("resume needs the output whose finished variants it reuses")
    t0 = time.perf_counter()
    store = StudyStore(output) if output is not None else None
    results: dict[int, dict] = store.begin(study, variants, resume) if store is not None else {}
    resumed = len(results)
    local = workers is None and scheduler is None
    # in series the order does not change the total; in parallel the longest go first
    todo = [v for v in (variants if local else longest_first(variants)) if v.index not in results]
    bar = _variant_bar(len(todo), study.study.name, progress)
    stop = _StudySignals()

    def finish(v, result: dict) -> None:
        results[v.index] = result
        if store is not None:
            with stop.deferred():
                store.add(v, result)
        _tick(bar, result, v.label)

    with stop:
        try:
            if local:
                executor = "in-process"
                stopped = _run_in_process(study, todo, finish)
            else:
                executor, stopped = _run_dask(study, todo, finish, workers, scheduler)
        finally:
            stop.ignore()  # from here on the study only records and writes what it has
            if bar is not None:
                bar.close()
        ran = [results[v.index] for v in todo if v.index in results]
        for v in variants:
            if v.index not in results:
                results[v.index] = {"index": v.index, "status": STATUS_NOT_RUN, "message": "study interrupted "
                                    "before this variant finished", "metrics": {}, "final": None, "snapshots": None,
                                    "worker": ""}
        wall = time.perf_counter() - t0
        serial = float(sum(r["metrics"].get("task_time", 0.0) for r in ran))
        message = "" if stopped is None else _interruption(stop.received, stopped)
        ds = assemble(study, variants, [results[v.index] for v in variants], executor=executor, wall_time=wall,
                      interrupted=stopped is not None, message=message, serial_time=serial, resumed=resumed)
        if output is not None:
            from framework.writer import write_netcdf  # noqa: PLC0415

            write_netcdf(ds, output)
            if stopped is None:
                store.discard()
    return ds


def longest_first(variants: list) -> list:
    """The variants by estimated cost, longest first (ties and unestimable ones in study order)."""
    def cost(v) -> float:
        try:
            return estimate(v.config)
        except Exception:  # noqa: BLE001 - an estimate only orders; the run reports real errors
            return 0.0

    costs = {v.index: cost(v) for v in variants}
    return sorted(variants, key=lambda v: (-costs[v.index], v.index))


class _StudySignals:
    """While a study runs, the first stop signal raises KeyboardInterrupt (Ctrl-C's behaviour
    for SIGTERM and SIGHUP too), except inside :meth:`deferred` (writing a finished variant),
    which raises it once the write is done, and after :meth:`ignore` (assembling and writing
    the study); later signals are ignored, so the files stay consistent. Main thread only."""

    def __init__(self):
        self.received = 0
        self._deferring = False
        self._ignoring = False
        self._previous: dict = {}

    def handler(self, signum, frame):
        if self.received:
            return
        self.received = signum
        if not (self._deferring or self._ignoring):
            raise KeyboardInterrupt

    def ignore(self) -> None:
        self._ignoring = True

    @contextlib.contextmanager
    def deferred(self):
        self._deferring = True
        try:
            yield
        finally:
            self._deferring = False
        if self.received and not self._ignoring:
            raise KeyboardInterrupt

    def __enter__(self):
        from framework.scheduler import STOP_SIGNALS  # noqa: PLC0415

        if threading.current_thread() is threading.main_thread():
            self._previous = {sig: signal.signal(sig, self.handler) for sig in STOP_SIGNALS}
        return self

    def __exit__(self, *exc):
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)
        return False


def _variant_bar(total: int, name: str, enabled: bool | None):
    if enabled is None:
        enabled = sys.stderr.isatty()
    if not enabled:
        return None
    from tqdm import tqdm  # noqa: PLC0415

    return tqdm(total=total, desc=name, unit="variant", dynamic_ncols=True)


def _tick(bar, result: dict, label: str) -> None:
    if bar is not None:
        bar.set_postfix_str(f"{result['status']}: {label}"[:60], refresh=False)
        bar.update(1)


def _interruption(signum: int, message: str) -> str:
    """``interrupted by SIGTERM``: the signal the study got, or the one that stopped a run here."""
    if signum:
        return f"interrupted by {signal.Signals(signum).name}"
    by = message.rpartition(" by ")[2]
    return f"interrupted by {by}" if by.startswith("SIG") else "interrupted"


def _run_in_process(study, todo, finish) -> str | None:
    """Run ``todo`` here, in order; the interruption message if stopped, else None."""
    for v in todo:
        try:
            result = run_variant(v.payload(study))
        except KeyboardInterrupt:
            return "interrupted"
        if result["status"] == "interrupted":
            return result["message"] or "interrupted"
        try:
            finish(v, result)
        except KeyboardInterrupt:
            return "interrupted"
    return None


def _run_dask(study, todo, finish, workers, scheduler) -> tuple[str, str | None]:
    """Run ``todo`` on Dask, in order, one variant per worker thread at a time (so the
    longest ones start first everywhere); (executor, interruption message or None)."""
    try:
        from distributed import Client, LocalCluster, as_completed  # noqa: PLC0415
    except ImportError:
        raise ConfigError("running on Dask needs dask[distributed]: pip install 'gsph[dist]'") from None
    import logging  # noqa: PLC0415

    cluster = None
    if scheduler is None:
        env = {k: v for k, v in os.environ.items() if k.startswith(("GSPH_", "NUMBA_"))}
        # N single-threaded worker processes share the cores: cap each one's numba pool
        env.setdefault("NUMBA_NUM_THREADS", str(max(1, (os.cpu_count() or 1) // workers)))
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                               dashboard_address=None, silence_logs=logging.ERROR, env=env)
        client = Client(cluster)
        executor = f"dask LocalCluster ({workers} worker processes on loopback)"
    else:
        try:
            client = Client(scheduler, timeout="20s")
        except (OSError, TimeoutError) as exc:
            raise ConfigError(f"cannot connect to the Dask scheduler {scheduler!r}: {exc}") from None
        executor = f"dask scheduler {scheduler}"
    pending = list(todo)
    running: dict = {}
    done = as_completed()

    def submit() -> None:
        slots = workers or max(1, sum(client.nthreads().values()))
        while pending and len(running) < slots:
            v = pending.pop(0)
            fut = client.submit(run_variant, v.payload(study), pure=False,
                                key=f"gsph-variant-{v.index}-{os.getpid()}-{time.time_ns()}")
            running[fut] = v
            done.add(fut)

    try:
        submit()
        for fut in done:
            v = running.pop(fut)
            try:
                result = fut.result()
            except Exception as exc:  # noqa: BLE001 - e.g. a worker that died running it
                result = {"index": v.index, "status": "failed", "message": f"{type(exc).__name__}: {exc}",
                          "metrics": {}, "final": None, "snapshots": None, "worker": ""}
            finish(v, result)
            submit()
        return executor, None
    except KeyboardInterrupt:
        for fut in running:
            fut.cancel()
        return executor, "interrupted"
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
