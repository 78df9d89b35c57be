"""What every particle method shares: h from density, neighbours, density summation (15),
the equation of state (4) and (7), and the pair separation with periodic images.

Loops that call the kernel use the placeholders ``W``/``DW`` (bound per combination by
:func:`framework.codegen.bind`); the others are plain cached numba functions. A refresh
is two parallel launches with continuity density (h + EOS, then the neighbour search)
and three with summation (h, search, density + EOS); none allocates per-particle arrays
(the search keeps its buffers).
"""

from __future__ import annotations

import math
from typing import ClassVar, Literal

import numba
import numpy as np
from pydantic import Field

from framework import codegen
from framework.codegen import DW, W
from framework.components import Method, Params
from framework.neighbours import NeighbourSearch

#: det(E_i) below this (E_i = I for a full, regular neighbourhood): E_i is treated as singular
DET_MIN = 1e-2


class SPHParams(Params):
    eta: float | None = Field(None, gt=0, description="h = eta (m / rho)^(1/d); default: the kernel's "
                              "recommended eta for the dimension")
    density: Literal["summation", "continuity"] = Field(
        "continuity", description="density by summation (15) or by the continuity equation")
    reorder_every: int = Field(
        0, ge=0, description="every this many steps, store the particles in neighbour-search cell "
        "order for memory locality (0: never); ids and outputs are unchanged, sums change at round-off")


@numba.njit(cache=True, inline="always")
def separation(x, i, j, box):
    """Components of r_j - r_i (minimum image on axes with box[k] > 0), padded to 3."""
    d = x.shape[1]
    out0 = x[j, 0] - x[i, 0]
    if box[0] > 0:
        out0 -= box[0] * np.rint(out0 / box[0])
    out1 = 0.0
    out2 = 0.0
    if d > 1:
        out1 = x[j, 1] - x[i, 1]
        if box[1] > 0:
            out1 -= box[1] * np.rint(out1 / box[1])
    if d > 2:
        out2 = x[j, 2] - x[i, 2]
        if box[2] > 0:
            out2 -= box[2] * np.rint(out2 / box[2])
    return out0, out1, out2


def density_summation(x, m, h, fixed, offsets, indices, box, rho, v, total_energy, gamma, e, p, c):
    """(15): rho_i = sum_k m_k W(|r_i - r_k|, (h_i + h_k)/2), self term included; then the
    equation of state of i (see :func:`equation_of_state`), fused to save a launch."""
    for i in numba.prange(x.shape[0]):
        if fixed[i]:
            continue
        s = m[i] * W(0.0, h[i])
        for jj in range(offsets[i], offsets[i + 1]):
            j = indices[jj]
            d0, d1, d2 = separation(x, i, j, box)
            s += m[j] * W(math.sqrt(d0 * d0 + d1 * d1 + d2 * d2), 0.5 * (h[i] + h[j]))
        rho[i] = s
        eos_one(v, total_energy, rho, gamma, i, e, p, c)


@numba.njit(cache=True, inline="always")
def eos_one(v, total_energy, rho, gamma, i, e, p, c):
    """(7) and (4) for particle i."""
    v2 = 0.0
    for k in range(v.shape[1]):
        v2 += v[i, k] * v[i, k]
    e[i] = total_energy[i] - 0.5 * v2
    p[i] = (gamma - 1.0) * rho[i] * e[i]
    c[i] = math.sqrt(gamma * p[i] / rho[i]) if p[i] > 0 and rho[i] > 0 else 0.0


@numba.njit(cache=True, parallel=True)
def smoothing_length(m, rho, eta, dimension, fixed, h):
    """h = eta (m / rho)^(1/d) for the free particles (boundary ones keep theirs)."""
    for i in numba.prange(m.shape[0]):
        if not fixed[i]:
            h[i] = eta * _root(m[i] / rho[i], dimension)


@numba.njit(cache=True, parallel=True)
def smoothing_length_and_eos(v, total_energy, m, rho, eta, dimension, gamma, fixed, h, e, p, c):
    """:func:`smoothing_length` and :func:`equation_of_state` in one launch (continuity density)."""
    for i in numba.prange(m.shape[0]):
        if not fixed[i]:
            h[i] = eta * _root(m[i] / rho[i], dimension)
            eos_one(v, total_energy, rho, gamma, i, e, p, c)


@numba.njit(cache=True, inline="always")
def _root(ratio, dimension):
    if dimension == 1:
        return ratio
    if dimension == 2:
        return math.sqrt(ratio)
    return ratio ** (1.0 / dimension)


#: the pair-force gradient when a method sets none, per dimension (docs/discretisation.md): the
#: kernel's in 1D, where the quintic spline's lattice gradient moment is exact at its eta, and the
#: linearly exact one in 2D and 3D, where flows compress the particle spacing along one axis only
DEFAULT_GRADIENT = {1: "kernel", 2: "linear-exact", 3: "linear-exact"}


class GradientParams(Params):
    """The pair-force gradient of the methods that offer the linearly exact one."""

    gradient: Literal["kernel", "linear-exact"] | None = Field(
        None, description="pair-force gradient: the kernel's grad_i W_ik, or its linearly exact "
        "form E_i^-T grad_i W_ik with E_i = sum_k (m_k/rho_k) (r_k - r_i) (x) grad_i W_ik; default: "
        "kernel in 1D, linear-exact in 2D and 3D")


def correction_matrices(x, m, rho, h, offsets, indices, box, corr):
    """corr[i] = E_i^-1, E_i = sum_k (m_k/rho_k) (r_k - r_i) (x) grad_i W_ik, for every particle
    (the fixed ones too: they are neighbours); the identity where det E_i < DET_MIN. A linear
    q = c . r gives sum_k (m_k/rho_k) (q_k - q_i) grad_i W_ik = E_i^T c exactly."""
    n, d = x.shape
    for i in numba.prange(n):
        for a in range(d):
            for b in range(d):
                corr[i, a, b] = 0.0
        for jj in range(offsets[i], offsets[i + 1]):
            k = indices[jj]
            s0, s1, s2 = separation(x, i, k, box)  # r_k - r_i
            r = math.sqrt(s0 * s0 + s1 * s1 + s2 * s2)
            if r == 0.0:
                continue
            f = -m[k] / rho[k] * DW(r, 0.5 * (h[i] + h[k])) / r  # V_k grad_i W_ik = f (r_k - r_i)
            for a in range(d):
                sa = s0 if a == 0 else (s1 if a == 1 else s2)
                corr[i, a, 0] += sa * f * s0
                if d > 1:
                    corr[i, a, 1] += sa * f * s1
                if d > 2:
                    corr[i, a, 2] += sa * f * s2
        invert(corr, i, d)


@numba.njit(cache=True, inline="always")
def invert(mat, i, d):
    """mat[i] <- mat[i]^-1 (d x d, cofactors), or the identity when det < DET_MIN."""
    if d == 1:
        det = mat[i, 0, 0]
        mat[i, 0, 0] = 1.0 / det if det >= DET_MIN else 1.0
        return
    if d == 2:
        a, b, c, e = mat[i, 0, 0], mat[i, 0, 1], mat[i, 1, 0], mat[i, 1, 1]
        det = a * e - b * c
        if det < DET_MIN:
            a, b, c, e, det = 1.0, 0.0, 0.0, 1.0, 1.0
        mat[i, 0, 0], mat[i, 0, 1], mat[i, 1, 0], mat[i, 1, 1] = e / det, -b / det, -c / det, a / det
        return
    a00, a01, a02 = mat[i, 0, 0], mat[i, 0, 1], mat[i, 0, 2]
    a10, a11, a12 = mat[i, 1, 0], mat[i, 1, 1], mat[i, 1, 2]
    a20, a21, a22 = mat[i, 2, 0], mat[i, 2, 1], mat[i, 2, 2]
    c00, c01, c02 = a11 * a22 - a12 * a21, a12 * a20 - a10 * a22, a10 * a21 - a11 * a20
    det = a00 * c00 + a01 * c01 + a02 * c02
    if det < DET_MIN:
        for a in range(3):
            for b in range(3):
                mat[i, a, b] = 1.0 if a == b else 0.0
        return
    mat[i, 0, 0], mat[i, 1, 0], mat[i, 2, 0] = c00 / det, c01 / det, c02 / det
    mat[i, 0, 1] = (a02 * a21 - a01 * a22) / det
    mat[i, 1, 1] = (a00 * a22 - a02 * a20) / det
    mat[i, 2, 1] = (a01 * a20 - a00 * a21) / det
    mat[i, 0, 2] = (a01 * a12 - a02 * a11) / det
    mat[i, 1, 2] = (a02 * a10 - a00 * a12) / det
    mat[i, 2, 2] = (a00 * a11 - a01 * a10) / det


@numba.njit(cache=True, inline="always")
def corrected(corr, i, g0, g1, g2, d):
    """E_i^-T g: the linearly exact form of the kernel gradient g = grad_i W_ik."""
    c0 = corr[i, 0, 0] * g0
    c1 = c2 = 0.0
    if d > 1:
        c0 += corr[i, 1, 0] * g1
        c1 = corr[i, 0, 1] * g0 + corr[i, 1, 1] * g1
    if d > 2:
        c0 += corr[i, 2, 0] * g2
        c1 += corr[i, 2, 1] * g2
        c2 = corr[i, 0, 2] * g0 + corr[i, 1, 2] * g1 + corr[i, 2, 2] * g2
    return c0, c1, c2


@numba.njit(cache=True, inline="always")
def row_dot(a, i, b0, b1, b2):
    """a[i] . b for a vector b padded to 3 components."""
    d = a.shape[1]
    out = a[i, 0] * b0
    if d > 1:
        out += a[i, 1] * b1
    if d > 2:
        out += a[i, 2] * b2
    return out


@numba.njit(cache=True, inline="always")
def store_rates(i, a0, a1, a2, du, drho_i, acc, dU, drho):
    """Write particle i's rates (the acceleration's unused components are ignored)."""
    d = acc.shape[1]
    acc[i, 0] = a0
    if d > 1:
        acc[i, 1] = a1
    if d > 2:
        acc[i, 2] = a2
    dU[i] = du
    drho[i] = drho_i


@numba.njit(cache=True)
def min_or_nan(values):
    """min(values), NaN if any is NaN (as numpy's min): the rate loops' time-step limit."""
    out = np.inf
    for i in range(values.shape[0]):
        if values[i] < out:
            out = values[i]
        elif values[i] != values[i]:
            return np.nan
    return out


@numba.njit(cache=True, parallel=True)
def equation_of_state(v, total_energy, rho, gamma, fixed, e, p, c):
    """(7) e = U - v^2/2 and (4) p = (gamma - 1) rho e; sound speed sqrt(gamma p / rho)."""
    for i in numba.prange(v.shape[0]):
        if not fixed[i]:
            eos_one(v, total_energy, rho, gamma, i, e, p, c)


#: fields a refresh derives from the evolved ones
DERIVED = ("density", "internal_energy", "pressure", "sound_speed")


class SPHMethod(Method):
    """Common life cycle; subclasses list their ``loops`` and implement ``derivatives``."""

    Params = SPHParams
    loops: ClassVar[tuple] = ()

    @property
    def evolved(self):
        base = ("position", "velocity", "total_energy")
        return base[:2] + ("density",) + base[2:] if self.params.density == "continuity" else base

    def bind(self, dimension, kernel, riemann, gamma):
        w, dw = kernel.functions(dimension)
        constants = self.constants()
        bindings = {"W": w, "DW": dw, **constants}
        key = f"{self.name}-{kernel.name}-{dimension}d"
        if riemann is not None:
            bindings["STAR"] = riemann.star_function()
            key = f"{self.name}-{kernel.name}-{riemann.name}-{dimension}d"
        key += "".join(f"-{name.lower()}={value}" for name, value in sorted(constants.items()))
        self.dimension, self.gamma, self.support = dimension, float(gamma), kernel.support
        self.eta = kernel.eta[dimension] if self.params.eta is None else self.params.eta
        self.linear_exact = self.dimension_defaults(dimension, self.params).get("gradient") == "linear-exact"
        self.jit = codegen.bind(key, self.loops + (density_summation,), bindings)
        self.box = np.zeros(3)

    def constants(self) -> dict[str, int | float | bool]:
        """Compile-time constants of the loops (module globals they read), by name."""
        return {}

    def loop_arguments(self, state) -> tuple:
        """The leading arguments of the rate loops from the state and the last neighbour
        search: ``x, v, m, rho, p, c, h, fixed, offsets, indices, box``."""
        f, nb = state.fields, self.neighbours
        return (f["position"], f["velocity"], f["mass"], f["density"], f["pressure"], f["sound_speed"],
                f["smoothing_length"], state.fixed, nb.offsets, nb.indices, self.box)

    def density_rate(self, state) -> np.ndarray:
        """state.rates['density'] with continuity density; a scratch array with summation (15)."""
        drho = state.rates.get("density")
        return drho if drho is not None else self.work("drho", (len(state),))

    def set_box(self, box: np.ndarray) -> None:
        self.box = np.zeros(3)
        self.box[: len(box)] = box
        self.__dict__.pop("search", None)

    def initialise(self, state, resumed=False):
        state.require("pressure", "internal_energy", "total_energy", "smoothing_length", "sound_speed")
        f = state.fields
        if resumed:  # the snapshot holds the refreshed state: rebuild only what is derived
            equation_of_state(f["velocity"], f["total_energy"], f["density"], self.gamma,
                              np.zeros(len(state), np.bool_), f["internal_energy"], f["pressure"],
                              f["sound_speed"])
            self._find_neighbours(state)
            return
        if not np.any(state.total_energy):
            e = state.pressure / ((self.gamma - 1.0) * state.density)
            state.total_energy[:] = e + 0.5 * np.sum(state.velocity**2, axis=1)
        # boundary particles are set here once and then kept
        f["smoothing_length"][:] = self.eta * (f["mass"] / f["density"]) ** (1.0 / self.dimension)
        equation_of_state(f["velocity"], f["total_energy"], f["density"], self.gamma,
                          np.zeros(len(state), np.bool_), f["internal_energy"], f["pressure"],
                          f["sound_speed"])
        self.refresh(state)
        if self.params.density == "summation":  # make h and rho consistent
            for _ in range(10):
                before = state.density.copy()
                self.refresh(state)
                if np.max(np.abs(state.density - before) / before) < 1e-8:
                    break

    def refresh(self, state):
        """h, neighbours, density (summation) and the equation of state; image particles
        (``state.images``) copy each field from their source as soon as it is final."""
        f = state.fields
        state.sync_images(self.evolved)
        if self.params.density == "summation":
            smoothing_length(f["mass"], f["density"], self.eta, self.dimension, state.fixed,
                             f["smoothing_length"])
            state.sync_images(("smoothing_length",))
            self._find_neighbours(state)
            nb = self.neighbours
            self.jit.density_summation(f["position"], f["mass"], f["smoothing_length"], state.fixed,
                                       nb.offsets, nb.indices, self.box, f["density"], f["velocity"],
                                       f["total_energy"], self.gamma, f["internal_energy"], f["pressure"],
                                       f["sound_speed"])
        else:
            smoothing_length_and_eos(f["velocity"], f["total_energy"], f["mass"], f["density"],
                                     self.eta, self.dimension, self.gamma, state.fixed,
                                     f["smoothing_length"], f["internal_energy"], f["pressure"],
                                     f["sound_speed"])
            state.sync_images(("smoothing_length",))
            self._find_neighbours(state)
        state.sync_images(DERIVED)

    def _find_neighbours(self, state):
        search = self.__dict__.get("search")
        if search is None:
            search = self.search = NeighbourSearch(self.support, self.box[: self.dimension])
        self.neighbours = search(state.position, state.smoothing_length)

    @classmethod
    def dimension_defaults(cls, dimension: int, params) -> dict:
        """The parameters whose default depends on the dimension, resolved: the ``gradient``
        of the methods that offer one (:data:`DEFAULT_GRADIENT` when unset)."""
        if not issubclass(cls.Params, GradientParams):
            return {}
        gradient = params.get("gradient") if isinstance(params, dict) else params.gradient
        return {"gradient": DEFAULT_GRADIENT[dimension] if gradient is None else gradient}

    def correction(self, state) -> tuple[np.ndarray, bool]:
        """(corr, linear_exact): the matrices E_i^-1 of :func:`correction_matrices` when the
        method's gradient is linearly exact (else an unused placeholder)."""
        n, d = len(state), self.dimension
        if not self.linear_exact:
            return self.work("corr", (1, d, d)), False
        f, nb = state.fields, self.neighbours
        corr = self.work("corr", (n, d, d))
        self.jit.correction_matrices(f["position"], f["mass"], f["density"], f["smoothing_length"],
                                     nb.offsets, nb.indices, self.box, corr)
        return corr, True

    def work(self, name: str, shape: tuple[int, ...]) -> np.ndarray:
        """A scratch array kept between calls (reallocated when the shape changes)."""
        arrays = self.__dict__.setdefault("_work", {})
        if name not in arrays or arrays[name].shape != shape:
            arrays[name] = np.zeros(shape)
        return arrays[name]

    def release(self) -> None:
        """Free the neighbour search's buffers and the work arrays (the run is over: the
        output is built without them, so they do not add to its peak memory)."""
        for name in ("search", "neighbours", "_work", "_rows"):
            self.__dict__.pop(name, None)

    def locality_order(self, step: int) -> np.ndarray | None:
        """At a step boundary: the permutation storing the particles in cell order (as at
        the last search) when ``reorder_every`` says it is due, else None."""
        every, search = self.params.reorder_every, self.__dict__.get("search")
        if not every or step % every or search is None:
            return None
        order = search.order
        search.forget()  # its per-row counts follow the old storage order
        return order.copy()
