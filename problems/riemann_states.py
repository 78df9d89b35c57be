"""Named 1D Riemann problems (data only): states are (rho, u, p), gamma = 1.4.

Toro's tests 1-5 are those of Toro (2009), §4.3.3, on [0, 1] with x0 = 0.5 and his
output times; his tabulated exact star values are checked in the tests. Test 5 runs on
[-0.7, 1.25] instead: its boundary particles move with the end states (+19.6 and -6.2),
and on [0, 1] they reached the shocked gas before t = 0.035. ``sod-paper`` is
the shock tube of Molteni & Bilello (the paper's Figs. 3-4), ``sod-standard`` Sod's (1978).

The extreme states of the stability matrix (docs/stability.md), also on [0, 1] with
x0 = 0.5: ``strong-blast-1e5`` and ``strong-blast-1e8`` are Sod's densities (1 | 0.125)
at rest with the right pressure lowered to 1e-5 and 1e-8 of the left one (shock Mach
numbers 134 and 4.2e3 into the cold gas; the star state is already at its
strong-shock limit, so the two differ only in how cold the pre-shock gas is). Toro's
test 3 is the pressure ratio 1e5 at equal densities. ``low-density-region`` is a gas
of density 1e-6 of its surroundings in pressure equilibrium with it, at rest: the exact
solution is the initial state (a stationary contact), so any motion is numerical; its
sound speed is 1000 times that of the dense side (1183), and its end time 0.02 is about 24
sound crossings of the unit domain by the thin gas, twice the latest stop seen there (AV-SPH
at t = 0.009); its time step is the thin gas's, so 0.2 would cost 1e5 steps.
``mach-30-collision`` is two equal streams, each at Mach 30 towards x0 (rho = 1.4, p = 1, so a = 1 and u = +-30),
giving two shocks at +-6.03 (Mach 36 relative to the incoming gas) and a compression to
8.37 (p* = 1514). Its end time 0.01 keeps the inflowing boundary particles (which move
at +-30) well away from the shocked slab.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class RiemannState:
    """Left and right (rho, u, p), interface x0, domain, output time, one-line description."""

    left: tuple[float, float, float]
    right: tuple[float, float, float]
    x0: float
    domain: tuple[float, float]
    t_end: float
    description: str
    gamma: float = 1.4


STATES: dict[str, RiemannState] = {
    "sod-standard": RiemannState(
        (1.0, 0.0, 1.0), (0.125, 0.0, 0.1), 0.0, (-0.5, 0.5), 0.2,
        "Sod (1978) shock tube: left rarefaction, contact, right shock"),
    "sod-paper": RiemannState(
        (1.0, 0.0, 1.0), (0.25, 0.0, 0.175), 0.0, (-20.0, 20.0), 6.081,
        "Molteni & Bilello shock tube (their Figs. 3-4): rarefaction head near x = -7.2, shock near x = 9"),
    "toro-1": RiemannState(
        (1.0, 0.0, 1.0), (0.125, 0.0, 0.1), 0.5, (0.0, 1.0), 0.25,
        "Toro test 1 (Sod): left rarefaction, contact, right shock"),
    "toro-2": RiemannState(
        (1.0, -2.0, 0.4), (1.0, 2.0, 0.4), 0.5, (0.0, 1.0), 0.15,
        "Toro test 2 ('123 problem'): two strong rarefactions, near-vacuum star region"),
    "toro-3": RiemannState(
        (1.0, 0.0, 1000.0), (1.0, 0.0, 0.01), 0.5, (0.0, 1.0), 0.012,
        "Toro test 3 (left half of the Woodward-Colella blast wave): strong right shock"),
    "toro-4": RiemannState(
        (1.0, 0.0, 0.01), (1.0, 0.0, 100.0), 0.5, (0.0, 1.0), 0.035,
        "Toro test 4 (right half of the Woodward-Colella blast wave): strong left shock"),
    "toro-5": RiemannState(
        (5.99924, 19.5975, 460.894), (5.99242, -6.19633, 46.0950), 0.5, (-0.7, 1.25), 0.035,
        "Toro test 5: collision of the shocks of tests 3 and 4, three right-moving waves"),
    "vacuum-generating": RiemannState(
        (1.0, -4.0, 0.4), (1.0, 4.0, 0.4), 0.5, (0.0, 1.0), 0.1,
        "Two rarefactions that generate vacuum: u_R - u_L = 8 > 2 (a_L + a_R)/(gamma - 1) = 7.48"),
    "strong-blast-1e5": RiemannState(
        (1.0, 0.0, 1.0), (0.125, 0.0, 1e-5), 0.5, (0.0, 1.0), 0.2,
        "Strong blast: Sod's densities with pressure ratio 1e5, shock at Mach 134 into cold gas"),
    "strong-blast-1e8": RiemannState(
        (1.0, 0.0, 1.0), (0.125, 0.0, 1e-8), 0.5, (0.0, 1.0), 0.2,
        "Strong blast: Sod's densities with pressure ratio 1e8, shock at Mach 4.2e3 into cold gas"),
    "low-density-region": RiemannState(
        (1.0, 0.0, 1.0), (1e-6, 0.0, 1.0), 0.5, (0.0, 1.0), 0.02,
        "Region of density 1e-6 of its surroundings in pressure equilibrium: a stationary contact"),
    "mach-30-collision": RiemannState(
        (1.4, 30.0, 1.0), (1.4, -30.0, 1.0), 0.5, (0.0, 1.0), 0.01,
        "Two streams colliding at Mach 30 each (a = 1, u = +-30): two strong reflected shocks"),
}

#: Toro's five tests in order, for loops over "the classic tests"
TORO_TESTS = ("toro-1", "toro-2", "toro-3", "toro-4", "toro-5")
#: the extreme states added for the stability matrix (docs/stability.md)
EXTREME_TESTS = ("strong-blast-1e5", "strong-blast-1e8", "low-density-region", "mach-30-collision")
#: every problem of the stability matrix, in table order
STABILITY_TESTS = TORO_TESTS + ("vacuum-generating",) + EXTREME_TESTS
