"""Neighbour search with numba cell lists (variable h, 1D/2D/3D, optional periodic axes).

Particles i and j are neighbours when |r_i - r_j| < support * (h_i + h_j) / 2, the
paper's interaction condition (20) with h_ij = (h_i + h_j)/2. The result is a CSR list
(``offsets``, ``indices``). Separations use the minimum image on periodic axes
(``box[k] > 0`` is the period of axis k).

How (docs/reports/2026-12-performance.md has the measurements behind each choice):

- Cells are sized for the *small* smoothing lengths: from the radius
  R = support * max(h_min, h_max / CELL_SPREAD), CELL_FRACTION R across rows and
  CELL_FRACTION_LAST R along the last axis, not support * h_max: with variable h (a
  shock tube: h varies 8x in 1D) cells sized by h_max hold ~20 particles on the dense
  side and the search was 3/4 of a step. Particles are binned by a counting sort
  (stable, so the order is deterministic) and their coordinates copied in cell order.
- Each particle i gathers the j within its own radius support * h_i that satisfy (20):
  it visits the rows of cells that reach that sphere and, in each, the run of cells
  along the last axis cut to the chord (one contiguous range of the sorted copy).
- Pairs with h_j > h_i that are neighbours by (20) but lie beyond support * h_i are
  found from j's side (i is within support * h_j); the gather flags them (stored as ~i
  in row j) and a serial transpose appends them to row i, in increasing j. Rows are
  exactly the brute-force sets: own gathers in cell order, then those.
- The gather pass is compiled per dimension and periodic axes (:func:`gather_pass`, a
  generated module): the candidate loop then keeps its values in registers and has no
  branch on either. Per candidate it makes one test of (20), support * (h_i + min(h_i,
  h_j)) / 2, with unsigned indices (no negative-index wraparound); a particle's runs of
  cells are listed before any is scanned, so their bounds do not wait for the candidate
  loops' exits.
- One gather pass per call: each row is written into a slot sized from its count at
  the previous call (plus slack) and compacted; a row that outgrew its slot (first
  call, particles added or permuted, a sudden compression) costs a second pass with
  the exact counts. Every pass is gather-only (a particle writes only its own row)
  except the counting sort and the transpose, which are serial: the result is
  identical whatever the thread count.
- :class:`NeighbourSearch` keeps its buffers between calls (grow-only), so a step does
  not allocate the pair list anew; a :class:`Neighbours` it returns is valid until its
  next call. ``order`` (particles sorted by cell) is what the scheduler uses to
  restore memory locality (``ParticleSet.permute``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from framework import codegen

#: cells are at least support * h_max / CELL_SPREAD wide: a particle visits at most
#: ~(4 CELL_SPREAD + 1)^d cells however much h varies.
CELL_SPREAD = 16.0
#: cell width across the rows and along the last axis, in units of that smallest radius
CELL_FRACTION, CELL_FRACTION_LAST = 0.5, 0.25
#: at most this many cells per particle (memory: 8 bytes each)
CELLS_PER_PARTICLE = 2
#: particles per block of the gather (one scratch list of runs each), runs per batch
_BLOCK, _RUNS = 256, 64
#: relative padding of the cell ranges (rounding of x +- R never loses a cell)
_PAD = 1e-9


@dataclass
class Neighbours:
    offsets: np.ndarray  # int64 (n + 1,)
    indices: np.ndarray  # int32 (offsets[-1],)

    @property
    def n_pairs(self) -> int:
        return int(self.offsets[-1])

    def of(self, i: int) -> np.ndarray:
        return self.indices[self.offsets[i]:self.offsets[i + 1]]


class NeighbourSearch:
    """A reusable cell-list search for one run (fixed support and periodic box).

    Calling it with positions and smoothing lengths returns the :class:`Neighbours`; the
    arrays are views of buffers owned by the search, overwritten by the next call.
    ``passes`` counts the gather passes of the last call (1, or 2 when a row outgrew
    the slot its previous count gave it).
    """

    def __init__(self, support: float, box: np.ndarray | None = None):
        self.support = float(support)
        self.box = None if box is None else np.asarray(box, np.float64)
        self._buffers: dict[str, np.ndarray] = {}
        self._slots: np.ndarray | None = None  # per-row capacity for the next call
        self._period: np.ndarray | None = None
        self._n = -1
        self._order = np.zeros(0, np.int64)
        self.n_cells, self.passes = 0, 0

    def _buffer(self, name: str, size: int, dtype) -> np.ndarray:
        """A view of ``size`` items of a kept buffer: 5 % spare at first, 25 % when it grows."""
        buf = self._buffers.get(name)
        if buf is None or buf.shape[0] < size:
            spare = 0.05 if buf is None else 0.25
            buf = self._buffers[name] = np.empty(int((1.0 + spare) * size) + 16, dtype)
        return buf[:size]

    @property
    def order(self) -> np.ndarray:
        """Particle indices sorted by cell (row-major), from the last call."""
        return self._order

    @property
    def cells(self) -> np.ndarray:
        """Cell index of each particle (row-major over the slots), from the last call."""
        return self._fixed[0]

    def forget(self) -> None:
        """Drop the per-row counts of the last call (after the particles were permuted)."""
        self._slots = None

    def __call__(self, position: np.ndarray, h: np.ndarray) -> Neighbours:
        n, d = position.shape
        if n == 0:
            self._order = np.zeros(0, np.int64)
            return Neighbours(np.zeros(1, np.int64), np.zeros(0, np.int32))
        if self._period is None or self._n != n:
            self._setup(n, d)
        period, buf = self._period, self._buffer
        lo, size, ncell, n_cells, axis = _layout(position, h, period, self.support, self._widths,
                                                 CELLS_PER_PARTICLE * n + 64)
        if axis >= 0:
            raise ValueError(f"smoothing length too large for the periodic box along axis {axis - (3 - d)}: "
                             f"{self.support} * h_max > half the period {period[axis]:g}")
        self.n_cells = n_cells
        cell, order, xs, hs, counts, n_flag, slots = self._fixed
        start = buf("start", n_cells + 1, np.int64)
        _sort(position, h, lo, size, ncell, period, cell, order, start, xs, hs)
        self._order = order
        grid = (position, h, xs, hs, self.support, lo, size, ncell, period, order, start)
        self.passes = 1
        exact = self._slots is None
        gather = self._gather
        if exact:
            gather(*grid, counts, n_flag, slots, self._none, 0)
            self.passes = 2
        else:
            counts[:] = self._slots
        n_slots = _prefix(counts, slots)
        rows = buf("rows", n_slots, np.int32)
        if not gather(*grid, counts, n_flag, slots, rows, 1):  # a row outgrew its slot
            n_slots = _prefix(counts, slots)
            rows = buf("rows", n_slots, np.int32)
            gather(*grid, counts, n_flag, slots, rows, 1)
            exact = True
            self.passes += 1
        offsets, extra = self._offsets, self._extra
        n_pairs = _finish(counts, n_flag, rows, slots, exact, self._next_slots, extra, offsets)
        self._slots = self._next_slots
        if n_pairs < 0:  # exact rows and nothing to transpose: they are the result
            return Neighbours(slots, rows)
        pairs = buf("pairs", n_pairs, np.int32)
        _merge(slots, counts, rows, n_flag, offsets, pairs, extra)
        return Neighbours(offsets, pairs)

    def _setup(self, n: int, d: int) -> None:
        box = np.zeros(d) if self.box is None else self.box
        self._period = np.zeros(3)
        self._period[3 - d:] = box[:d]
        self._widths = cell_widths(1.0)
        self._n, self._slots = n, None
        self._fixed = (np.empty(n, np.int64), np.empty(n, np.int64), np.empty((n, d)), np.empty(n),
                       np.empty(n, np.int64), np.empty(n, np.int64), np.empty(n + 1, np.int64))
        self._offsets, self._extra = np.empty(n + 1, np.int64), np.empty(n, np.int64)
        self._next_slots = np.empty(n, np.int64)
        self._none = np.empty(0, np.int32)
        self._gather = gather_pass(d, self._period > 0)


def find_neighbours(position: np.ndarray, h: np.ndarray, support: float,
                    box: np.ndarray | None = None) -> Neighbours:
    """All pairs closer than support * (h_i + h_j) / 2, excluding self (fresh buffers)."""
    return NeighbourSearch(support, box)(np.asarray(position, np.float64), np.asarray(h, np.float64))


def cell_widths(reach: float) -> np.ndarray:
    """Cell widths per slot (the real axes are the last d of 3 slots) for radius ``reach``."""
    width = np.full(3, CELL_FRACTION * reach)
    width[2] = CELL_FRACTION_LAST * reach
    return width


@numba.njit(cache=True)
def _layout(x, h, period, support, widths, max_cells):
    """Bounds, cell sizes and counts for the radius support * max(h_min, h_max / CELL_SPREAD);
    the last value is the slot of a periodic axis whose half period is below support * h_max
    (-1 if none)."""
    lo, hi, h_min, h_max = _bounds(x, h, period)
    for s in range(3):
        if period[s] > 0 and support * h_max > 0.5 * period[s]:
            return lo, np.ones(3), np.ones(3, np.int64), 1, s
    reach = support * max(h_min, h_max / CELL_SPREAD)
    size, ncell = _grid(lo, hi, period, widths * reach, max_cells)
    return lo, size, ncell, ncell[0] * ncell[1] * ncell[2], -1


@numba.njit(cache=True)
def _sort(x, h, lo, size, ncell, period, cell, order, start, xs, hs):
    _bin(x, lo, size, ncell, period, cell)
    _counting_sort(cell, order, start)
    _sorted_copy(x, h, order, xs, hs)


@numba.njit(cache=True)
def _finish(counts, n_flag, rows, slots, exact, next_slots, extra, offsets):
    """Slots for the next call; if the rows need compacting or transposing, the final
    offsets (and extra[j], the flagged pairs to append to row j) and the pair count,
    else -1."""
    any_flag = False
    for i in range(counts.shape[0]):
        next_slots[i] = counts[i] + 2 + counts[i] // 8
        any_flag = any_flag or n_flag[i] > 0
    if exact and not any_flag:
        return -1
    _count_flagged(slots, counts, rows, n_flag, extra)
    return _prefix_sum2(counts, extra, offsets)


@numba.njit(cache=True)
def _bounds(x, h, period):
    """Bounding box (cell slots: real axes are the last d of 3) and min/max of h."""
    n, d = x.shape
    lo = np.zeros(3)
    hi = np.zeros(3)
    for k in range(d):
        lo[3 - d + k] = np.inf
        hi[3 - d + k] = -np.inf
    h_min, h_max = np.inf, 0.0
    for i in range(n):
        for k in range(d):
            s = 3 - d + k
            v = x[i, k]
            if v < lo[s]:
                lo[s] = v
            if v > hi[s]:
                hi[s] = v
        h_min = min(h_min, h[i])
        h_max = max(h_max, h[i])
    for s in range(3):
        if period[s] > 0:
            lo[s], hi[s] = 0.0, period[s]
    return lo, hi, h_min, h_max


@numba.njit(cache=True)
def _grid(lo, hi, period, width, max_cells):
    """Cell widths and counts per slot for cells about ``width`` wide, at most max_cells."""
    size = np.ones(3)
    ncell = np.ones(3, np.int64)
    scale = 1.0
    while True:
        for s in range(3):
            w = width[s] * scale if width[s] > 0 else 1.0
            extent = hi[s] - lo[s]
            if period[s] > 0:
                ncell[s] = max(1, int(period[s] / w))
                size[s] = period[s] / ncell[s]
            elif extent > 0:
                ncell[s] = int(extent / w) + 1
                size[s] = w
            else:
                ncell[s] = 1
                size[s] = w
        if ncell[0] * ncell[1] * ncell[2] <= max_cells:
            return size, ncell
        scale *= 1.5  # a sparse cloud with one small h must not allocate a huge empty grid


@numba.njit(cache=True, parallel=True)
def _bin(x, lo, size, ncell, period, cell):
    n, d = x.shape
    for i in numba.prange(n):
        c = 0
        for s in range(3):
            cs = 0
            k = s - (3 - d)
            if k >= 0:
                # u >= 0 (or NaN): truncation is the floor; a periodic image may round up to
                # ncell (cell 0); clamped like the open axes
                cs = int(_unit(x[i, k], lo[s], size[s], period[s]))
                if period[s] > 0 and cs >= ncell[s]:
                    cs -= ncell[s]
                cs = min(max(cs, 0), ncell[s] - 1)
            c = c * ncell[s] + cs
        cell[i] = c


@numba.njit(cache=True)
def _counting_sort(cell, order, start):
    """Stable sort of the particles by cell: order[start[c]:start[c + 1]] are cell c's."""
    n_cells = start.shape[0] - 1
    start[:] = 0
    for i in range(cell.shape[0]):
        start[cell[i] + 1] += 1
    for c in range(n_cells):
        start[c + 1] += start[c]
    for i in range(cell.shape[0]):
        c = cell[i]
        order[start[c]] = i
        start[c] += 1
    for c in range(n_cells, 0, -1):  # start[c] now holds the end of cell c
        start[c] = start[c - 1]
    start[0] = 0


@numba.njit(cache=True, parallel=True)
def _sorted_copy(x, h, order, xs, hs):
    for t in numba.prange(order.shape[0]):
        j = order[t]
        for k in range(x.shape[1]):
            xs[t, k] = x[j, k]
        hs[t] = h[j]


@numba.njit(cache=True, inline="always")
def _unit(v, lo, size, period):
    """Coordinate in cell units (periodic: of the image in [0, period), which v is already
    unless it left the box since the last wrap: the float modulo is a library call)."""
    if period > 0:
        return (v if 0.0 <= v < period else v % period) / size
    return (v - lo) / size


@numba.njit(cache=True, inline="always")
def _cell_range(u, reach, inv, nc, period):
    """Unwrapped cell coordinates [a, b] overlapping [u - reach, u + reach] (u in cell units,
    ``inv`` the inverse cell size)."""
    r = reach * (1.0 + _PAD) * inv + _PAD
    a = int(np.floor(u - r))
    b = int(np.floor(u + r))
    if period > 0:
        if b - a + 1 >= nc:
            return 0, nc - 1
        return a, b
    return max(a, 0), min(b, nc - 1)


@numba.njit(cache=True, inline="always")
def _gap(u, a, size, nc, period):
    """Distance from coordinate u to the slab of cell a (both in cell units), as a length;
    on a periodic slot, to the nearest image of the slab."""
    g = _slab_gap(u, a)
    if period > 0:
        g = min(g, _slab_gap(u, a - nc), _slab_gap(u, a + nc))
    return max(g - _PAD, 0.0) * size


@numba.njit(cache=True, inline="always")
def _slab_gap(u, a):
    return max(a - u, u - a - 1.0, 0.0)


@numba.njit(cache=True, inline="always")
def _image(dx, period, inverse):
    """Minimum image of a separation along an axis of period ``period`` (0: not periodic);
    |dx| <= period / 2 is its own image (rint would give 0), so most pairs skip the rint."""
    if period > 0 and abs(dx) > 0.5 * period:
        return dx - period * np.rint(dx * inverse)
    return dx


@numba.njit(cache=True, inline="always")
def _scan(i, runs, n_runs, xs, hs, order, y0, y1, y2, h_i, support, pp, qq, rows, pos, end, fill, found, flagged,
          d, px, py, pz):
    """Test the candidates of runs[0:n_runs] (ranges of the sorted copy) against i: (20) is
    one test against support * (h_i + min(h_i, h_j)) / 2, which is within support * h_i and
    within the pair's reach. A pair beyond support * h_j (j does not find i: the transpose
    adds i to row j) is written as ~j. The row is written from rows[pos] on while it fits
    before ``end`` when ``fill``. ``pp``, ``qq``: period and its inverse per real axis;
    ``d`` and whether each real axis is periodic (px, py, pz) are compile-time constants."""
    half = 0.5 * support
    for k in range(n_runs):
        # unsigned: the array accesses need no negative-index wraparound
        for t in range(np.uint64(runs[2 * k]), np.uint64(runs[2 * k + 1])):
            dx = xs[t, 0] - y0
            if px:
                dx = _image(dx, pp[0], qq[0])
            r2 = dx * dx
            if d > 1:
                dx = xs[t, 1] - y1
                if py:
                    dx = _image(dx, pp[1], qq[1])
                r2 += dx * dx
            if d > 2:
                dx = xs[t, 2] - y2
                if pz:
                    dx = _image(dx, pp[2], qq[2])
                r2 += dx * dx
            h_j = hs[t]
            lim = half * (h_i + min(h_i, h_j))
            if not r2 < lim * lim:  # (a NaN is no neighbour, as in brute force)
                continue
            j = order[t]
            if j == i:
                continue
            r_j = support * h_j
            far = r2 >= r_j * r_j
            if fill and found < end - pos:
                rows[pos + found] = ~j if far else j
            found += 1
            flagged += far
    return found, flagged


@numba.njit(cache=True, inline="always")
def _row(i, x, h, xs, hs, support, lo, size, inv, ncell, period, pp, qq, order, start, runs, rows, pos, end,
         fill, d, p0, p1, p2):
    """Particle i's own gathers and how many are flagged (see :func:`_scan`).

    Rows of cells (slots 0, 1) are visited only where they reach the sphere of radius
    support * h_i; in each, the run of cells along the last slot is cut to the chord. The
    runs are listed first (a batch at a time), then scanned: their bounds do not wait for
    the candidate loops. ``d`` and whether each slot is periodic (p0, p1, p2) are
    compile-time constants."""
    off = 3 - d
    n0, n1, n2 = ncell[0], ncell[1], ncell[2]
    h_i = h[i]
    r_i = support * h_i
    reach2 = (r_i * (1.0 + _PAD)) ** 2
    y0 = x[i, 0]
    y1 = x[i, 1] if d > 1 else 0.0
    y2 = x[i, 2] if d > 2 else 0.0
    u0 = u1 = 0.0
    a0, b0, a1, b1 = 0, 0, 0, 0
    if off == 0:
        u0 = _unit(x[i, 0], lo[0], size[0], period[0])
        a0, b0 = _cell_range(u0, r_i, inv[0], n0, period[0])
    if off <= 1:
        u1 = _unit(x[i, 1 - off], lo[1], size[1], period[1])
        a1, b1 = _cell_range(u1, r_i, inv[1], n1, period[1])
    u2 = _unit(x[i, 2 - off], lo[2], size[2], period[2])
    found = 0
    flagged = 0
    if not np.isfinite(u0 + u1 + u2 + r_i):  # no cell range: no neighbours (brute force: none)
        return found, flagged
    n_runs = 0
    batch = runs.shape[0] // 2 - 2
    c0, c1 = a0, a1
    while c0 <= b0:
        rest = reach2
        if off == 0:
            g = _gap(u0, c0, size[0], n0, period[0])
            rest -= g * g
        if off <= 1:
            g = _gap(u1, c1, size[1], n1, period[1])
            rest -= g * g
        if rest >= 0.0:
            a2, b2 = _cell_range(u2, np.sqrt(rest), inv[2], n2, period[2])
            w0 = _wrap(c0, n0) if p0 else c0
            w1 = _wrap(c1, n1) if p1 else c1
            base = (w0 * n1 + w1) * n2
            # the run of cells along the last slot: one or two contiguous runs of `order`
            if p2 and a2 < 0:
                runs[2 * n_runs] = start[base + a2 + n2]
                runs[2 * n_runs + 1] = start[base + n2]
                n_runs += 1
                a2 = 0
            elif p2 and b2 >= n2:
                runs[2 * n_runs] = start[base + a2]
                runs[2 * n_runs + 1] = start[base + n2]
                n_runs += 1
                a2, b2 = 0, b2 - n2
            runs[2 * n_runs] = start[base + a2]
            runs[2 * n_runs + 1] = start[base + b2 + 1]
            n_runs += 1
        c1 += 1
        if c1 > b1:
            c1 = a1
            c0 += 1
        if n_runs >= batch or c0 > b0:
            found, flagged = _scan(i, runs, n_runs, xs, hs, order, y0, y1, y2, h_i, support, pp, qq, rows, pos,
                                   end, fill, found, flagged, d, (p0, p1, p2)[off], (p1, p2, False)[off],
                                   p2 and off == 0)
            n_runs = 0
    return found, flagged


#: the compile-time constants of :func:`_gather_pass`, bound per search by :func:`gather_pass`
DIMENSION, PERIODIC_0, PERIODIC_1, PERIODIC_2 = 3, False, False, False


def _gather_pass(x, h, xs, hs, support, lo, size, ncell, period, order, start, counts, n_flag, slots, rows, fill):
    """Pass ``fill = 0`` counts each row (and its flagged pairs) into counts and n_flag;
    pass 1 also writes row i into ``rows[slots[i]:slots[i + 1]]`` and returns False if
    some row did not fit its slot. Each block of particles has a scratch list of runs."""
    n, d = x.shape
    inv = 1.0 / size
    pp = period[3 - d:].copy()  # per real axis
    qq = np.zeros(d)
    for k in range(d):
        if pp[k] > 0:
            qq[k] = 1.0 / pp[k]
    n_blocks = (n + _BLOCK - 1) // _BLOCK
    overflow = 0
    for b in numba.prange(n_blocks):
        runs = np.empty(2 * _RUNS, np.int64)
        for i in range(b * _BLOCK, min(n, (b + 1) * _BLOCK)):
            pos, end = (slots[i], slots[i + 1]) if fill else (0, 0)
            found, flagged = _row(i, x, h, xs, hs, support, lo, size, inv, ncell, period, pp, qq, order, start,
                                  runs, rows, pos, end, fill, DIMENSION, PERIODIC_0, PERIODIC_1, PERIODIC_2)
            if fill and found > end - pos:
                overflow += 1
            counts[i] = found
            n_flag[i] = flagged
    return overflow == 0


def gather_pass(d: int, periodic) -> object:
    """:func:`_gather_pass` compiled for dimension ``d`` and the periodic slots (three
    bools; the real axes are the last d): as constants, they leave the candidate loop no
    branch on either and its values in registers. A generated module (framework.codegen),
    so that numba's disk cache reloads it."""
    flags = tuple(bool(p) for p in periodic)
    tag = "".join("p" if p else "o" for p in flags[3 - d:])
    module = codegen.bind(f"neighbours-gather-{d}d-{tag}", (_gather_pass,),
                          {"DIMENSION": int(d), "PERIODIC_0": flags[0], "PERIODIC_1": flags[1],
                           "PERIODIC_2": flags[2]})
    return module._gather_pass  # noqa: SLF001 - the generated module's copy of our own private kernel


@numba.njit(cache=True, inline="always")
def _wrap(c, nc):
    """c modulo nc for c in [-nc, 2 nc) (a cell range never spans more than one period)."""
    if c < 0:
        return c + nc
    if c >= nc:
        return c - nc
    return c


@numba.njit(cache=True)
def _prefix(counts, offsets):
    offsets[0] = 0
    for i in range(counts.shape[0]):
        offsets[i + 1] = offsets[i] + counts[i]
    return offsets[-1]


@numba.njit(cache=True)
def _prefix_sum2(a, b, offsets):
    offsets[0] = 0
    for i in range(a.shape[0]):
        offsets[i + 1] = offsets[i] + a[i] + b[i]
    return offsets[-1]


@numba.njit(cache=True)
def _count_flagged(slots, counts, rows, n_flag, extra):
    """extra[j] = number of flagged pairs (i -> ~j): rows j that need i appended."""
    extra[:] = 0
    for i in range(counts.shape[0]):
        if n_flag[i] == 0:
            continue
        for e in range(slots[i], slots[i] + counts[i]):
            if rows[e] < 0:
                extra[~rows[e]] += 1


@numba.njit(cache=True, parallel=True)
def _copy_rows(slots, counts, rows, offsets, pairs):
    for i in numba.prange(counts.shape[0]):
        base = offsets[i] - slots[i]
        for e in range(slots[i], slots[i] + counts[i]):
            r = rows[e]
            pairs[base + e] = r ^ (r >> 31)  # ~j -> j


@numba.njit(cache=True)
def _merge(slots, counts, rows, n_flag, offsets, pairs, extra):
    """Rows = own gathers, then the flagged pairs of the other side in increasing i."""
    _copy_rows(slots, counts, rows, offsets, pairs)
    n = counts.shape[0]
    for j in range(n):  # extra becomes the next free slot of row j
        extra[j] = offsets[j] + counts[j]
    for i in range(n):
        if n_flag[i] == 0:
            continue
        for e in range(slots[i], slots[i] + counts[i]):
            if rows[e] < 0:
                j = ~rows[e]
                pairs[extra[j]] = i
                extra[j] += 1
