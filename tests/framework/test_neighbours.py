"""Cell-list neighbour search against brute force (variable h, 1D/2D/3D, periodic)."""

import numba
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from framework.neighbours import NeighbourSearch, find_neighbours


def brute_force(x, h, support, box):
    n, d = x.shape
    dx = x[None, :, :] - x[:, None, :]
    for k in range(d):
        if box[k] > 0:
            dx[..., k] -= box[k] * np.rint(dx[..., k] / box[k])
    r = np.sqrt((dx**2).sum(-1))
    reach = 0.5 * support * (h[:, None] + h[None, :])
    close = (r < reach) & ~np.eye(n, dtype=bool)
    return [set(np.nonzero(row)[0]) for row in close]


@settings(max_examples=60, deadline=None)
@given(d=st.integers(1, 3), n=st.integers(1, 120), seed=st.integers(0, 2**31 - 1),
       h_spread=st.floats(1.0, 8.0), periodic=st.lists(st.booleans(), min_size=3, max_size=3))
def test_matches_brute_force(d, n, seed, h_spread, periodic):
    rng = np.random.default_rng(seed)
    box = np.array([4.0, 3.0, 5.0][:d]) * np.array(periodic[:d])
    x = rng.uniform(0.0, 1.0, (n, d)) * np.array([4.0, 3.0, 5.0][:d])
    h = 0.05 * np.exp(rng.uniform(0, np.log(h_spread), n))
    if np.any(box > 0):  # keep the support below half a period
        h = np.minimum(h, 0.2 * box[box > 0].min() / 2.0)
    nb = find_neighbours(x, h, 2.0, box)
    expected = brute_force(x, h, 2.0, box)
    for i in range(n):
        found = nb.of(i)
        assert len(found) == len(set(found)), "duplicate neighbour"
        assert set(found) == expected[i]


@pytest.mark.parametrize("d", [1, 2, 3])
def test_periodic_lattice_with_support_near_half_the_period(d):
    """Few cells per period (every row of cells is visited, through its nearest image)."""
    n = {1: 6, 2: 6, 3: 6}[d]
    line = (np.arange(n) + 0.5) / n
    x = np.stack([g.ravel() for g in np.meshgrid(*([line] * d), indexing="ij")], axis=1)
    box = np.ones(d)
    for shift in (0.0, 0.0123, -0.3):
        nb = find_neighbours(x + shift, np.full(len(x), 0.24), 2.0, box)
        expected = brute_force(x + shift, np.full(len(x), 0.24), 2.0, box)
        assert all(set(nb.of(i)) == expected[i] for i in range(len(x)))


def test_clustered_particles_with_one_large_h():
    """A sparse grid (one large h, many small cells) still finds every pair."""
    rng = np.random.default_rng(1)
    x = np.concatenate([rng.normal(0, 0.01, (300, 2)), rng.uniform(-50, 50, (20, 2))])
    h = np.full(len(x), 0.002)
    h[-1] = 3.0
    nb = find_neighbours(x, h, 2.0)
    expected = brute_force(x, h, 2.0, np.zeros(2))
    assert all(set(nb.of(i)) == expected[i] for i in range(len(x)))


def test_deterministic_order():
    rng = np.random.default_rng(2)
    x = rng.uniform(0, 1, (500, 2))
    h = np.full(500, 0.03)
    a, b = find_neighbours(x, h, 2.0), find_neighbours(x, h, 2.0)
    np.testing.assert_array_equal(a.offsets, b.offsets)
    np.testing.assert_array_equal(a.indices, b.indices)


def rows(nb, n):
    return [nb.of(i).tolist() for i in range(n)]


@settings(max_examples=25, deadline=None)
@given(d=st.integers(1, 3), n=st.integers(2, 150), seed=st.integers(0, 2**31 - 1),
       periodic=st.lists(st.booleans(), min_size=3, max_size=3), reach=st.floats(0.05, 0.45))
def test_reused_search_follows_moving_particles(d, n, seed, periodic, reach):
    """One NeighbourSearch over several calls (rows written into slots sized from the
    previous counts, re-gathered when a row outgrows its slot) equals brute force each time,
    also after a compression that doubles the neighbour counts."""
    rng = np.random.default_rng(seed)
    lengths = np.array([4.0, 3.0, 5.0][:d])
    box = lengths * np.array(periodic[:d])
    x = rng.uniform(0.0, 1.0, (n, d)) * lengths
    # support * h_max = reach * the shortest length (up to 0.45 of a period: few cells per period)
    h = np.exp(rng.uniform(0, np.log(3.0), n))
    h *= reach * lengths.min() / (2.0 * h.max())
    search = NeighbourSearch(2.0, box)
    for step in range(4):
        if step == 2:  # compress the cloud: every row outgrows its slot
            x = x * 0.5
        nb = search(x, h)
        expected = brute_force(x, h, 2.0, box)
        for i in range(n):
            found = nb.of(i)
            assert len(found) == len(set(found)), "duplicate neighbour"
            assert set(found) == expected[i], f"row {i} at call {step}"
        x = x + rng.normal(0.0, 0.02, x.shape)


def test_h_spread_beyond_the_cell_clamp():
    """h over three decades (cells clamped to support * h_max / CELL_SPREAD) in 2D, periodic in y."""
    rng = np.random.default_rng(3)
    x = rng.uniform(0, 10, (400, 2))
    h = 10.0 ** rng.uniform(-2.5, 0.3, 400)
    box = np.array([0.0, 10.0])
    nb = find_neighbours(x, h, 2.0, box)
    expected = brute_force(x, h, 2.0, box)
    assert all(set(nb.of(i)) == expected[i] for i in range(len(x)))


def test_rows_identical_for_any_thread_count():
    """Gather-only passes: the rows, in order, do not depend on the number of threads."""
    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("needs 2 numba threads")
    rng = np.random.default_rng(4)
    x = rng.uniform(0, 1, (3000, 2))
    h = 0.01 * np.exp(rng.uniform(0, 1.5, 3000))  # variable h: transposed pairs too
    before = numba.get_num_threads()
    try:
        results = []
        for threads in (1, 2):
            numba.set_num_threads(threads)
            search = NeighbourSearch(2.0, np.array([1.0, 0.0]))
            search(x, h)
            nb = search(x + 1e-4, h)  # the second call uses the slots of the first
            results.append((nb.offsets.copy(), nb.indices.copy()))
    finally:
        numba.set_num_threads(before)
    np.testing.assert_array_equal(results[0][0], results[1][0])
    np.testing.assert_array_equal(results[0][1], results[1][1])


def test_order_sorts_particles_by_cell():
    rng = np.random.default_rng(5)
    x = rng.uniform(0, 1, (500, 2))
    search = NeighbourSearch(2.0)
    search(x, np.full(500, 0.02))
    order = search.order
    assert sorted(order.tolist()) == list(range(500))
    assert search.n_cells > 1 and np.all(np.diff(search.cells[order]) >= 0)
    # row-major cells: the first axis never decreases by more than a cell width along the order
    assert np.all(np.diff(x[order, 0]) > -2 * 2.0 * 0.02)


@pytest.mark.parametrize("d, box", [(1, [0.0]), (2, [0.0, 1.0]), (2, [1.0, 1.0]), (3, [1.0, 0.0, 1.0])])
def test_nan_position_has_no_neighbours_and_is_no_neighbour(d, box):
    """As in brute force (a NaN separation is not below the reach); the search must not
    read outside its cells for it."""
    rng = np.random.default_rng(6)
    x = rng.uniform(0, 1, (200, d))
    x[7, 0] = x[9, -1] = np.nan
    h = np.full(200, 0.05)
    box = np.array(box)
    nb = find_neighbours(x, h, 2.0, box)
    with np.errstate(invalid="ignore"):
        expected = brute_force(x, h, 2.0, box)
    assert len(nb.of(7)) == len(nb.of(9)) == 0
    assert all(set(nb.of(i)) == expected[i] for i in range(len(x)))
