"""Paper-scale black-hole accretion run (Molteni & Bilello Figs. 5-6) for every method.

Runs the ``paper`` preset of the ``black-hole`` problem with each method, stores each
Dataset, prints the acceptance numbers (``problems.black_hole.summary``)
with wall time, particle count and steps, and draws the figures into ``docs/``::

    python -m bench.black_hole_paper [--methods gsph-method2,av-sph] [--n-azimuth 256]
                                     [--t-end 3000] [--sectors 8] [--kernel wendland-c2 --eta 2.0]
                                     [--out out/black_hole] [--figures docs]

Each method runs in its own process (``--workers``, default 1: the machine is shared),
single-threaded numba unless ``--threads`` says otherwise, and writes its netCDF file
snapshot by snapshot (readable while it runs). ``--from-files`` redraws the figures
and the table from stored runs without computing.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

#: label -> [method] section of the run config
METHODS = {
    "gsph-method2": {"name": "gsph-method2", "axes": "cartesian"},
    "gsph-method2-eigen": {"name": "gsph-method2", "axes": "eigen"},
    "gsph-method1": {"name": "gsph-method1"},
    "gsph-pairwise": {"name": "gsph-pairwise"},
    "gsph-pairwise-mc": {"name": "gsph-pairwise", "limiter": "mc"},
    "gsph-pairwise-van-leer": {"name": "gsph-pairwise", "limiter": "van-leer"},
    "av-sph": {"name": "av-sph"},
    "av-sph-monaghan": {"name": "av-sph", "energy": "monaghan"},
}
TARGETS = {"shock_radius_error": 0.10, "lambda_post_max_deviation": 0.02, "mass_flux_max_deviation": 0.05}


def config(label: str, args) -> dict:
    problem = {"name": "black-hole", "preset": "paper", "initial": args.initial}
    if args.n_azimuth:
        problem["n_azimuth"] = args.n_azimuth
    if args.t_end:
        problem["t_end"] = args.t_end
    if args.sectors > 1:
        problem["sectors"] = args.sectors
    cfg = {"problem": problem, "method": dict(METHODS[label]),
           "integrator": {"name": args.integrator}, "run": {"snapshots": args.snapshots, "cfl": args.cfl}}
    if args.floor:
        cfg["run"]["on_instability"] = "floor"
    if args.kernel:
        cfg["kernel"] = {"name": args.kernel}
    if args.eta:
        cfg["method"]["eta"] = args.eta
    return cfg


def run_one(label: str, cfg: dict, out: Path, threads: int) -> dict:
    """Run one method in a fresh interpreter (its own numba threads), return its numbers."""
    path = out / f"{label}.nc"
    code = ("import json, sys; from framework.writer import SnapshotWriter; "
            "from framework.scheduler import Simulation; "
            "Simulation(json.loads(sys.argv[1]), writer=SnapshotWriter(sys.argv[2])).run(progress=False)")
    env = {**os.environ, "NUMBA_NUM_THREADS": str(threads)}
    proc = subprocess.run([sys.executable, "-c", code, json.dumps(cfg), str(path)], env=env,
                          capture_output=True, text=True)
    if proc.returncode != 0:
        return {"label": label, "error": proc.stderr.strip().splitlines()[-1:] or ["failed"]}
    return numbers(label, path)


def numbers(label: str, path: Path) -> dict:
    from framework.output import open_run  # noqa: PLC0415
    from problems.black_hole import summary  # noqa: PLC0415

    ds = open_run(path)
    particles_ever = int(ds.sizes["particle"])
    ds = ds.drop_vars([name for name, var in ds.variables.items() if "particle" in var.dims])
    out = {"label": label, "path": str(path), "status": ds.attrs["status"], "message": ds.attrs.get("message", ""),
           "wall_time": float(ds.attrs["wall_time"]),
           "steps": int(ds.attrs["steps"]), "final_time": float(ds.attrs["final_time"]),
           "particles_max": int(ds["n_fluid"].max()), "particles_ever": particles_ever}
    try:
        out.update(summary(ds))
    except ValueError as exc:
        out["summary_error"] = str(exc)
    return out


def report(rows: list[dict]) -> str:
    head = (f"{'method':<20} {'status':<10} {'t_end':>7} {'steps':>7} {'wall s':>8} {'N fluid':>8} "
            f"{'r_s mean':>8} {'std':>6} {'err %':>7} {'dlam max %':>10} {'dMdot max %':>11} "
            f"{'dM fluid %':>10} {'books':>5}")
    lines = [head, "-" * len(head)]
    for row in rows:
        if "error" in row:
            lines.append(f"{row['label']:<20} error: {' '.join(row['error'])}")
            continue
        g = lambda key, scale=1.0, row=row: row.get(key, float("nan")) * scale  # noqa: E731
        lines.append(f"{row['label']:<20} {row['status']:<10} {g('final_time'):>7.0f} {row['steps']:>7d} "
                     f"{g('wall_time'):>8.0f} {row.get('particles_final', 0):>8d} "
                     f"{g('shock_radius_mean'):>8.2f} {g('shock_radius_std'):>6.2f} "
                     f"{g('shock_radius_error', 100):>7.1f} {g('lambda_post_max_deviation', 100):>10.1f} "
                     f"{g('mass_flux_max_deviation', 100):>11.1f} {g('fluid_mass_drift', 100):>10.1f} "
                     f"{g('bookkeeping_residual'):>5.0f}")
    lines.append("")
    lines.append("targets: |r_s error| < 10 %, post-shock |dlambda| < 2 %, mass flux within 5 % "
                 "of the injection rate (last third of the run); bookkeeping residual 0")
    for row in rows:
        if "error" in row or "shock_radius_error" not in row:
            continue
        verdict = {key: abs(row[key]) < limit for key, limit in TARGETS.items()}
        lines.append(f"  {row['label']:<20} " + ", ".join(f"{k}: {'pass' if v else 'FAIL'}" for k, v in verdict.items()))
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--methods", default=",".join(METHODS), help=f"comma-separated, from {', '.join(METHODS)}")
    parser.add_argument("--n-azimuth", type=int, default=None, help="particles per ring (default: the preset's)")
    parser.add_argument("--t-end", type=float, default=None, help="end time (default: the preset's)")
    parser.add_argument("--sectors", type=int, default=1,
                        help="simulate one sector of 2 pi / sectors (rotational-periodic; default: the full disc)")
    parser.add_argument("--initial", default="shocked", choices=("shocked", "pre-shock", "empty"))
    parser.add_argument("--integrator", default="predictor-corrector")
    parser.add_argument("--cfl", type=float, default=0.3)
    parser.add_argument("--snapshots", type=int, default=31,
                        help="snapshots (the output grows with them: about 2 GB per run at 31 with splitting)")
    parser.add_argument("--floor", action="store_true", help="run.on_instability = 'floor'")
    parser.add_argument("--kernel", default=None, help="kernel name (default: cubic-spline)")
    parser.add_argument("--eta", type=float, default=None, help="method.eta, h = eta (m/rho)^(1/2)")
    parser.add_argument("--out", default="out/black_hole", help="folder for the netCDF runs")
    parser.add_argument("--figures", default="docs", help="folder for the PNG figures ('' for none)")
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--threads", type=int, default=1, help="numba threads per run")
    parser.add_argument("--from-files", action="store_true", help="only redraw from the stored runs")
    args = parser.parse_args(argv)
    labels = [m.strip() for m in args.methods.split(",") if m.strip()]
    unknown = sorted(set(labels) - set(METHODS))
    if unknown:
        parser.error(f"unknown method label(s) {unknown}; valid: {', '.join(METHODS)}")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    if args.from_files:
        rows = [numbers(label, out / f"{label}.nc") for label in labels if (out / f"{label}.nc").exists()]
    else:
        with ProcessPoolExecutor(max_workers=args.workers) as pool:
            futures = [pool.submit(run_one, label, config(label, args), out, args.threads) for label in labels]
            rows = [f.result() for f in futures]
    print(report(rows))
    (out / "summary.json").write_text(json.dumps(rows, indent=1, default=float))
    if args.figures:
        from framework.output import open_run  # noqa: PLC0415
        from problems.black_hole.plots import save_figures  # noqa: PLC0415

        runs = {row["label"]: open_run(row["path"]) for row in rows if "path" in row}
        for path in save_figures(runs, args.figures, prefix="black_hole"):
            print("figure:", path)
    print(f"total wall time {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
