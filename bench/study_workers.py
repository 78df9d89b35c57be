"""Study parallelism benchmark: the paper's 8-variant Sod study in-process against ``--workers 2``.

gsph-method2 and gsph-pairwise x HLLC and exact x N = 1600, 3200 on the paper's Sod tube
(studies/sod_methods.toml's base). Both studies run with a warm disk cache (a one-step
warm-up study first), in that order; the ratio is the ``--workers 2`` study's wall time
over the in-process one's (target <= 0.6 on two cores), printed with each study's
speed-up against its own serial sum and the longest variant.
"""

from __future__ import annotations

import time

import numpy as np

#: the 8 variants; base as in studies/sod_methods.toml
STUDY = {
    "study": {"name": "paper-sod-8", "grid": 0, "particles": False},
    "base": {"problem": {"name": "sod", "preset": "paper"}, "kernel": "cubic-spline", "integrator": "euler",
             "run": {"cfl": 0.3, "snapshots": 1}},
    "matrix": {"method": ["gsph-method2", "gsph-pairwise"], "riemann": ["hllc", "exact"],
               "problem.n_particles": [1600, 3200]},
}
TARGET = 0.6


def measure(quick: bool = False, workers: int = 2, log=print) -> dict:
    """Wall time of the study in-process and on ``workers`` local Dask workers, and their ratio."""
    from framework.study import compare, execute  # noqa: PLC0415

    study = STUDY
    if quick:
        study = {**STUDY, "matrix": {**STUDY["matrix"], "problem.n_particles": [100, 200]},
                 "base": {**STUDY["base"], "run": {**STUDY["base"]["run"], "t_end": 0.5}}}
    compare({**study, "base": {**study["base"], "run": {**study["base"]["run"], "max_steps": 1}}})  # fill caches
    execute._WARMED.clear()  # the in-process study warms up (loads from the disk cache) as the workers do
    row: dict = {"variants": 8, "n_workers": workers, "target": TARGET}
    for name, kwargs in (("in_process", {}), ("dask", {"workers": workers})):
        t0 = time.perf_counter()
        ds = compare(study, **kwargs)
        wall = time.perf_counter() - t0
        longest = int(np.argmax(ds["task_time"].values))
        row[name] = {"wall_time": wall, "serial_time": ds.attrs["serial_time"], "speedup": ds.attrs["speedup"],
                     "completed": int(ds.attrs["n_completed"]), "longest": str(ds["label"].values[longest]),
                     "longest_time": float(ds["task_time"].values[longest])}
        log(f"  {name:<10}: {wall:6.1f} s (serial sum {ds.attrs['serial_time']:.1f} s, speed-up "
            f"{ds.attrs['speedup']:.2f}x; longest {row[name]['longest']}: {row[name]['longest_time']:.1f} s)")
    row["ratio"] = row["dask"]["wall_time"] / row["in_process"]["wall_time"]
    log(f"  --workers {workers} / in-process: {row['ratio']:.2f} (target <= {TARGET})")
    return row
