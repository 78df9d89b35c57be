"""Particle arrangements: positions filling a box region for a target spacing.

Every function takes the region's corners ``lower``, ``upper`` (length d), the target
spacing s = (m / rho)^(1/d) (the volume per particle of equal masses m at density
rho) and the ``periodic`` flags per axis, and returns positions (n, d). The counts
along each axis are rounded so the arrangement tiles the region exactly; the volume
per particle is then prod(upper - lower) / n, within a rounding of s^d. Each
arrangement repeats with the region's extent along every axis, so shifted copies
continue it beyond an end (boundary layers).

- :func:`lattice`: square (2D) / cubic (3D) cells, one particle at each centre.
- :func:`hexagonal`: the close packing: in 2D rows along x, nearest distance a with
  (sqrt(3) / 2) a^2 = s^2, odd rows shifted by a / 2 (an even row count when y is
  periodic); in 3D the fcc lattice (cubes of side 4^(1/3) s holding 4 particles);
  in 1D the lattice (the 1D close packing).
- :func:`glass`: a relaxed glass (below), cached on disk.

Two blocks build shock tubes and other problems with boundary particles from these:

- :func:`tube`: the 1D equal-mass lattice of a tube of piecewise-constant density, with
  fixed boundary layers continuing the end spacings beyond both ends.
- :func:`beyond`: the copies of an arrangement shifted by its region's length along one
  axis, beyond one end and within a given depth (boundary layers in 2D and 3D).

Glass relaxation: start from the lattice with every particle displaced by a uniform
random fraction in [-1/2, 1/2) of the spacing (seeded), in units of the lattice cells
and periodic along every axis; at each iteration compute the summation density
rho_i = sum_j W(r_ij, h) (unit masses, h = ``ETA`` cells) and move every particle down
its gradient, dx_i = -``STEP`` h^2 grad rho_i / rho_mean, wrapping into the box; stop
when the relative density scatter std(rho) / mean(rho) has not fallen by 1 % over the
last ``PATIENCE`` iterations (or after ``MAX_ITERATIONS``), keeping the least
scattered state. The result, per (dimension, cell counts, kernel), is stored under
``$GSPH_CACHE_DIR/glass`` (:func:`framework.codegen.cache_dir`) keyed also by a hash
of this file, so an edited relaxation never loads a stale glass.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numba
import numpy as np

from framework import codegen
from framework.codegen import DW, W
from framework.neighbours import NeighbourSearch

NAMES = ("lattice", "hexagonal", "glass")
#: glass relaxation: h in cells, step size, stall window, iteration cap, jitter seed
ETA, STEP, PATIENCE, MAX_ITERATIONS, SEED = 1.2, 0.5, 20, 1000, 0


def _extent(lower, upper) -> tuple[np.ndarray, np.ndarray]:
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    if lower.shape != upper.shape or lower.ndim != 1 or not np.all(upper > lower):
        raise ValueError(f"region {lower.tolist()} - {upper.tolist()} must have upper > lower on every axis")
    return lower, upper - lower


def _counts(length: np.ndarray, pitch: np.ndarray) -> np.ndarray:
    return np.maximum(np.rint(length / pitch), 1).astype(np.int64)


def _grid(counts) -> np.ndarray:
    """Cell-centre indices (i + 1/2) of a grid of ``counts`` cells, last axis fastest."""
    axes = np.meshgrid(*[np.arange(n) + 0.5 for n in counts], indexing="ij")
    return np.stack([a.ravel() for a in axes], axis=1)


def lattice(lower, upper, spacing: float, periodic=None) -> np.ndarray:
    """Square / cubic lattice: round(L / s) cells along each axis, a particle at each centre."""
    lower, length = _extent(lower, upper)
    counts = _counts(length, np.full(length.size, spacing))
    return lower + _grid(counts) * (length / counts)


def hexagonal(lower, upper, spacing: float, periodic=None) -> np.ndarray:
    """Close packing: triangular lattice in 2D, fcc in 3D, the lattice in 1D."""
    lower, length = _extent(lower, upper)
    d = length.size
    periodic = np.zeros(d, bool) if periodic is None else np.asarray(periodic, bool)
    if d == 1:
        return lattice(lower, lower + length, spacing)
    if d == 2:
        a = spacing * np.sqrt(2.0 / np.sqrt(3.0))
        counts = _counts(length, np.array([a, a * np.sqrt(3.0) / 2.0]))
        if periodic[1] and counts[1] % 2:
            counts[1] += 1 if counts[1] * a * np.sqrt(3.0) / 2.0 < length[1] else -1
            counts[1] = max(counts[1], 2)
        u = _grid(counts)
        u[:, 0] += 0.5 * (np.floor(u[:, 1]) % 2) - 0.25
        return lower + u * (length / counts)
    side = spacing * 4.0 ** (1.0 / 3.0)
    counts = _counts(length, np.full(3, side))
    corners = _grid(counts) - 0.5
    basis = np.array([[0.25, 0.25, 0.25], [0.75, 0.75, 0.25], [0.75, 0.25, 0.75], [0.25, 0.75, 0.75]])
    u = (corners[:, None, :] + basis[None, :, :]).reshape(-1, 3)
    return lower + u * (length / counts)


def glass(lower, upper, spacing: float, periodic=None, kernel: str = "cubic-spline") -> np.ndarray:
    """A relaxed glass on the lattice's cell counts (module docstring), scaled to the region."""
    lower, length = _extent(lower, upper)
    counts = _counts(length, np.full(length.size, spacing))
    return lower + glass_cells(tuple(int(n) for n in counts), kernel) * (length / counts)


def glass_path(counts: tuple[int, ...], kernel: str) -> Path:
    """Cache file of the glass on ``counts`` cells relaxed with ``kernel``."""
    tag = hashlib.sha256(Path(__file__).read_bytes()).hexdigest()[:12]
    shape = "x".join(str(n) for n in counts)
    return codegen.cache_dir() / "glass" / f"glass-{len(counts)}d-{shape}-{kernel}-{tag}.npy"


def glass_cells(counts: tuple[int, ...], kernel: str = "cubic-spline") -> np.ndarray:
    """Glass positions in cell units, in [0, counts) per axis: from the cache or relaxed."""
    path = glass_path(counts, kernel)
    if path.exists():
        return np.load(path)
    x, _ = relax(counts, kernel)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
    with os.fdopen(fd, "wb") as fh:
        np.save(fh, x)
    os.replace(tmp, path)
    return x


def relax(counts: tuple[int, ...], kernel: str = "cubic-spline") -> tuple[np.ndarray, list[float]]:
    """Relax a jittered lattice on ``counts`` periodic cells; returns the least scattered
    positions and the scatter std(rho) / mean(rho) of every iteration."""
    from framework.registry import get_component  # noqa: PLC0415

    box = np.asarray(counts, float)
    d = box.size
    kern = get_component("kernel", kernel)()
    if kern.support * ETA > 0.5 * box.min():
        raise ValueError(f"a glass needs at least {int(np.ceil(2 * kern.support * ETA))} cells along "
                         f"every axis, got {list(counts)}")
    w, dw = kern.functions(d)
    loops = codegen.bind(f"glass-{kernel}-{d}d", (density_gradient,), {"W": w, "DW": dw})
    rng = np.random.default_rng(SEED)
    x = np.ascontiguousarray(_grid(counts) + rng.uniform(-0.5, 0.5, (int(np.prod(counts)), d)))
    x %= box
    h = np.full(len(x), ETA)
    search = NeighbourSearch(kern.support, box)
    rho, grad = np.empty(len(x)), np.empty_like(x)
    history: list[float] = []
    best, best_x = np.inf, x.copy()
    for _ in range(MAX_ITERATIONS):
        pairs = search(x, h)
        loops.density_gradient(x, box, pairs.offsets, pairs.indices, ETA, rho, grad)
        mean = rho.mean()
        history.append(float(rho.std() / mean))
        if history[-1] < best:
            best, best_x = history[-1], x.copy()
        if len(history) > PATIENCE and history[-1] > 0.99 * min(history[:-PATIENCE]):
            break
        x -= (STEP * ETA * ETA / mean) * grad
        x %= box
    return best_x, history


def density_gradient(x, box, offsets, indices, h, rho, grad):
    """rho_i = sum_j W(r_ij, h) (self included) and grad rho_i = sum_j dW/dr e_ij, with
    minimum-image separations on the periodic box."""
    n, d = x.shape
    for i in numba.prange(n):
        s = W(0.0, h)
        for a in range(d):
            grad[i, a] = 0.0
        for k in range(offsets[i], offsets[i + 1]):
            j = indices[k]
            r2 = 0.0
            for a in range(d):
                v = x[i, a] - x[j, a]
                v -= box[a] * np.rint(v / box[a])
                r2 += v * v
            r = np.sqrt(r2)
            s += W(r, h)
            if r > 0.0:
                f = DW(r, h) / r
                for a in range(d):
                    v = x[i, a] - x[j, a]
                    grad[i, a] += f * (v - box[a] * np.rint(v / box[a]))
        rho[i] = s


def arrange(name: str, lower, upper, spacing: float, periodic=None) -> np.ndarray:
    """Positions of the arrangement ``name`` (one of :data:`NAMES`)."""
    if name not in NAMES:
        raise ValueError(f"unknown arrangement {name!r}; valid: {', '.join(NAMES)}")
    return {"lattice": lattice, "hexagonal": hexagonal, "glass": glass}[name](lower, upper, spacing, periodic)


@dataclass(frozen=True)
class Tube:
    """The particles of :func:`tube`, ordered along x: positions, masses, the segment of each
    particle (boundary layers belong to the end segments), fixed flags, each segment's spacing."""

    x: np.ndarray
    mass: np.ndarray
    segment: np.ndarray
    fixed: np.ndarray
    spacing: np.ndarray


def tube(edges, densities, n: int, layers: int = 0) -> Tube:
    """``n`` equal-mass particles on [edges[0], edges[-1]] with density ``densities[k]`` on
    [edges[k], edges[k+1]], and ``layers`` fixed particles beyond each end.

    The mass is m = sum_k rho_k L_k / n; segment k holds n_k = round(rho_k L_k / m) particles
    (at least one each; the last segment takes the remainder) at the spacing dx_k = L_k / n_k,
    and each particle carries m_k = rho_k dx_k (equal masses up to the rounding of the n_k).
    The boundary layers continue the end segments' lattices.
    """
    edges, rho = np.asarray(edges, float), np.asarray(densities, float)
    k = rho.size
    if edges.shape != (k + 1,) or not np.all(np.diff(edges) > 0) or not np.all(rho > 0):
        raise ValueError(f"a tube needs increasing edges around each of its {k} segments and densities > 0")
    if n < k:
        raise ValueError(f"a tube of {k} segments needs at least {k} particles, got {n}")
    lengths = [edges[i + 1] - edges[i] for i in range(k)]
    mass = sum(rho[i] * lengths[i] for i in range(k)) / n
    counts: list[int] = []
    for i in range(k - 1):
        counts.append(min(max(int(round(rho[i] * lengths[i] / mass)), 1), n - sum(counts) - (k - 1 - i)))
    counts.append(n - sum(counts))
    dx = np.array([lengths[i] / counts[i] for i in range(k)])
    x = [edges[0] - (np.arange(layers)[::-1] + 0.5) * dx[0]]
    x += [edges[i] + (np.arange(counts[i]) + 0.5) * dx[i] for i in range(k)]
    x += [edges[-1] + (np.arange(layers) + 0.5) * dx[-1]]
    segment = np.concatenate([np.zeros(layers, np.int64)] + [np.full(c, i, np.int64) for i, c in enumerate(counts)]
                             + [np.full(layers, k - 1, np.int64)])
    fixed = np.zeros(segment.size, bool)
    fixed[:layers] = True
    fixed[segment.size - layers:] = True
    return Tube(np.concatenate(x), (rho * dx)[segment], segment, fixed, dx)


def beyond(positions, lower, upper, axis: int, side: int, depth: float) -> np.ndarray:
    """Copies of ``positions`` (an arrangement of the region [lower, upper)) shifted by the
    region's length L along ``axis``, k = 1, 2, ... times towards ``side`` (-1: below the
    lower end, +1: above the upper end), keeping those within ``depth`` of that end."""
    positions = np.asarray(positions, float)
    lo, hi = float(lower[axis]), float(upper[axis])
    length = hi - lo
    copies = int(np.ceil(depth / length))
    shift = np.zeros(positions.shape[1])
    shifted = []
    for k in range(1, copies + 1):
        shift[axis] = side * k * length
        shifted.append(positions + shift)
    ends = np.concatenate(shifted + [np.zeros((0, positions.shape[1]))])
    return ends[(ends[:, axis] > lo - depth) & (ends[:, axis] < hi + depth)]
