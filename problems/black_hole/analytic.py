r"""The analytic solution: transonic accretion with a standing shock onto a black hole (flat 2D flow).

The analytic solution behind the paper's second test (its Figs. 5-6, "2D shock
around a black hole"), which follows Molteni, Toth & Kuznetsov (1999, ApJ 516,
411) and the standing-shock theory of Chakrabarti (1989, ApJ 347, 365). The paper
prints none of these equations, so they are written out here; numbers in
brackets, [A1] ..., are this module's own and are cited in the code.

Model
-----
Steady, inviscid, axisymmetric flow of an ideal gas in the disc plane, "flat"
(constant thickness: no vertical equilibrium), in units r_g = 2GM/c^2 = 1, c = 1.

* adiabatic index ``gamma``, polytropic index  n = 1/(gamma - 1);
* radial inflow speed v > 0 (positive *inward*), adiabatic sound speed
  a^2 = gamma p / Sigma, radial Mach number M = v / a, surface density Sigma,
  pressure p = Sigma a^2 / gamma;
* constant specific angular momentum lambda = r v_phi, so v_phi = lambda / r;
* Paczynski-Wiita potential and the effective potential

  [A1]  phi(r) = -1 / (2 (r - 1)),       Phi(r) = lambda^2 / (2 r^2) + phi(r).

Invariants
----------
[A2]  Bernoulli constant (also continuous across the shock)

      E = v^2/2 + a^2/(gamma - 1) + lambda^2/(2 r^2) + phi(r)
        = a^2 (M^2/2 + n) + Phi(r).

[A3]  Mass flux through a ring, 2 pi r Sigma v = const.  With the polytrope
      p = K Sigma^gamma, Sigma = (a^2 / (gamma K))^n and [A3] becomes
      K^-n a^(2n) v r = const.  Away from shocks K is constant, which gives the
      entropy-accretion invariant

[A4]  Mdot_hat = a^(2n) v r = M a^(2n+1) r.

Wind equation and sonic points
------------------------------
Differentiating [A2] and [A4] (d ln a = -(d ln v + d ln r) / (2n)):

[A5]  dv/dr = N / D,   N = a^2/r - dPhi/dr,   D = (v^2 - a^2) / v,

      dPhi/dr = -lambda^2/r^3 + 1/(2 (r - 1)^2).

A regular solution crossing M = 1 must have N = D = 0 there: at a sonic
(critical) point r_c

[A6]  M = 1,   a_c^2 = r_c dPhi/dr(r_c)   (needs dPhi/dr > 0),

and inserting [A6] into [A2] gives the energy of the sonic point placed at r_c

[A7]  E_c(r) = (n + 1/2) r dPhi/dr + Phi(r).

The sonic points of a flow of energy E are the roots of E_c(r) = E; each one
fixes its own invariant Mdot_hat_c = a_c^(2n+1) r_c [A4].  Multiplying [A7] by
2 r^2 (r-1)^2 turns it into a quartic, and the sign of

[A8]  dE_c/dr = (n + 1/2) r [ (1 + q) (dPhi/dr)/r + d^2Phi/dr^2 ],
      q = 2/(2n + 1),

classifies them.  At fixed Mdot_hat, write E(r, M) = (Mdot_hat/(M r))^q
(M^2/2 + n) + Phi(r) (from [A2], [A4]); the solution curves are its level sets
and sonic points are its stationary points.  d^2E/dM^2 > 0 at M = 1, and
d^2E/dr^2 at M = 1 is [A8] / ((n + 1/2) r), so dE_c/dr < 0 is a saddle
("X-type": the transonic solutions cross there) and dE_c/dr > 0 a centre
("O-type": closed loops, no physical crossing).  For gamma = 4/3,
lambda = 1.9, E = 0.003 there are three: X at 2.2198, O at 5.3974, X at 410.32.

Branches
--------
A branch is the level set E(r, M) = E through one X-type point, i.e. [A2] with
Mdot_hat = Mdot_hat_c.  At each r the equation for M,

[A9]  q (ln(Mdot_hat/r) - ln M) + ln(M^2/2 + n) - ln(E - Phi(r)) = 0,

has its left side minimal at M = 1 (that is [A6] again), so it has exactly one
subsonic and one supersonic root where the minimum is <= 0 and none elsewhere
(the branch does not reach that r).  Both are found with ``scipy.optimize.brentq``
on the bracket (0, 1] or [1, infinity) in ln M.  The *accretion* side of a branch
is subsonic outside its sonic point and supersonic inside: "outer" is the flow
that falls in from large r through the outer X point, "inner" the flow that
passes the inner X point on its way into the hole.

Standing shock (Rankine-Hugoniot, flat flow)
--------------------------------------------
Across a shock at radius r_s the mass flux Sigma v r, the momentum flux
p + Sigma v^2 = Sigma a^2 (M^2 + 1/gamma), and E [A2] are continuous.  The radius
is the same on both sides, so this is a normal shock in M, and with
"-" = pre-shock, "+" = post-shock:

[A10] M_+^2 = (M_-^2 + 2n) / (2 gamma n M_-^2 - 1),

[A11] a_+^2 / a_-^2 = (M_-^2 + 2n) / (M_+^2 + 2n)       (E continuous).

Equivalently the shock invariant  M^2 (M^2 + 2n) / (M^2 + 1/gamma)^2  takes the
same value on both sides.  Mass flux continuity with Sigma = (a^2/(gamma K))^n
gives the entropy jump as a ratio of the invariants [A4]:

[A12] Mdot_hat_+ / Mdot_hat_- = (K_+ / K_-)^n = (M_+ / M_-) (a_+ / a_-)^(2n + 1),

a function of M_- only, increasing from 1 at M_- = 1 (the second law needs
Mdot_hat_+ > Mdot_hat_-).  The pre-shock flow is the supersonic part of the outer
branch and the post-shock flow the subsonic part of the inner branch, so
[A12] with Mdot_hat_+ / Mdot_hat_- = Mdot_hat_inner / Mdot_hat_outer fixes one
pre-shock Mach number M_-* for every shock the parameters allow, and the shock
radii are the radii between the two X points where the supersonic outer branch
reaches M_-*:

[A13] ln r + (n + 1/2) ln[(E - Phi(r)) / (M_-*^2/2 + n)] + ln M_-* = ln Mdot_hat_outer.

[A13] generally has two roots: the outer one is the stable shock (the one a
simulation settles on), the inner one is unstable.  For gamma = 4/3, lambda = 1.9,
E = 0.003: M_-* = 5.0837, M_+ = 0.39341, r_s = 14.6804 (outer) and 2.7673 (inner).
No shock exists (``NoShockError``) when there are fewer than two X points, when
Mdot_hat_inner <= Mdot_hat_outer, when [A13] has no root between the X points,
or when the subsonic inner branch does not reach from the inner X point out to
the shock.

Density normalisation
---------------------
Sigma is scale free.  On each branch Sigma = C a^(2n) (C = (gamma K)^-n); the
outer branch has C_outer such that Sigma = ``sigma_ref`` at ``r_ref`` on its
accretion side (default: Sigma = 1 at the outer sonic point), and the post-shock
(inner) branch has C_inner = C_outer Mdot_hat_outer / Mdot_hat_inner, so the
mass flux [A3] is the same on both.  ``mass_flux`` returns the accretion rate
through a full ring, 2 pi r Sigma v (positive inward), constant along the
physical solution.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

__all__ = [
    "AccretionSolution",
    "FlowProfile",
    "NoShockError",
    "SonicPoint",
    "critical_energy",
    "effective_potential",
    "find_sonic_points",
    "potential",
    "shock_entropy_ratio",
    "shock_mach_jump",
    "shock_pre_mach",
    "solve",
]

Branch = Literal["outer", "inner"]
Side = Literal["accretion", "subsonic", "supersonic"]

_BRANCHES = ("outer", "inner")
_SIDES = ("accretion", "subsonic", "supersonic")
_RTOL = 4.0 * np.finfo(float).eps  # tightest rtol brentq accepts
# tolerance on the minimum of [A9] below which M = 1 is taken (rounding at a sonic point)
_SONIC_TOL = 1e-12


def _brentq(f, a, b, **options) -> float:
    """``scipy.optimize.brentq``, imported on the first root find so that importing the
    problem (and ``gsph list``) does not load scipy."""
    from scipy.optimize import brentq as root  # noqa: PLC0415

    return root(f, a, b, **options)


class NoShockError(ValueError):
    """The parameters (E, lambda, gamma) admit no standing shock.

    Attributes ``energy``, ``angular_momentum``, ``gamma`` and ``reason`` (one
    sentence) say which parameters and why.
    """

    def __init__(self, energy: float, angular_momentum: float, gamma: float, reason: str):
        self.energy = energy
        self.angular_momentum = angular_momentum
        self.gamma = gamma
        self.reason = reason
        super().__init__(
            f"no standing shock for energy={energy!r}, angular_momentum={angular_momentum!r}, "
            f"gamma={gamma!r}: {reason}"
        )


# --------------------------------------------------------------------------- potentials


def potential(r):
    """Paczynski-Wiita potential phi(r) = -1/(2(r - 1)) [A1] (r_g = 1)."""
    r = np.asarray(r, dtype=float)
    return -0.5 / (r - 1.0)


def effective_potential(r, angular_momentum: float):
    """Phi(r) = lambda^2/(2 r^2) + phi(r) [A1]."""
    r = np.asarray(r, dtype=float)
    return 0.5 * angular_momentum**2 / r**2 - 0.5 / (r - 1.0)


def _dphi_eff(r, lam):
    """dPhi/dr = -lambda^2/r^3 + 1/(2(r-1)^2) [A5]."""
    return -(lam**2) / r**3 + 0.5 / (r - 1.0) ** 2


def _d2phi_eff(r, lam):
    """d^2Phi/dr^2 = 3 lambda^2/r^4 - 1/(r-1)^3."""
    return 3.0 * lam**2 / r**4 - 1.0 / (r - 1.0) ** 3


def critical_energy(r, angular_momentum: float, gamma: float):
    """E_c(r) = (n + 1/2) r dPhi/dr + Phi(r) [A7]: the Bernoulli constant of a flow
    whose sonic point sits at r (meaningful where dPhi/dr > 0)."""
    r = np.asarray(r, dtype=float)
    n = _polytropic_index(gamma)
    return (n + 0.5) * r * _dphi_eff(r, angular_momentum) + effective_potential(r, angular_momentum)


def _dcritical_energy(r, lam, n):
    """dE_c/dr [A8]."""
    q = 2.0 / (2.0 * n + 1.0)
    return (n + 0.5) * r * ((1.0 + q) * _dphi_eff(r, lam) / r + _d2phi_eff(r, lam))


def _polytropic_index(gamma: float) -> float:
    return 1.0 / (gamma - 1.0)


def _check_parameters(energy, angular_momentum, gamma):
    for name, value in (("energy", energy), ("angular_momentum", angular_momentum), ("gamma", gamma)):
        if not (isinstance(value, (int, float, np.floating, np.integer)) and math.isfinite(value)):
            raise ValueError(f"{name} must be a finite number, got {value!r}")
    if not 1.0 < gamma < 3.0:
        raise ValueError(f"gamma must lie in (1, 3) (n = 1/(gamma-1) > 1/2), got {gamma!r}")
    if angular_momentum < 0.0:
        raise ValueError(f"angular_momentum must be >= 0, got {angular_momentum!r}")


# --------------------------------------------------------------------------- sonic points


@dataclass(frozen=True)
class SonicPoint:
    """A sonic (critical) point: radius, type, and the invariants it fixes.

    ``kind`` is "X" (saddle, dE_c/dr < 0: transonic solutions pass) or "O"
    (centre, dE_c/dr > 0).  ``sound_speed`` is a_c = (r dPhi/dr)^(1/2) [A6] and
    ``mdot_hat`` = a_c^(2n+1) r_c [A4].
    """

    radius: float
    kind: Literal["X", "O"]
    sound_speed: float
    mdot_hat: float

    @property
    def is_saddle(self) -> bool:
        return self.kind == "X"


def _real_roots_above_one(coefficients) -> list[float]:
    """Real roots r > 1 of a polynomial (highest power first)."""
    roots = np.roots(coefficients)
    out = []
    for z in roots:
        if abs(z.imag) <= 1e-7 * max(1.0, abs(z.real)) and z.real > 1.0:
            out.append(float(z.real))
    return out


def _far_radius(energy, lam, gamma):
    """A radius beyond every sonic point: E_c(r) ~ (n - 1/2)/(2 r) at large r."""
    n = _polytropic_index(gamma)
    r = max(100.0, 10.0 * lam**2)
    if energy > 0.0:
        r = max(r, 4.0 * (n - 0.5) / (2.0 * energy))
        # E_c decreases to 0 at large r; push out until E_c < E there
        while critical_energy(r, lam, gamma) >= energy and r < 1e15:
            r *= 2.0
    else:
        r = max(r, 1e6)
    return r


def find_sonic_points(energy: float, angular_momentum: float, gamma: float) -> tuple[SonicPoint, ...]:
    """All sonic points of the flow (E, lambda, gamma), sorted by radius.

    Roots of E_c(r) = E [A7] with a_c^2 = r dPhi/dr > 0 [A6].  The search grid is
    a log scan in (r - 1) augmented with every extremum of E_c (real roots of the
    quartic 2 r^4 (r-1)^3 d^2E/dr^2 [A8]) and every edge of the region
    dPhi/dr > 0 (real roots of the cubic r^3 - 2 lambda^2 (r-1)^2), so E_c is
    monotone between neighbouring grid nodes and no pair of roots can hide in
    one interval; each sign change is refined with ``brentq``.  (A root where E_c
    only touches E, two sonic points merging, is not reported.)
    """
    _check_parameters(energy, angular_momentum, gamma)
    lam = float(angular_momentum)
    n = _polytropic_index(gamma)
    q = 2.0 / (2.0 * n + 1.0)
    c = 1.0 + q
    r_far = _far_radius(energy, lam, gamma)

    # extrema of E_c: 2 lambda^2 (3 - c) (r-1)^3 + c r^3 (r-1) - 2 r^4 = 0
    cubic_rm1 = np.array([1.0, -3.0, 3.0, -1.0])  # (r-1)^3
    quartic = np.zeros(5)
    quartic[1:] += 2.0 * lam**2 * (3.0 - c) * cubic_rm1
    quartic += c * np.array([1.0, -1.0, 0.0, 0.0, 0.0])  # c r^3 (r - 1)
    quartic[0] -= 2.0
    # edges of dPhi/dr > 0: r^3 - 2 lambda^2 (r-1)^2 = 0
    edges_poly = np.array([1.0, -2.0 * lam**2, 4.0 * lam**2, -2.0 * lam**2])
    special = _real_roots_above_one(quartic) + _real_roots_above_one(edges_poly)

    x = np.geomspace(1e-9, r_far - 1.0, 4001)
    grid = np.unique(np.concatenate([1.0 + x, [s for s in special if s < r_far]]))
    allowed = grid * _dphi_eff(grid, lam) > 0.0
    f = critical_energy(grid, lam, gamma) - energy

    def residual(r):
        return float(critical_energy(r, lam, gamma)) - energy

    radii = []
    for i in range(grid.size - 1):
        if not (allowed[i] and allowed[i + 1]):
            continue
        if f[i] == 0.0:
            radii.append(float(grid[i]))
        elif f[i] * f[i + 1] < 0.0:
            radii.append(_brentq(residual, grid[i], grid[i + 1], xtol=1e-15, rtol=_RTOL))
    if allowed[-1] and f[-1] == 0.0:
        radii.append(float(grid[-1]))

    points = []
    for rc in sorted(set(radii)):
        a2 = rc * _dphi_eff(rc, lam)
        ac = math.sqrt(a2)
        slope = _dcritical_energy(rc, lam, n)
        points.append(
            SonicPoint(
                radius=rc,
                kind="X" if slope < 0.0 else "O",
                sound_speed=ac,
                mdot_hat=ac ** (2.0 * n + 1.0) * rc,
            )
        )
    return tuple(points)


# --------------------------------------------------------------------------- shock relations


def shock_mach_jump(mach_pre, gamma: float):
    """Post-shock Mach number of a flat-flow standing shock [A10]:
    M_+^2 = (M_-^2 + 2n) / (2 gamma n M_-^2 - 1), n = 1/(gamma - 1)."""
    n = _polytropic_index(gamma)
    x = np.asarray(mach_pre, dtype=float) ** 2
    return np.sqrt((x + 2.0 * n) / (2.0 * gamma * n * x - 1.0))


def shock_entropy_ratio(mach_pre, gamma: float):
    """Mdot_hat_post / Mdot_hat_pre = (M_+/M_-) (a_+/a_-)^(2n+1) [A11, A12]:
    the entropy jump (K_+/K_-)^n of a shock with pre-shock Mach number M_-."""
    n = _polytropic_index(gamma)
    m1 = np.asarray(mach_pre, dtype=float)
    m2 = shock_mach_jump(m1, gamma)
    a_ratio_sq = (m1**2 + 2.0 * n) / (m2**2 + 2.0 * n)
    return (m2 / m1) * a_ratio_sq ** (n + 0.5)


def shock_pre_mach(entropy_ratio: float, gamma: float) -> float:
    """Inverse of :func:`shock_entropy_ratio`: the pre-shock Mach number M_- > 1
    whose shock raises Mdot_hat by ``entropy_ratio`` (> 1)."""
    if not entropy_ratio > 1.0:
        raise ValueError(f"entropy_ratio must exceed 1 (a shock raises entropy), got {entropy_ratio!r}")
    target = math.log(entropy_ratio)

    def f(m):
        return math.log(float(shock_entropy_ratio(m, gamma))) - target

    hi = 2.0
    while f(hi) < 0.0:
        hi *= 2.0
        if hi > 1e12:
            raise ValueError(f"entropy_ratio={entropy_ratio!r} needs M_pre > 1e12")
    return _brentq(f, 1.0, hi, xtol=1e-15, rtol=_RTOL)


# --------------------------------------------------------------------------- branches


def _mach_scalar(r: float, mdot: float, energy: float, lam: float, n: float, supersonic: bool) -> float:
    """Root of [A9] in M at radius r on the chosen side of M = 1 (NaN if none)."""
    if not r > 1.0:
        return math.nan
    head = energy - (0.5 * lam * lam / (r * r) - 0.5 / (r - 1.0))
    if not head > 0.0:
        return math.nan
    q = 2.0 / (2.0 * n + 1.0)
    const = q * math.log(mdot / r) - math.log(head)

    def f(y):  # y = ln M; f is convex-like with its minimum at y = 0
        return const - q * y + math.log(0.5 * math.exp(2.0 * y) + n)

    f0 = f(0.0)
    if f0 > _SONIC_TOL:
        return math.nan
    if f0 >= 0.0:
        return 1.0
    step = -1.0 if not supersonic else 1.0
    y = step
    while f(y) < 0.0:
        y *= 2.0
        if abs(y) > 1e4:
            return math.nan
    lo, hi = (y, 0.0) if not supersonic else (0.0, y)
    return math.exp(_brentq(f, lo, hi, xtol=1e-15, rtol=_RTOL))


def _scalar_out(values: np.ndarray, like):
    return values[()] if np.ndim(like) == 0 else values


@dataclass(frozen=True)
class FlowProfile:
    """The physical (shocked) solution sampled at ``r``: arrays of equal shape.

    ``branch`` is "outer" (pre-shock) or "inner" (post-shock) per point; velocities
    are radial inflow speed (positive inward) and v_phi = lambda/r.
    """

    r: np.ndarray
    mach: np.ndarray
    sound_speed: np.ndarray
    radial_velocity: np.ndarray
    v_phi: np.ndarray
    density: np.ndarray
    pressure: np.ndarray
    mass_flux: np.ndarray
    branch: np.ndarray


@dataclass(frozen=True)
class AccretionSolution:
    """Analytic flat-flow accretion solution with its standing shock.

    Build it with :func:`solve`.  Radii are in r_g = 2GM/c^2, speeds in c.
    Functions of r accept scalars or arrays and return NaN where the requested
    branch does not exist (r <= 1, or a branch that closes before reaching r).

    ``branch`` is "outer" (through the outer X point: the pre-shock inflow) or
    "inner" (through the inner X point: the post-shock flow).  ``side`` is
    "accretion" (subsonic outside that branch's sonic point, supersonic inside:
    the transonic infall), "subsonic" or "supersonic".
    """

    energy: float
    angular_momentum: float
    gamma: float
    sonic_points: tuple[SonicPoint, ...]
    outer_sonic: float
    inner_sonic: float
    mdot_hat_outer: float
    mdot_hat_inner: float
    shock_radius: float
    inner_shock_radius: float
    mach_pre_shock: float
    mach_post_shock: float
    r_ref: float
    sigma_ref: float
    sigma_coefficient_outer: float
    sigma_coefficient_inner: float

    # ---------------------------------------------------------------- basics
    @property
    def polytropic_index(self) -> float:
        """n = 1/(gamma - 1)."""
        return _polytropic_index(self.gamma)

    @property
    def has_shock(self) -> bool:
        return math.isfinite(self.shock_radius)

    @property
    def mass_accretion_rate(self) -> float:
        """2 pi r Sigma v (positive inward), the same on both branches [A3]."""
        return 2.0 * math.pi * self.sigma_coefficient_outer * self.mdot_hat_outer

    def _branch(self, branch: str) -> tuple[float, float]:
        if branch not in _BRANCHES:
            raise ValueError(f"branch must be one of {_BRANCHES}, got {branch!r}")
        if branch == "outer":
            return self.mdot_hat_outer, self.outer_sonic
        return self.mdot_hat_inner, self.inner_sonic

    # ---------------------------------------------------------------- branch functions
    def mach(self, r, branch: Branch = "outer", side: Side = "accretion"):
        """Radial Mach number M(r) on a branch: root of [A9] with E and that
        branch's Mdot_hat, on the side of M = 1 given by ``side``."""
        mdot, r_c = self._branch(branch)
        if side not in _SIDES:
            raise ValueError(f"side must be one of {_SIDES}, got {side!r}")
        rr = np.asarray(r, dtype=float)
        flat = rr.ravel()
        out = np.empty(flat.size)
        n = self.polytropic_index
        for i, ri in enumerate(flat):
            supersonic = side == "supersonic" or (side == "accretion" and ri < r_c)
            out[i] = _mach_scalar(float(ri), mdot, self.energy, self.angular_momentum, n, supersonic)
        return _scalar_out(out.reshape(rr.shape), r)

    def sound_speed(self, r, branch: Branch = "outer", side: Side = "accretion"):
        """a(r) = (Mdot_hat / (M r))^(1/(2n+1)) [A4]."""
        m = np.asarray(self.mach(r, branch, side), dtype=float)
        mdot, _ = self._branch(branch)
        rr = np.asarray(r, dtype=float)
        a = (mdot / (m * rr)) ** (1.0 / (2.0 * self.polytropic_index + 1.0))
        return _scalar_out(np.asarray(a), r)

    def radial_velocity(self, r, branch: Branch = "outer", side: Side = "accretion"):
        """Radial inflow speed v = M a (positive inward)."""
        m = np.asarray(self.mach(r, branch, side), dtype=float)
        mdot, _ = self._branch(branch)
        rr = np.asarray(r, dtype=float)
        a = (mdot / (m * rr)) ** (1.0 / (2.0 * self.polytropic_index + 1.0))
        return _scalar_out(np.asarray(m * a), r)

    def v_phi(self, r):
        """Azimuthal velocity lambda / r."""
        rr = np.asarray(r, dtype=float)
        return _scalar_out(np.asarray(self.angular_momentum / rr), r)

    def density(self, r, branch: Branch = "outer", side: Side = "accretion"):
        """Surface density Sigma = C a^(2n); C_outer puts Sigma = sigma_ref at r_ref
        on the outer branch, C_inner = C_outer Mdot_hat_outer / Mdot_hat_inner keeps
        the mass flux continuous across the shock."""
        a = np.asarray(self.sound_speed(r, branch, side), dtype=float)
        coeff = self.sigma_coefficient_outer if branch == "outer" else self.sigma_coefficient_inner
        return _scalar_out(np.asarray(coeff * a ** (2.0 * self.polytropic_index)), r)

    def pressure(self, r, branch: Branch = "outer", side: Side = "accretion"):
        """p = Sigma a^2 / gamma (a 2D pressure: force per length)."""
        a = np.asarray(self.sound_speed(r, branch, side), dtype=float)
        coeff = self.sigma_coefficient_outer if branch == "outer" else self.sigma_coefficient_inner
        sigma = coeff * a ** (2.0 * self.polytropic_index)
        return _scalar_out(np.asarray(sigma * a * a / self.gamma), r)

    def mass_flux(self, r, branch: Branch | None = None, side: Side = "accretion"):
        """Accretion rate through the ring of radius r, 2 pi r Sigma v (positive
        inward).  ``branch=None`` evaluates the physical solution of :meth:`profile`."""
        if branch is None:
            flux = self.profile(r).mass_flux.reshape(np.shape(r))
            return _scalar_out(flux, r)
        sigma = np.asarray(self.density(r, branch, side), dtype=float)
        v = np.asarray(self.radial_velocity(r, branch, side), dtype=float)
        return _scalar_out(np.asarray(2.0 * np.pi * np.asarray(r, dtype=float) * sigma * v), r)

    # ---------------------------------------------------------------- physical solution
    def profile(self, r) -> FlowProfile:
        """The physical solution: the outer branch (accretion side) for
        r >= shock_radius, the inner branch (subsonic down to the inner sonic
        point, supersonic inside it) for r < shock_radius.  Without a shock
        (``solve(..., require_shock=False)``) the outer branch everywhere."""
        rr = np.atleast_1d(np.asarray(r, dtype=float))
        post = rr < self.shock_radius if self.has_shock else np.zeros(rr.shape, dtype=bool)
        mach = np.full(rr.shape, np.nan)
        a = np.full(rr.shape, np.nan)
        sigma = np.full(rr.shape, np.nan)
        for branch, mask in (("outer", ~post), ("inner", post)):
            if mask.any():
                mach[mask] = self.mach(rr[mask], branch)
                a[mask] = self.sound_speed(rr[mask], branch)
                sigma[mask] = self.density(rr[mask], branch)
        v = mach * a
        return FlowProfile(
            r=rr,
            mach=mach,
            sound_speed=a,
            radial_velocity=v,
            v_phi=self.angular_momentum / rr,
            density=sigma,
            pressure=sigma * a * a / self.gamma,
            mass_flux=2.0 * np.pi * rr * sigma * v,
            branch=np.where(post, "inner", "outer"),
        )


# --------------------------------------------------------------------------- solve


def _shock_radii(energy, lam, gamma, r_in, r_out, mdot_out, mach_pre):
    """Roots of [A13] in (r_in, r_out), sorted outward."""
    n = _polytropic_index(gamma)
    const = math.log(mach_pre) - (n + 0.5) * math.log(0.5 * mach_pre**2 + n) - math.log(mdot_out)

    def f(r):
        head = energy - float(effective_potential(r, lam))
        if head <= 0.0:
            return -math.inf
        return math.log(r) + (n + 0.5) * math.log(head) + const

    grid = np.geomspace(r_in, r_out, 2001)[1:-1]
    vals = np.array([f(r) for r in grid])
    roots = []
    for i in range(grid.size - 1):
        if np.isfinite(vals[i]) and np.isfinite(vals[i + 1]) and vals[i] * vals[i + 1] < 0.0:
            roots.append(_brentq(f, grid[i], grid[i + 1], xtol=1e-14, rtol=_RTOL))
    return sorted(roots)


def _inner_branch_reaches(r_in, r_s, mdot_in, energy, lam, n) -> bool:
    """Whether the subsonic inner branch exists on all of (r_in, r_s]."""
    for r in np.geomspace(r_in, r_s, 200)[1:]:
        if math.isnan(_mach_scalar(float(r), mdot_in, energy, lam, n, supersonic=False)):
            return False
    return True


def solve(
    energy: float = 0.003,
    angular_momentum: float = 1.9,
    gamma: float = 4.0 / 3.0,
    *,
    r_ref: float | None = None,
    sigma_ref: float = 1.0,
    require_shock: bool = True,
) -> AccretionSolution:
    """Sonic points, branches and standing shock of the flat flow (E, lambda, gamma).

    Parameters
    ----------
    energy, angular_momentum, gamma
        Bernoulli constant E [A2], specific angular momentum lambda, adiabatic index.
    r_ref, sigma_ref
        Density normalisation: Sigma = sigma_ref at r_ref on the outer branch
        (accretion side).  Default r_ref: the outer sonic point.
    require_shock
        If True (default) raise :class:`NoShockError` when no standing shock
        exists; if False return a solution with ``shock_radius = nan`` (still
        needs at least one X-type sonic point).

    Raises
    ------
    NoShockError
        No shock (or, whatever ``require_shock``, no X-type sonic point at all),
        with the reason in the message.
    """
    _check_parameters(energy, angular_momentum, gamma)
    energy = float(energy)
    lam = float(angular_momentum)
    gamma = float(gamma)
    n = _polytropic_index(gamma)

    points = find_sonic_points(energy, lam, gamma)
    saddles = [p for p in points if p.kind == "X"]
    listing = ", ".join(f"{p.kind} at r={p.radius:.6g}" for p in points) or "none"
    if not saddles:
        raise NoShockError(energy, lam, gamma, f"no X-type sonic point (sonic points: {listing})")
    outer, inner = saddles[-1], saddles[0]

    reason = None
    r_shock = r_shock_inner = m_pre = m_post = math.nan
    if len(saddles) < 2:
        reason = f"only one X-type sonic point, so no second branch to shock onto (sonic points: {listing})"
    elif not inner.mdot_hat > outer.mdot_hat:
        reason = (
            f"Mdot_hat_inner={inner.mdot_hat:.6g} <= Mdot_hat_outer={outer.mdot_hat:.6g}; "
            "a shock must raise the entropy invariant (Mdot_hat_post > Mdot_hat_pre)"
        )
    else:
        ratio = inner.mdot_hat / outer.mdot_hat
        m_pre = shock_pre_mach(ratio, gamma)
        m_post = float(shock_mach_jump(m_pre, gamma))
        roots = _shock_radii(energy, lam, gamma, inner.radius, outer.radius, outer.mdot_hat, m_pre)
        roots = [r for r in roots if _inner_branch_reaches(inner.radius, r, inner.mdot_hat, energy, lam, n)]
        if not roots:
            reason = (
                f"the entropy jump Mdot_hat_inner/Mdot_hat_outer={ratio:.6g} needs M_pre={m_pre:.6g}, "
                f"reached nowhere on the supersonic outer branch between r={inner.radius:.6g} and "
                f"r={outer.radius:.6g} where the subsonic inner branch exists"
            )
            m_pre = m_post = math.nan
        else:
            r_shock = roots[-1]
            r_shock_inner = roots[0] if len(roots) > 1 else math.nan
    if reason is not None and require_shock:
        raise NoShockError(energy, lam, gamma, reason)

    # density normalisation (Sigma = C a^(2n))
    r_norm = outer.radius if r_ref is None else float(r_ref)
    side_supersonic = r_norm < outer.radius
    m_ref = _mach_scalar(r_norm, outer.mdot_hat, energy, lam, n, side_supersonic)
    if not math.isfinite(m_ref):
        raise ValueError(f"r_ref={r_ref!r} is not on the outer branch of this solution")
    a_ref = (outer.mdot_hat / (m_ref * r_norm)) ** (1.0 / (2.0 * n + 1.0))
    if not (sigma_ref > 0.0 and math.isfinite(sigma_ref)):
        raise ValueError(f"sigma_ref must be a positive number, got {sigma_ref!r}")
    c_outer = sigma_ref / a_ref ** (2.0 * n)
    c_inner = c_outer * outer.mdot_hat / inner.mdot_hat

    return AccretionSolution(
        energy=energy,
        angular_momentum=lam,
        gamma=gamma,
        sonic_points=points,
        outer_sonic=outer.radius,
        inner_sonic=inner.radius,
        mdot_hat_outer=outer.mdot_hat,
        mdot_hat_inner=inner.mdot_hat,
        shock_radius=r_shock,
        inner_shock_radius=r_shock_inner,
        mach_pre_shock=m_pre,
        mach_post_shock=m_post,
        r_ref=r_norm,
        sigma_ref=float(sigma_ref),
        sigma_coefficient_outer=c_outer,
        sigma_coefficient_inner=c_inner,
    )
