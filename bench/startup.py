"""Cold and warm start of ``gsph run``: wall time from process start to the end of the
first step, in a fresh process each.

Cold: empty GSPH_CACHE_DIR and NUMBA_CACHE_DIR, so every loop of the combination (and
every cached helper: neighbours, integrators, solvers) is compiled. Warm: the same
command again with those folders as the cold run left them. The child records the
time of its first ``gsph_after_step`` through a plugin registered before
``framework.cli.main`` runs; ``startup_time`` (set-up, compile or load, first step, as
the output attributes have it) is reported beside it.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

_CHILD = r"""
import json, sys, time
from framework.hookspecs import hookimpl
from framework.registry import get_plugin_manager
first = []
class Clock:
    @hookimpl
    def gsph_after_step(self, simulation):
        if not first:
            first.append(time.time())
get_plugin_manager().register(Clock())
from framework.cli import main
code = main(sys.argv[1:])
print("BENCH " + json.dumps({"first_step": first[0] if first else None, "code": code}))
"""

#: the Sod example with the default method (gsph-method2 + hllc) instead of av-sph
GSPH_SOD = """[problem]
name = "sod"
preset = "paper"
n_particles = 800
[method]
name = "gsph-method2"
[riemann]
name = "hllc"
[run]
cfl = 0.3
snapshots = 11
"""

#: (label, config text or None for problems/sod.toml, extra gsph run arguments)
COMMANDS = (("problems/sod.toml (av-sph)", None, ["--set", "run.t_end=0.5"]),
            ("sod example with gsph-method2 + hllc", GSPH_SOD, ["--set", "run.t_end=0.5"]))


def run_once(args: list[str], cache: Path, out: Path) -> dict:
    env = {**os.environ, "GSPH_CACHE_DIR": str(cache / "gsph"), "NUMBA_CACHE_DIR": str(cache / "numba"),
           "PYTHONPATH": str(ROOT)}
    t0 = time.time()
    proc = subprocess.run([sys.executable, "-c", _CHILD, "run", *args, "-o", str(out), "--no-progress"],
                          capture_output=True, text=True, env=env, cwd=ROOT, timeout=900)
    t_end = time.time()
    line = next((ln for ln in proc.stdout.splitlines() if ln.startswith("BENCH ")), None)
    if proc.returncode != 0 or line is None:
        raise RuntimeError(f"gsph run {' '.join(args)} failed: {proc.stderr.strip()[-500:]}")
    info = json.loads(line[6:])
    from framework.output import open_run  # noqa: PLC0415

    startup = float(open_run(out).attrs["startup_time"])
    return {"to_first_step": info["first_step"] - t0, "startup_time": startup, "process": t_end - t0}


def measure(commands=COMMANDS, warm_repeats: int = 2) -> list[dict]:
    rows = []
    for name, text, extra in commands:
        with tempfile.TemporaryDirectory(prefix="gsph-bench-") as tmp:
            tmp = Path(tmp)
            path = ROOT / "problems" / "sod.toml"
            if text is not None:
                path = tmp / "sod_gsph.toml"
                path.write_text(text)
            args = [str(path), *extra]
            cold = run_once(args, tmp, tmp / "cold.nc")
            warm = [run_once(args, tmp, tmp / f"warm{k}.nc") for k in range(warm_repeats)]
        warm.sort(key=lambda r: r["to_first_step"])
        rows.append({"command": name, "args": args, "cold": cold, "warm": warm[len(warm) // 2]})
    return rows
