"""Study report: a study Dataset as a text or Markdown table of errors, cost and status."""

from __future__ import annotations

import json
import math
from typing import Any, Literal

import numpy as np

from framework.study.dataset import NONE, PARETO_COST, pareto_mask, varied


def _component(cfg: dict, section: str) -> str:
    table = cfg.get(section)
    return table["name"] if isinstance(table, dict) else NONE


def describe(ds, index: int) -> dict[str, Any]:
    """Method, solver and N of one variant, read from its resolved config."""
    cfg = json.loads(str(ds["config"].values[index]))
    return {"method": _component(cfg, "method"), "solver": _component(cfg, "riemann"),
            "N": cfg["problem"].get("n_particles", int(ds["n_fluid"].values[index]))}


def columns(norm: str = "L1", weighted: bool = True) -> list[tuple[str, str, str]]:
    """The measured columns of :func:`table`: (header, Dataset variable, number format)."""
    suffix = "_weighted" if weighted and norm != "Linf" else ""
    errors = [(f"{norm} rho", f"{norm}_density{suffix}"), (f"{norm} v", f"{norm}_velocity{suffix}"),
              (f"{norm} p", f"{norm}_pressure{suffix}"), (f"{norm} rho shock", f"{norm}_density_shock{suffix}")]
    return ([(header, name, "{:.3e}") for header, name in errors]
            + [("loop s", "loop_time", "{:.3f}"), ("wall s", "wall_time", "{:.3f}"),
               ("compile s", "compile_time", "{:.2f}"),
               ("particle-steps/s", "particle_steps_per_second", "{:.3g}")])


def table(ds, norm: str = "L1", weighted: bool = True, fmt: Literal["text", "markdown"] = "text") -> str:
    """The study as a table: method, solver, N (+ other varied keys), errors, cost (and its
    spread over repeats), Pareto membership, steps, status; a legend names the Dataset
    variable of each measured column."""
    measured = columns(norm, weighted)
    error = measured[0][1]
    front = pareto_mask(ds[PARETO_COST].values, ds[error].values, ds["status"].values)
    spread = "repeats" in ds and int(ds["repeats"].max()) > 1
    extra = [c for c in varied(ds) if c not in ("method_name", "riemann_name", "problem_n_particles")]
    header = (["method", "solver", "N"] + extra + [h for h, _, _ in measured] + (["spread"] if spread else [])
              + ["pareto", "steps", "status"])
    rows = []
    for i in range(ds.sizes["variant"]):
        d = describe(ds, i)
        row = [d["method"], d["solver"], str(d["N"])] + [_cell(ds[c].values[i]) for c in extra]
        row += [_num(ds[name].values[i], spec) for _, name, spec in measured]
        if spread:
            row.append(_num(100 * (ds["loop_time_max"].values[i] - ds["loop_time_min"].values[i])
                            / ds["loop_time"].values[i], "{:.0f}%"))
        row += ["*" if front[i] else "", str(int(ds["steps"].values[i])), str(ds["status"].values[i])]
        rows.append(row)
    if fmt == "markdown":
        lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
        lines += ["| " + " | ".join(r) + " |" for r in rows]
    else:
        widths = [max(len(h), *(len(r[k]) for r in rows)) if rows else len(h) for k, h in enumerate(header)]
        lines = ["  ".join(h.ljust(w) for h, w in zip(header, widths))]
        lines += ["  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in rows]
    failed = [(i, str(ds["message"].values[i])) for i in range(ds.sizes["variant"])
              if str(ds["status"].values[i]) != "completed"]
    notes = [f"variant {i} ({ds['label'].values[i]}): {msg}" for i, msg in failed]
    how = "volume-weighted" if weighted and norm != "Linf" else "per-particle" if norm != "Linf" else "max"
    lines.append("")
    repeats = f"median of {int(ds['repeats'].max())} runs, spread = (max - min) / median; " if spread else ""
    lines.append(f"{norm} errors ({how}) at the final time; loop s = the cost: the steps without start-up and "
                 f"compilation ({repeats}wall s = the whole measured run, compile s = one-step warm-up); "
                 f"executor: {ds.attrs.get('executor', '?')}")
    lines.append(f"pareto (*): no completed variant has both a lower {error} and a lower {PARETO_COST}")
    lines.append("variables: " + ", ".join(f"{h} = {name}" for h, name, _ in measured))
    lines += notes
    return "\n".join(lines)


def _cell(value) -> str:
    if isinstance(value, (float, np.floating)):
        return "none" if not np.isfinite(value) else f"{value:g}"
    return str(value)


def _num(value, spec: str) -> str:
    try:
        value = float(value)
    except (TypeError, ValueError):
        return "-"
    return spec.format(value) if math.isfinite(value) else "-"
