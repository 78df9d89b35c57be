"""Study execution: each variant run by the same task, in this process or on Dask, with progress.

:func:`run_variant` reduces one run to metrics and final particle states (plain data).
Cost is measured without compilation: before the first variant of a component
combination runs in a process, a one-step warm-up run of it compiles (or loads from
the disk cache) every numba loop it uses; that time is ``compile_time``. The measured
run that follows is timed separately (``wall_time`` = ``startup_time`` +
``loop_time``), and the number of numba compilations during it is recorded
(``jit_compiles``, 0 when the warm-up did its job).
"""

from __future__ import annotations

import json
import os
import socket
import sys
import time
from typing import Any

import numpy as np

from framework.config import ConfigError
from framework.study.config import StudyConfig
from framework.study.dataset import FIELDS, NORMS, assemble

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
    """Run one variant and reduce it to metrics and final particle states (plain data).

    Never raises for a failing run: the status and message are part of the result.
    Importable by reference, so Dask workers run exactly this function.
    """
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

        sim = Simulation(cfg)
        with _CompileCounter() as counter:
            ds = sim.run(progress=False)
        result.update(status=ds.attrs["status"], message=ds.attrs["message"])
        m = result["metrics"]
        for name in ("wall_time", "startup_time", "loop_time", "steps", "final_time", "numba_threads",
                     "particle_steps_per_second", "mass_drift", "energy_drift", "momentum_drift"):
            m[name] = ds.attrs.get(name, np.nan)
        m.update(compile_time=compile_time, jit_compiles_warmup=warm_compiles, jit_compiles=counter.count,
                 total_time=compile_time + m["wall_time"], t_end=float(sim.t_end))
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
        if result["status"] == "interrupted":
            result["message"] = result["message"] or "interrupted"
    except KeyboardInterrupt:
        result.update(status="interrupted", message="interrupted")
    except Exception as exc:  # noqa: BLE001 - a broken variant must not abort the study
        result.update(status="failed", message=f"{type(exc).__name__}: {exc}")
    return result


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
            overrides: list[str] | None = None):
    """Run every variant of ``study`` (StudyConfig, dict or TOML path) -> one xarray.Dataset.

    ``workers=N`` runs the variants on a local Dask cluster of N single-threaded worker
    processes on loopback; ``scheduler="tcp://host:port"`` submits them to an existing
    Dask scheduler; neither runs them in this process. Failed variants are kept with
    their status and message. Ctrl-C stops the study: what ran is returned, the rest
    has status ``interrupted``.
    """
    study = StudyConfig.load(study, overrides)
    variants = study.variants()
    if workers is not None and scheduler is not None:
        raise ValueError("give workers (a local cluster) or scheduler (an existing one), not both")
    if workers is not None and (not isinstance(workers, int) or workers < 1):
        raise ValueError(f"workers must be a positive integer, got {workers!r}")
    t0 = time.perf_counter()
    results: dict[int, dict] = {}
    bar = _variant_bar(len(variants), study.study.name, progress)
    interrupted = False
    try:
        if workers is None and scheduler is None:
            executor = "in-process"
            interrupted = _run_in_process(study, variants, results, bar)
        else:
            executor, interrupted = _run_dask(study, variants, results, bar, workers, scheduler)
    finally:
        if bar is not None:
            bar.close()
    for v in variants:
        if v.index not in results:
            results[v.index] = {"index": v.index, "status": STATUS_NOT_RUN, "message": "study interrupted before "
                                "this variant finished", "metrics": {}, "final": None, "snapshots": None, "worker": ""}
    return assemble(study, variants, [results[v.index] for v in variants], executor=executor,
                    wall_time=time.perf_counter() - t0, interrupted=interrupted)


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


def _run_in_process(study, variants, results, bar) -> bool:
    try:
        for v in variants:
            result = run_variant(v.payload(study))
            if result["status"] == "interrupted":
                return True
            results[v.index] = result
            _tick(bar, result, v.label)
    except KeyboardInterrupt:
        return True
    return False


def _run_dask(study, variants, results, bar, workers, scheduler) -> tuple[str, bool]:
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
    futures = {}
    try:
        for v in variants:
            fut = client.submit(run_variant, v.payload(study), pure=False,
                                key=f"gsph-variant-{v.index}-{os.getpid()}-{time.time_ns()}")
            futures[fut] = v
        for fut in as_completed(list(futures)):
            v = futures[fut]
            try:
                result = fut.result()
            except Exception as exc:  # noqa: BLE001 - e.g. a worker that died running it
                result = {"index": v.index, "status": "failed", "message": f"{type(exc).__name__}: {exc}",
                          "metrics": {}, "final": None, "snapshots": None, "worker": ""}
            results[v.index] = result
            _tick(bar, result, v.label)
        return executor, False
    except KeyboardInterrupt:
        for fut in futures:
            fut.cancel()
        return executor, True
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
