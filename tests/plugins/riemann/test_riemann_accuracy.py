"""p* of the approximate solvers on Toro's five tests against the exact solver: every
number of the error table in docs/riemann.md is measured here, and each band holds."""

from pathlib import Path

import numpy as np
import pytest

from plugins.riemann.exact import Exact
from plugins.riemann.hll import HLL
from plugins.riemann.hllc import HLLC
from plugins.riemann.pvrs import PVRS
from plugins.riemann.trrs import TRRS
from plugins.riemann.two_shock import TwoShock
from problems.riemann_states import STATES, TORO_TESTS

DOC = Path(__file__).resolve().parents[3] / "docs" / "riemann.md"
CLASSES = {cls.name: cls for cls in (Exact, HLLC, HLL, TwoShock, PVRS, TRRS)}
MARKER = "<!-- p-star-error-table"


def error_table():
    """Rows of the docs table: (solver instance, [5 tabulated errors], band)."""
    lines = DOC.read_text().splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith(MARKER)) + 3
    rows = []
    for line in lines[start:]:
        if not line.startswith("|"):
            break
        cells = [c.strip().strip("`") for c in line.strip("|").split("|")]
        params = {k: int(v) if v.isdigit() else v for k, v in (kv.split("=") for kv in cells[1].split(","))
                  } if cells[1] != "-" else {}
        rows.append(pytest.param(CLASSES[cells[0]](params), [float(c) for c in cells[2:7]], float(cells[7]),
                                 id=f"{cells[0]}[{cells[1]}]"))
    return rows


ROWS = error_table()


def toro_arrays():
    left = np.array([STATES[n].left for n in TORO_TESTS]).T
    right = np.array([STATES[n].right for n in TORO_TESTS]).T
    return left, right


def test_table_covers_every_solver_default():
    tabulated = {(row.values[0].name, row.values[0].params) for row in ROWS}
    for cls in CLASSES.values():
        assert (cls.name, cls.Params()) in tabulated, f"{cls.name} (defaults) missing from docs/riemann.md"


@pytest.mark.parametrize("solver, tabulated, band", ROWS)
def test_p_star_error_band_on_toro_tests(solver, tabulated, band):
    left, right = toro_arrays()
    p_exact, _ = Exact().solve(*left, *right, 1.4)
    p, _ = solver.solve(*left, *right, 1.4)
    error = p / p_exact - 1
    np.testing.assert_allclose(error, tabulated, rtol=1e-4, atol=6e-5,
                               err_msg="docs/riemann.md p* error table is out of date")
    assert np.max(np.abs(error[[0, 2, 3, 4]])) <= band
