"""Lattice measurements of each kernel against eta (h = eta dx), from which kernels declare ``eta``.

For every registered kernel, dimension d and eta of the grid, on the unit lattice (dx = 1,
V_k = m_k = 1, h = eta):

- neighbours: lattice points within the support (self excluded);
- gradient factor: sum_k V_k (x_k - x_i) dW/dx_i = -sum_k V_k (x_k - x_i)^2 W'(r) / r, which
  is 1 for the continuum kernel; the table shows |factor - 1|;
- summation density (15) on the lattice, relative error |rho - 1|;
- the same on a periodic lattice whose points are moved by up to ``--jitter`` dx along each
  axis (uniform, fixed seed, h still eta): max and rms of |rho - 1| over a sample of points;
- the pairing criterion of Dehnen & Aly (2012, MNRAS 425, 1068, section 4): the kernel's
  d-dimensional Fourier transform W^(k) (radial: 2 int W cos(kr) dr, 2 pi int W J0(kr) r dr,
  4 pi int W sin(kr) r / k dr). A kernel with W^ < 0 somewhere is prone to pairing once
  its neighbour number is large; per kernel the table caption gives min W^/W^(0) over k,
  and the column W^(2 pi / dx)/W^(0) says whether the lattice's own wavenumber sits in a
  negative lobe at this eta.

    python -m bench.kernel_eta [--kernels NAME ...] [--etas 0.8 1.0 ...] [--write-docs]

``--write-docs`` replaces the tables in docs/reports/2026-12-kernel-eta.md (between its markers).
"""

from __future__ import annotations

import argparse
import math
import re
import time
from pathlib import Path

import numpy as np

from framework import codegen
from framework.codegen import DW, W
from framework.registry import get_component, get_registry

ETAS = tuple(round(0.6 + 0.1 * k, 1) for k in range(19))
DOC = Path(__file__).resolve().parent.parent / "docs" / "reports" / "2026-12-kernel-eta.md"
MARKERS = ("<!-- kernel-eta: begin (python -m bench.kernel_eta --write-docs) -->", "<!-- kernel-eta: end -->")
#: points of the jittered lattice whose density is summed (all of them when fewer)
SAMPLE = 400
#: the recommended eta is the smallest from which |gradient factor - 1| and the lattice density
#: error stay within these (at every larger eta of the grid), with W^(2 pi / dx) >= 0 at it
RECOMMEND = {"gradient": 1e-2, "lattice": 5e-3}
#: the eta_range starts where |gradient factor - 1| stays within this in every dimension
ALLOWED_GRADIENT = 5e-2


def lattice_sums(offsets, h):
    """sum_k W(|o_k|, h) (self included) and the gradient factor -sum_k o_kx^2 W'(|o_k|, h) / |o_k|."""
    rho = 0.0
    factor = 0.0
    for a in range(offsets.shape[0]):
        r2 = 0.0
        for k in range(offsets.shape[1]):
            r2 += offsets[a, k] * offsets[a, k]
        r = math.sqrt(r2)
        rho += W(r, h)
        if r > 0.0:
            factor -= offsets[a, 0] * offsets[a, 0] / r * DW(r, h)
    return rho, factor


def summation_density(x, sample, box, h, rho):
    """(15) with unit masses at the ``sample`` points of the periodic box [0, box)^d."""
    for a in range(sample.shape[0]):
        i = sample[a]
        s = 0.0
        for j in range(x.shape[0]):
            r2 = 0.0
            for k in range(x.shape[1]):
                dx = x[j, k] - x[i, k]
                dx -= box * np.rint(dx / box)
                r2 += dx * dx
            s += W(math.sqrt(r2), h)
        rho[a] = s


def _loops(kernel, d: int):
    w, dw = kernel.functions(d)
    return codegen.bind(f"kernel-eta-{kernel.name}-{d}d", (lattice_sums, summation_density),
                        {"W": w, "DW": dw}, parallel=False)


def _offsets(radius: float, d: int) -> np.ndarray:
    """Integer lattice vectors with |o| < radius (the origin included)."""
    n = int(math.ceil(radius))
    axes = np.meshgrid(*[np.arange(-n, n + 1.0)] * d, indexing="ij")
    o = np.stack([a.ravel() for a in axes], axis=1)
    return np.ascontiguousarray(o[np.sum(o * o, axis=1) < radius * radius])


def fourier(kernel, d: int, k: np.ndarray) -> np.ndarray:
    """W^(k) of W(r, h = 1) in d dimensions (composite Gauss-Legendre over the support)."""
    from scipy.special import j0  # noqa: PLC0415

    nodes, weights = np.polynomial.legendre.leggauss(24)
    edges = np.linspace(0.0, kernel.support, int(8 * kernel.support) + 1)
    half = 0.5 * np.diff(edges)
    r = (edges[:-1, None] + half[:, None] * (nodes[None, :] + 1.0)).ravel()
    wq = (half[:, None] * weights[None, :]).ravel() * kernel.w(r, 1.0, d)
    kr = np.outer(k, r)
    if d == 1:
        return 2.0 * np.cos(kr) @ wq
    if d == 2:
        return 2.0 * math.pi * j0(kr) @ (wq * r)
    return 4.0 * math.pi * np.sinc(kr / math.pi) @ (wq * r * r)


def measure(kernel, d: int, etas, jitter: float, seed: int = 1) -> dict:
    """The table of one kernel in one dimension: a row per eta, plus min W^/W^(0)."""
    loops = _loops(kernel, d)
    k = np.linspace(0.0, 60.0, 6001)
    ft = fourier(kernel, d, k)
    rows = []
    for eta in etas:
        radius = kernel.support * eta
        offsets = _offsets(radius, d)
        rho, factor = loops.lattice_sums(offsets, float(eta))
        n = int(math.ceil(2.0 * radius + 2.0))
        axes = np.meshgrid(*[np.arange(n, dtype=float)] * d, indexing="ij")
        x = np.stack([a.ravel() for a in axes], axis=1)
        rng = np.random.default_rng(seed)
        x = np.ascontiguousarray(x + rng.uniform(-jitter, jitter, x.shape))
        sample = np.sort(rng.choice(len(x), min(SAMPLE, len(x)), replace=False))
        rho_j = np.empty(len(sample))
        loops.summation_density(x, sample, float(n), float(eta), rho_j)
        err = np.abs(rho_j - 1.0)
        rows.append({
            "eta": float(eta), "radius": radius, "neighbours": len(offsets) - 1,
            "gradient": abs(factor - 1.0), "lattice": abs(rho - 1.0),
            "jitter_max": float(err.max()), "jitter_rms": float(np.sqrt(np.mean(err**2))),
            "fourier_lattice": float(fourier(kernel, d, np.array([2.0 * math.pi / eta]))[0] / ft[0]),
        })
    return {"kernel": kernel.name, "dimension": d, "fourier_min": float(ft.min() / ft[0]),
            "fourier_min_k": float(k[np.argmin(ft)]), "rows": rows}


def recommend(table: dict) -> float | None:
    """The rule of :data:`RECOMMEND` on one table (None if no eta of the grid meets it)."""
    rows = table["rows"]
    for i, row in enumerate(rows):
        if row["fourier_lattice"] >= 0 and all(r[key] <= tol for r in rows[i:] for key, tol in RECOMMEND.items()):
            return row["eta"]
    return None


def lowest_allowed(tables: list[dict]) -> float | None:
    """Smallest eta from which |gradient factor - 1| <= ALLOWED_GRADIENT in every table."""
    lows = []
    for t in tables:
        ok = [i for i in range(len(t["rows"])) if all(r["gradient"] <= ALLOWED_GRADIENT for r in t["rows"][i:])]
        if not ok:
            return None
        lows.append(t["rows"][ok[0]]["eta"])
    return max(lows)


def markdown(tables: list[dict], jitter: float) -> str:
    out = []
    for t in tables:
        kernel = get_component("kernel", t["kernel"])
        lo, hi = kernel.eta_range
        out += [f"### {t['kernel']}, {t['dimension']}D", "",
                f"Declared: eta {kernel.eta[t['dimension']]:g}, eta_range [{lo:g}, {hi:g}]; the rule gives "
                f"eta {recommend(t)}; "
                f"min W^/W^(0) = {t['fourier_min']:.2e} (at k h = {t['fourier_min_k']:.2f}).", "",
                "| eta | support / dx | neighbours | abs(gradient factor - 1) | lattice density error "
                f"| jittered ({jitter:g} dx) max | jittered rms | W^(2 pi / dx) / W^(0) |",
                "|---|---|---|---|---|---|---|---|"]
        for r in t["rows"]:
            out.append(f"| {r['eta']:.1f} | {r['radius']:.2f} | {r['neighbours']} | {r['gradient']:.1e} "
                       f"| {r['lattice']:.1e} | {r['jitter_max']:.1e} | {r['jitter_rms']:.1e} "
                       f"| {r['fourier_lattice']:+.1e} |")
        out.append("")
    return "\n".join(out)


def write_docs(text: str, path: Path = DOC) -> None:
    doc = path.read_text()
    begin, end = (re.escape(m) for m in MARKERS)
    new, count = re.subn(f"{begin}\n.*?{end}", lambda _: f"{MARKERS[0]}\n{text}\n{MARKERS[1]}", doc, flags=re.S)
    if count != 1:
        raise SystemExit(f"{path}: the kernel-eta markers are missing")
    path.write_text(new)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench.kernel_eta", description=__doc__.splitlines()[0])
    parser.add_argument("--kernels", nargs="+", default=None, help="kernel names (default: every registered one)")
    parser.add_argument("--etas", nargs="+", type=float, default=ETAS, help="eta grid")
    parser.add_argument("--jitter", type=float, default=0.1, help="largest displacement per axis, in dx")
    parser.add_argument("--write-docs", action="store_true", help=f"replace the tables in {DOC.name}")
    args = parser.parse_args(argv)
    names = args.kernels or get_registry().names("kernel")
    tables = []
    for name in names:
        kernel = get_component("kernel", name)()
        start = time.perf_counter()
        for d in kernel.dimensions:
            tables.append(measure(kernel, d, args.etas, args.jitter))
        own = tables[-len(kernel.dimensions):]
        suggested = {t["dimension"]: recommend(t) for t in own}
        print(f"{name}: {len(args.etas)} etas x {len(kernel.dimensions)} dimensions in "
              f"{time.perf_counter() - start:.1f} s; the rules give eta {suggested}, "
              f"eta_range from {lowest_allowed(own)}", flush=True)
    text = markdown(tables, args.jitter)
    if args.write_docs:
        write_docs(text)
    else:
        print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
