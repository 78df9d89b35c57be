"""gsph benchmarks: what ``python -m bench`` and ``gsph bench`` run.

Sections (all by default, or ``--only``):

- ``targets``  the standard Sod of the targets (N = 720, 1500 steps of 1e-4): loop time of
               Method 2 + HLLC and Method 1 + exact, default threads and 2 threads;
- ``steps``    time per step and per particle-step of each method x solver in 1D
               (N = 720, 1e4, 1e5) and 2D (1e4, 1e5; 1e6 with ``--large``), phase shares;
- ``ceiling``  our step against the hand-fused bare numba step (bench/fused.py);
- ``threads``  speed-up of 2 numba threads over 1 (2D N = 1e5; 1e6 with --large);
- ``startup``  cold (empty caches) and warm ``gsph run`` of the Sod example;
- ``memory``   peak memory per particle in 2D (N = 1e5; 1e6 with --large);
- ``riemann``  star-solver throughput (bench/riemann_throughput.py, short);
- ``io``       snapshot I/O ratios: reading positions vs density, a 200- vs a 2-snapshot run,
               the ragged black-hole file vs the dense layout (bench/io.py);
- ``study_workers`` the paper's 8-variant Sod study in-process and on ``--workers 2``: the
               wall-time ratio (bench/study_workers.py);
- ``reproductions`` the long reproductions the test suite leaves out (``pytest -m slow``):
               each test's outcome and duration.

Prints the tables (Markdown) and the targets with their measured values, and writes
everything as JSON (default bench/results.json). The machine is shared: every section
records the load average and the CPU share a serial loop got before it ran.
``--large`` adds the N = 1e6 cases (about 10-15 minutes more on 2 loaded cores).
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

SECTIONS = ("targets", "steps", "ceiling", "threads", "startup", "memory", "riemann", "io", "study_workers",
            "reproductions")
DEFAULT_OUT = Path(__file__).resolve().parent / "results.json"


def _log(*args):
    print(*args, flush=True)


def run_targets(quick: bool) -> list[dict]:
    from bench.common import SOD_720  # noqa: PLC0415
    from bench.steps import measure  # noqa: PLC0415

    steps = 100 if quick else 1500
    rows = []
    for method, riemann in (("gsph-method2", "hllc"), ("gsph-method1", "exact")):
        for threads in (None, 2):
            r = measure(1, SOD_720["problem"]["n_particles"], method, riemann, {}, steps, threads=threads,
                        repeats=1 if quick else 3, phases=False)
            r["loop_time_all_steps"] = r["loop_time"] * r["steps"] / max(r["steps"] - 1, 1)
            rows.append(r)
            _log(f"  sod N = 720 {r['label']:<26} threads {r['numba_threads']}: loop {r['loop_time_all_steps']:.3f} s "
                 f"({r['step_time'] * 1e3:.3f} ms/step)")
    return rows


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``python -m bench`` and ``gsph bench``."""
    p.add_argument("--only", nargs="+", choices=SECTIONS, metavar="SECTION",
                   help="run only these sections")
    p.add_argument("--large", action="store_true", help="add the 2D N = 1e6 cases (10-15 minutes more)")
    p.add_argument("--quick", action="store_true", help="tiny sizes: a smoke test of the benchmarks")
    p.add_argument("-o", "--output", default=str(DEFAULT_OUT), help="JSON results (default: bench/results.json)")
    p.add_argument("--rounds", type=int, default=5, help="rounds of the back-to-back ratios (default 5)")
    p.add_argument("--threads", type=int, default=1, help="numba threads of the steps and ceiling sections "
                   "(default 1: the serial cost; the threads section compares 1 and 2)")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m bench", description=__doc__.splitlines()[0])
    add_arguments(p)
    return run(p.parse_args(argv))


def run(args: argparse.Namespace) -> int:
    """Run the sections chosen by ``args`` (see :func:`add_arguments`), print, write the JSON."""
    sections = args.only or SECTIONS

    from bench import common  # noqa: PLC0415

    results: dict = {"started": time.strftime("%Y-%m-%d %H:%M:%S"), "machine": common.machine(),
                     "large": args.large, "quick": args.quick, "sections": {}}
    _log(f"gsph benchmarks: {json.dumps(results['machine'])}")
    out = results["sections"]
    t_all = time.perf_counter()
    for name in sections:
        t0 = time.perf_counter()
        _log(f"\n== {name} (load average {common.machine()['load_average']}) ==")
        before = common.machine()
        out[name] = {"machine_before": before, "rows": _SECTIONS[name](args)}
        out[name]["seconds"] = time.perf_counter() - t0
        _save(results, args.output)
    results["seconds"] = time.perf_counter() - t_all
    results["targets"] = targets(out)
    _save(results, args.output)
    _log("\n" + report(results))
    _log(f"\nresults -> {args.output} ({results['seconds']:.0f} s)")
    return 0


def _save(results: dict, path: str) -> None:
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    Path(path).write_text(json.dumps(results, indent=1, default=float) + "\n")


def _steps(args):
    from bench.common import VARIANTS  # noqa: PLC0415
    from bench.steps import table  # noqa: PLC0415

    return table(VARIANTS, large=args.large, quick=args.quick, log=_log, threads=args.threads)


def _ceiling(args):
    from bench.ceiling import ceiling  # noqa: PLC0415

    cases = [(1, 720), (2, 2000)] if args.quick else [(1, 720), (1, 10_000), (1, 100_000), (2, 10_000), (2, 100_000)]
    if args.large:
        cases.append((2, 1_000_000))
    rows = []
    for d, n in cases:
        r = ceiling(d, n, rounds=2 if args.quick else args.rounds, threads=args.threads)
        rows.append(r)
        _log(f"  {d}D N = {r['n_particles']:>7}: ours {r['ours'] * 1e3:8.3f} ms, fused {r['fused'] * 1e3:8.3f} ms, "
             f"ratio {r['ratio']:.2f} (rates agree to {r['rates_agreement']:.1e})")
    return rows


def _threads(args):
    from bench.ceiling import thread_scaling  # noqa: PLC0415

    cases = [(2, 2000)] if args.quick else [(2, 100_000)] + ([(2, 1_000_000)] if args.large else [])
    rows = []
    for d, n in cases:
        r = thread_scaling(d, n, rounds=2 if args.quick else args.rounds)
        rows.append(r)
        if "skipped" in r:
            _log(f"  skipped: {r['skipped']}")
            continue
        _log(f"  {d}D N = {r['n_particles']}: ours {r['ours_1'] * 1e3:.1f} -> {r['ours_2'] * 1e3:.1f} ms "
             f"(x{r['ours_speedup']:.2f}), fused {r['fused_1'] * 1e3:.1f} -> {r['fused_2'] * 1e3:.1f} ms "
             f"(x{r['fused_speedup']:.2f}); ours / fused on 2 threads {r['ratio_2']:.2f}")
    return rows


def _startup(args):
    from bench.startup import measure  # noqa: PLC0415

    rows = measure(warm_repeats=1 if args.quick else 2)
    for r in rows:
        _log(f"  {r['command']}: cold {r['cold']['to_first_step']:.1f} s, warm {r['warm']['to_first_step']:.1f} s "
             f"to the first step (startup_time {r['cold']['startup_time']:.1f} / {r['warm']['startup_time']:.1f} s)")
    return rows


def _memory(args):
    from bench.memory import measure  # noqa: PLC0415

    sizes = [2000] if args.quick else [100_000] + ([1_000_000] if args.large else [])
    rows = []
    for n in sizes:
        for method, riemann, options in (("gsph-method2", "hllc", {}), ("gsph-method2", "hllc", {"axes": "eigen"}),
                                         ("gsph-method1", "exact", {}), ("av-sph", None, {})):
            r = measure(n, method, riemann, options)
            rows.append(r)
            _log(f"  2D N = {r['n_particles']} {method}{options or ''}: {r['bytes_per_particle_rss']:.0f} B/particle "
                 f"(RSS growth), {r['bytes_per_particle_traced']:.0f} B/particle traced")
    return rows


def _riemann(args):
    from bench.riemann_throughput import measure  # noqa: PLC0415

    rates = measure(n=20_000 if args.quick else 200_000, rounds=2 if args.quick else 3)
    rows = [{"solver": name, "neighbour_msolves": r["neighbour"][0] / 1e6, "wide_msolves": r["wide"][0] / 1e6}
            for name, r in rates.items()]
    for r in rows:
        _log(f"  {r['solver']:<32} {r['neighbour_msolves']:7.1f} Msolves/s (neighbour states)")
    return rows


def _io(args):
    from bench.io import measure  # noqa: PLC0415

    rows = measure(quick=args.quick)
    for r in rows:
        _log(f"  {r['row']:<6} ratio {r['ratio']:.3f} (target <= {r['target']:g})")
    return rows


def _study_workers(args):
    from bench.study_workers import measure  # noqa: PLC0415

    return [measure(quick=args.quick, log=_log)]


def _reproductions(args):
    """``pytest -m slow`` in a child process (its own numba threads), one row per test."""
    import subprocess  # noqa: PLC0415
    import sys  # noqa: PLC0415
    import tempfile  # noqa: PLC0415
    import xml.etree.ElementTree as ET  # noqa: PLC0415

    root = Path(__file__).resolve().parent.parent
    with tempfile.TemporaryDirectory() as tmp:
        report = Path(tmp) / "slow.xml"
        select = ["-m", "slow", "--collect-only"] if args.quick else ["-m", "slow"]
        subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", *select,
                        f"--junitxml={report}"], cwd=root, check=False)
        cases = ET.parse(report).getroot().iter("testcase") if report.exists() else ()
        rows = [{"test": f"{c.get('classname')}::{c.get('name')}", "seconds": float(c.get("time", 0.0)),
                 "outcome": next((child.tag for child in c if child.tag in ("failure", "error", "skipped")), "passed")}
                for c in cases]
    for r in rows:
        _log(f"  {r['outcome']:<8} {r['seconds']:7.1f} s  {r['test']}")
    return rows


_SECTIONS = {"targets": lambda a: run_targets(a.quick), "steps": _steps, "ceiling": _ceiling,
             "threads": _threads, "startup": _startup, "memory": _memory, "riemann": _riemann,
             "io": _io, "study_workers": _study_workers, "reproductions": _reproductions}


# -- targets ------------------------------------------------------------------------------------
def targets(sections: dict) -> list[dict]:
    """Each performance target (docs/performance.md) with its measured value (None where its section did not run)."""
    rows = []

    def add(name, value, limit, unit, better="below", note=""):
        met = None if value is None or not math.isfinite(value) else (value <= limit if better == "below" else value >= limit)
        rows.append({"target": name, "measured": value, "limit": limit, "unit": unit, "met": met, "note": note})

    tgt = sections.get("targets", {}).get("rows", [])
    for method, limit in (("gsph-method2 + hllc", 0.5), ("gsph-method1 + exact", 1.0)):
        for r in tgt:
            if r["label"] == method:
                add(f"Sod N = 720, {r['steps']} steps: {method} loop time, {r['numba_threads']} thread(s)",
                    r["loop_time_all_steps"], limit, "s")
    ceil = {(r["dimension"], r["n_particles"] // 1000): r for r in sections.get("ceiling", {}).get("rows", [])}
    two_d = [r for r in sections.get("ceiling", {}).get("rows", []) if r["dimension"] == 2]
    big = max(two_d, key=lambda r: r["n_particles"]) if two_d else None
    if big is not None:
        add(f"2D N = {big['n_particles']}: step time / fused ceiling, {big['threads']} thread(s)", big["ratio"], 2.0, "x")
    steps = sections.get("steps", {}).get("rows", [])
    m2 = [r for r in steps if r["dimension"] == 2 and r["label"] == "gsph-method2 + hllc"]
    if m2:
        r = min(m2, key=lambda r: abs(r["n_target"] - 100_000))
        add(f"2D N = {r['n_particles']}: neighbour search share (gsph-method2 + hllc)",
            r["phases"].get("neighbours", float("nan")), 0.30, "fraction")
        share = max((x["phases"].get("neighbours", 0.0), x["label"]) for x in steps
                    if x["dimension"] == 2 and x["n_target"] == r["n_target"])
        rows[-1]["note"] = f"largest share among the 2D N = {r['n_particles']} variants: {share[0]:.2f} ({share[1]})"
    from plugins.methods._common import DEFAULT_GRADIENT  # noqa: PLC0415

    pairwise = {(r["options"].get("gradient", DEFAULT_GRADIENT[2]), r["n_target"]): r for r in steps
                if r["dimension"] == 2 and r["method"] == "gsph-pairwise"}
    sizes = sorted(n for g, n in pairwise if g == "kernel" and ("linear-exact", n) in pairwise)
    if sizes:
        n = min(sizes, key=lambda n: abs(n - 100_000))
        add(f"2D N = {pairwise['kernel', n]['n_particles']}: gsph-pairwise step, linear-exact / kernel gradient",
            pairwise["linear-exact", n]["step_time"] / pairwise["kernel", n]["step_time"], 1.3, "x")
    thr = [r for r in sections.get("threads", {}).get("rows", []) if "ours_speedup" in r]
    if thr:
        r = thr[0]
        add(f"2D N = {r['n_particles']}: 2-thread speed-up", r["ours_speedup"], 1.7, "x", better="above",
            note=f"the fused loop got x{r['fused_speedup']:.2f} in the same rounds")
        add(f"2D N = {r['n_particles']}: step time / fused ceiling, 2 threads", r["ratio_2"], 2.0, "x")
    if len(m2) >= 2:
        m2 = sorted(m2, key=lambda r: r["n_particles"])
        a, b = m2[0], m2[-1]
        exponent = 1.0 + math.log(b["particle_step_time"] / a["particle_step_time"]) / math.log(
            b["n_particles"] / a["n_particles"])
        add(f"2D cost ~ N^p from N = {a['n_particles']} to {b['n_particles']} (gsph-method2 + hllc)", exponent,
            1.1, "p")
    for r in sections.get("startup", {}).get("rows", []):
        add(f"warm gsph run, {r['command']}: to the first step", r["warm"]["to_first_step"], 3.0, "s")
        add(f"cold gsph run, {r['command']}: to the first step", r["cold"]["to_first_step"], 30.0, "s")
    for r in sections.get("io", {}).get("rows", []):
        add(f"I/O ratio: {r['row']}", r["ratio"], r["target"], "x")
    mem = sections.get("memory", {}).get("rows", [])
    if mem:
        top = max(r["n_particles"] for r in mem)
        worst = max((r for r in mem if r["n_particles"] == top), key=lambda r: r["bytes_per_particle_rss"])
        add(f"2D N = {top}: peak memory per particle (worst: {worst['method']}{worst['options'] or ''})",
            worst["bytes_per_particle_rss"], 1024.0, "B")
    for r in sections.get("study_workers", {}).get("rows", []):
        add(f"paper Sod study, 8 variants: --workers {r['n_workers']} / in-process wall time", r["ratio"],
            r["target"], "x", note=f"speed-up over the serial sum x{r['dask']['speedup']:.2f} on the workers")
    del ceil
    return rows


def report(results: dict) -> str:
    from bench.steps import markdown  # noqa: PLC0415

    parts = [f"machine: {json.dumps(results['machine'])}"]
    s = results["sections"]
    if "steps" in s:
        parts += ["", "### Time per step (median over steps) and phase shares (% of the loop time)", "",
                  markdown(s["steps"]["rows"])]
    if "ceiling" in s:
        parts += ["", "### Our step / hand-fused bare loop (gsph-method2 + hllc, Euler)", "",
                  "| D | N | threads | ours ms/step | fused ms/step | ratio | rates agree to |", "|" + " ---: |" * 7]
        parts += [f"| {r['dimension']} | {r['n_particles']} | {r['threads']} | {r['ours'] * 1e3:.3f} | "
                  f"{r['fused'] * 1e3:.3f} | {r['ratio']:.2f} | {r['rates_agreement']:.0e} |" for r in s["ceiling"]["rows"]]
    if "threads" in s:
        parts += ["", "### Thread scaling (median per-round speed-up, 2 threads over 1)", "",
                  "| D | N | ours 1 thr ms | ours 2 thr ms | ours speed-up | fused 1 thr ms | fused 2 thr ms | "
                  "fused speed-up | ours / fused, 2 thr |", "|" + " ---: |" * 9]
        parts += [f"| {r['dimension']} | {r['n_particles']} | {r['ours_1'] * 1e3:.1f} | {r['ours_2'] * 1e3:.1f} | "
                  f"{r['ours_speedup']:.2f} | {r['fused_1'] * 1e3:.1f} | {r['fused_2'] * 1e3:.1f} | "
                  f"{r['fused_speedup']:.2f} | {r['ratio_2']:.2f} |" for r in s["threads"]["rows"] if "ours_1" in r]
    if "startup" in s:
        parts += ["", "### gsph run: process start to the end of the first step", "",
                  "| command | cold s | warm s | startup_time cold / warm s |", "| --- | ---: | ---: | ---: |"]
        parts += [f"| {r['command']} | {r['cold']['to_first_step']:.1f} | {r['warm']['to_first_step']:.1f} | "
                  f"{r['cold']['startup_time']:.1f} / {r['warm']['startup_time']:.1f} |" for r in s["startup"]["rows"]]
    if "memory" in s:
        parts += ["", "### Peak memory (2D, fresh process)", "",
                  "| N | method | B/particle (RSS growth) | B/particle (tracemalloc) |", "| ---: | --- | ---: | ---: |"]
        parts += [f"| {r['n_particles']} | {r['method']}{r['options'] or ''} | {r['bytes_per_particle_rss']:.0f} | "
                  f"{r['bytes_per_particle_traced']:.0f} |" for r in s["memory"]["rows"]]
    if results.get("targets"):
        parts += ["", "### Targets", "", "| target | measured | limit | met |", "| --- | ---: | ---: | --- |"]
        for t in results["targets"]:
            value = "n/a" if t["measured"] is None else f"{t['measured']:.3g} {t['unit']}"
            met = {True: "yes", False: "**no**", None: "n/a"}[t["met"]]
            note = f" ({t['note']})" if t["note"] else ""
            parts.append(f"| {t['target']}{note} | {value} | {t['limit']:g} {t['unit']} | {met} |")
    return "\n".join(parts)


