"""Snapshot I/O: what reading a run back and writing its snapshots cost, as ratios measured in one run.

- ``read``: loading every position of a 1400-snapshot 1D output against loading its density
  (target <= 2: positions are chunked per whole snapshot like every variable);
- ``write``: a 200-snapshot Sod run (N = 800) against a 2-snapshot one with the same steps,
  in-process and warm, the fastest of interleaved rounds (target <= 1.3: snapshots cost
  about their compressed bytes);
- ``size``: the file of a black-hole run (changing particle set, stored ragged) against the
  same Dataset in the dense uncompressed layout files had before (target <= 0.1).
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

SOD = {"problem": {"name": "sod", "preset": "standard"}, "method": {"name": "gsph-method2"},
       "riemann": {"name": "hllc"}}
TARGETS = {"read": 2.0, "write": 1.3, "size": 0.1}


def _run(cfg: dict, out: Path):
    from framework.scheduler import Simulation  # noqa: PLC0415
    from framework.writer import SnapshotWriter  # noqa: PLC0415

    t0 = time.perf_counter()
    ds = Simulation(cfg, writer=SnapshotWriter(out)).run(progress=False)
    return time.perf_counter() - t0, ds


def read_ratio(tmp: Path, snapshots: int = 1400) -> dict:
    import xarray as xr  # noqa: PLC0415

    out = tmp / "many.nc"
    _run({**SOD, "problem": {**SOD["problem"], "n_particles": 200},
          "run": {"snapshots": snapshots, "dt": 0.2 / snapshots / 2}}, out)
    seconds = {}
    for name in ("density", "position"):
        with xr.open_dataset(out, engine="netcdf4") as ds:
            t0 = time.perf_counter()
            ds[name].load()
            seconds[name] = time.perf_counter() - t0
    return {"row": "read", "snapshots": snapshots, "density_s": seconds["density"],
            "position_s": seconds["position"], "ratio": seconds["position"] / seconds["density"]}


def write_ratio(tmp: Path, n: int = 800, snapshots: int = 200, rounds: int = 3) -> dict:
    # two steps between snapshots: both runs take the same steps, the ratio is the output's
    cfg = {**SOD, "problem": {**SOD["problem"], "n_particles": n},
           "run": {"t_end": 0.1, "dt": 0.1 / (2 * (snapshots - 1))}}
    _run({**cfg, "run": {**cfg["run"], "snapshots": 2}}, tmp / "warm.nc")  # compiles
    few, many = [], []  # interleaved rounds, the fastest of each (the machine may be shared)
    for _ in range(rounds):
        seconds, ds_few = _run({**cfg, "run": {**cfg["run"], "snapshots": 2}}, tmp / "few.nc")
        few.append(seconds)
        seconds, ds_many = _run({**cfg, "run": {**cfg["run"], "snapshots": snapshots}}, tmp / "many.nc")
        many.append(seconds)
    few, many = min(few), min(many)
    return {"row": "write", "n_particles": n, "snapshots": snapshots, "rounds": rounds, "few_s": few, "many_s": many,
            "steps": ds_many.attrs["steps"], "io_time_few": ds_few.attrs["io_time"],
            "io_time_many": ds_many.attrs["io_time"], "ratio": many / few}


def size_ratio(tmp: Path, t_end: float = 40.0, snapshots: int = 5) -> dict:
    from framework.config import RunConfig  # noqa: PLC0415
    from framework.output import DIAGNOSTICS, open_run  # noqa: PLC0415

    root = Path(__file__).resolve().parents[1]
    cfg = RunConfig.load(root / "problems" / "black_hole" / "black_hole.toml",
                         [f"run.t_end={t_end}", f"run.snapshots={snapshots}"])
    out, old = tmp / "bh.nc", tmp / "bh_dense.nc"
    _run(cfg, out)
    ds = open_run(out)
    unlimited = [d for d in ("time", "particle", "step") if d in ds.dims]
    ds.to_netcdf(old, engine="netcdf4", unlimited_dims=unlimited,
                 encoding={name: {"zlib": False} for name in ds.data_vars if name not in DIAGNOSTICS})
    return {"row": "size", "t_end": t_end, "snapshots": snapshots, "ragged_bytes": out.stat().st_size,
            "dense_bytes": old.stat().st_size, "ratio": out.stat().st_size / old.stat().st_size}


def measure(quick: bool = False) -> list[dict]:
    with tempfile.TemporaryDirectory(prefix="gsph-bench-io-") as tmp:
        tmp = Path(tmp)
        rows = [read_ratio(tmp, 140 if quick else 1400),
                write_ratio(tmp, 200 if quick else 800, 20 if quick else 200, 1 if quick else 3),
                size_ratio(tmp, 6.0 if quick else 40.0, 4 if quick else 5)]
    for row in rows:
        row["target"] = TARGETS[row["row"]]
    return rows


def main() -> int:
    for row in measure():
        print(f"{row['row']:<6} ratio {row['ratio']:.3f} (target <= {row['target']:g})  {row}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
