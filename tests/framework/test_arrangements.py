"""framework.arrangements: counts, spacing and isotropy of the lattices; the glass's density
scatter on a periodic box and its disk cache."""

import numpy as np
import pytest

from framework import arrangements
from framework.arrangements import arrange, glass_cells, glass_path, hexagonal, lattice, relax


def neighbour_vectors(x, box, radius):
    """Minimum-image separations (pairs, d) shorter than ``radius`` (brute force)."""
    d = x[:, None, :] - x[None, :, :]
    d -= box * np.rint(d / box)
    r = np.linalg.norm(d, axis=2)
    return d[(r > 0) & (r < radius)]


def moment_anisotropy(vectors) -> float:
    """1 - smallest / largest eigenvalue of the second-moment tensor of the unit vectors."""
    e = vectors / np.linalg.norm(vectors, axis=1, keepdims=True)
    w = np.linalg.eigvalsh(e.T @ e)
    return 1.0 - w[0] / w[-1]


def test_lattice_counts_and_spacing():
    x = lattice((0.0, -1.0), (1.0, 1.0), 0.1)
    assert x.shape == (200, 2)
    assert np.allclose(np.sort(np.unique(x[:, 0].round(12))), np.arange(10) * 0.1 + 0.05)
    x = lattice((0.0, 0.0, 0.0), (1.0, 1.0, 1.0), 0.26)  # 1 / 0.26 = 3.85 -> 4 cells of 0.25
    assert x.shape == (64, 3) and np.allclose(np.unique(x[:, 2].round(12)), [0.125, 0.375, 0.625, 0.875])


@pytest.mark.parametrize("d, s", [(2, 0.05), (3, 0.125)])
def test_hexagonal_is_close_packed_and_isotropic(d, s):
    box = np.ones(d)
    x = hexagonal(np.zeros(d), box, s, np.ones(d, bool))
    assert abs(len(x) * s**d - 1.0) < 0.05  # the volume per particle is s^d up to the rounding
    a = s * (np.sqrt(2.0 / np.sqrt(3.0)) if d == 2 else 2.0 ** (1.0 / 6.0))  # nearest distance
    first = neighbour_vectors(x, box, 1.2 * a)
    r = np.linalg.norm(first, axis=1)
    assert len(first) == len(x) * (6 if d == 2 else 12)  # 6 (triangular) / 12 (fcc) nearest neighbours
    assert np.allclose(r, a, rtol=0.08)
    assert moment_anisotropy(first) < 0.05


def test_hexagonal_has_an_even_row_count_on_a_periodic_axis():
    for height in (0.55, 0.65, 0.75):
        y = np.unique(hexagonal((0.0, 0.0), (1.0, height), 0.1, (True, True))[:, 1].round(12))
        assert y.size % 2 == 0
    assert np.unique(hexagonal((0.0,), (1.0,), 0.1)).size == 10  # 1D: the lattice


def test_lattice_is_isotropic_only_to_second_order():
    x = lattice((0.0, 0.0), (1.0, 1.0), 0.1)
    assert moment_anisotropy(neighbour_vectors(x, np.ones(2), 0.25)) < 1e-12


def test_glass_density_scatter_is_small_on_a_periodic_box():
    """From the jittered lattice (scatter ~0.13) to below 1 %; the glass is isotropic."""
    x, history = relax((24, 24))
    assert history[0] > 0.1 and min(history) < 0.01
    assert len(history) < arrangements.MAX_ITERATIONS
    assert x.shape == (576, 2) and np.all((x >= 0) & (x < 24))
    near = neighbour_vectors(x, np.array([24.0, 24.0]), 2.0)
    assert moment_anisotropy(near) < 0.05
    assert np.linalg.norm(near, axis=1).min() > 0.5  # no two particles closer than half the spacing


def test_glass_is_cached_on_disk(monkeypatch):
    first = glass_cells((12, 10))
    assert glass_path((12, 10), "cubic-spline").exists()

    def rebuild(*args, **kwargs):
        raise AssertionError("the cached glass was rebuilt")

    monkeypatch.setattr(arrangements, "relax", rebuild)
    np.testing.assert_array_equal(glass_cells((12, 10)), first)
    x = arrange("glass", (1.0, 0.0), (2.2, 1.0), 0.1)  # 12 x 10 cells: the cached glass, scaled
    np.testing.assert_allclose(x, (1.0, 0.0) + first * 0.1)


def test_glass_needs_room_for_the_kernel():
    with pytest.raises(ValueError, match="at least 5 cells"):
        relax((20, 3))


def test_unknown_arrangement():
    with pytest.raises(ValueError, match="unknown arrangement"):
        arrange("random", (0.0,), (1.0,), 0.1)
