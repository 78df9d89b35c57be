"""Every built-in 1D Riemann preset keeps its waves away from its boundary layers: the
boundary particles move with the end states, and up to t_end neither they nor the exact
waves (plugins/riemann/exact.py) cross into the other's region."""

import pytest

from plugins.riemann.exact import waves
from problems.sod import PRESETS, Sod

#: clearance between a boundary layer and the nearest wave at t_end, in particle spacings
#: (the finer side's: low-density-region has a single right-hand fluid particle)
MARGIN = 4


@pytest.mark.parametrize("preset", PRESETS)
def test_waves_and_boundary_layers_stay_apart(preset):
    prm = Sod.Params(preset=preset)
    x, _, _, fixed = Sod(prm).lattice()
    left, right = (prm.left.density, prm.left.velocity, prm.left.pressure), \
        (prm.right.density, prm.right.velocity, prm.right.pressure)
    w = waves(left, right, prm.gamma)
    t, x0 = prm.t_end, prm.interface
    # a wave across which nothing changes (p* equal to the side's pressure) carries nothing
    fastest_left = min(w.left_speeds) if abs(w.p_star / left[2] - 1) > 1e-9 else w.u_star
    fastest_right = max(w.right_speeds) if abs(w.p_star / right[2] - 1) > 1e-9 else w.u_star
    margin = MARGIN * min(x[1] - x[0], x[-1] - x[-2])
    left_layer_edge = x[fixed][x[fixed] < x0].max() + left[1] * t
    right_layer_edge = x[fixed][x[fixed] > x0].min() + right[1] * t
    assert left_layer_edge + margin < x0 + fastest_left * t, (left_layer_edge, x0 + fastest_left * t)
    assert right_layer_edge - margin > x0 + fastest_right * t, (right_layer_edge, x0 + fastest_right * t)
