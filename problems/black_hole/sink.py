"""The inner boundary: absorbed fluid becomes a layer of fixed ghosts; before the sink opens, a wall.

Fluid particles inside ``r_absorb`` (below the inner sonic point, where the flow is
supersonic again and nothing propagates back out) are absorbed, then kept for
``sink_layer`` smoothing lengths as fixed *ghosts* that continue inward with their exit
radial speed and angular momentum and their frozen exit state (a zero-gradient supersonic
outflow condition), then deleted. Without them the fluid would end at a vacuum edge, where
the pressure pulls gas into the hole and Method 2's one-sided interface lengths can
collapse. Before ``absorb_from`` r_absorb is a reflecting wall instead (:func:`reflect`).
"""

from __future__ import annotations

import numpy as np

from problems.black_hole.sector import wrap_azimuth


class SinkGhosts:
    """The ghosts of the sink: id, radius, azimuth, inward speed, angular momentum and the
    radius of removal of each (``table``)."""

    def __init__(self, r_absorb: float, sink_layer: float, sector: float):
        self.r_absorb, self.sink_layer, self.sector = r_absorb, sink_layer, sector
        self.table = {k: np.zeros(0, np.int64 if k == "id" else float)
                      for k in ("id", "r", "theta", "v_in", "lam", "r_end")}

    @property
    def ids(self) -> np.ndarray:
        return self.table["id"]

    def add(self, state, absorbed, r) -> None:
        """Absorbed particles become fixed ghosts: their state is frozen at the exit, so the
        fluid near the sink sees a continued supersonic outflow instead of a vacuum edge."""
        f = state.fields
        x, v = f["position"][absorbed], f["velocity"][absorbed]
        rr = r[absorbed]
        h = f["smoothing_length"][absorbed] if "smoothing_length" in f else np.zeros(rr.size)
        lam = x[:, 0] * v[:, 1] - x[:, 1] * v[:, 0]
        v_in = np.maximum(-np.sum(x * v, axis=1) / rr, 1e-3)
        floor = 1.0 + 0.1 * (self.r_absorb - 1.0)
        new = {"id": state.ids[absorbed], "r": rr, "theta": np.arctan2(x[:, 1], x[:, 0]), "v_in": v_in,
               "lam": lam, "r_end": np.maximum(self.r_absorb - self.sink_layer * h, floor)}
        new["theta"] = wrap_azimuth(new["theta"], self.sector)
        self.table = {k: np.concatenate([self.table[k], new[k]]) for k in self.table}
        state.fixed[absorbed] = True

    def move(self, state, dt: float) -> None:
        """Ghosts fall at their exit radial speed and keep their angular momentum; those
        past their layer are deleted."""
        g, f = self.table, state.fields
        g["r"] = g["r"] - g["v_in"] * dt
        g["theta"] = wrap_azimuth(g["theta"] + g["lam"] / np.maximum(g["r"], 1.0) ** 2 * dt, self.sector)
        done = g["r"] < g["r_end"]
        if done.any():
            state.keep(~np.isin(state.ids, g["id"][done]))
            self.table = g = {k: v[~done] for k, v in g.items()}
        # storage is id-sorted: ids only grow (append) and keep() preserves order, and the
        # scheduler does not reorder storage for problems that add or remove particles
        where = np.searchsorted(state.ids, g["id"])
        cos, sin = np.cos(g["theta"]), np.sin(g["theta"])
        v_phi = g["lam"] / g["r"]
        f["position"][where] = np.column_stack([g["r"] * cos, g["r"] * sin])
        v = np.column_stack([-g["v_in"] * cos - v_phi * sin, -g["v_in"] * sin + v_phi * cos])
        f["velocity"][where] = v
        if "total_energy" in f:
            f["total_energy"][where] = f["internal_energy"][where] + 0.5 * np.sum(v * v, axis=1)


def reflect(state, inside, r, r_absorb: float) -> None:
    """Mirror the particles inside r_absorb about the wall and reverse their radial velocity."""
    f = state.fields
    x, v = f["position"][inside], f["velocity"][inside]
    rr = r[inside, None]
    n_hat = x / rr
    v_r = np.sum(v * n_hat, axis=1, keepdims=True)
    f["position"][inside] = n_hat * np.minimum(2.0 * r_absorb - rr, 1.5 * r_absorb)
    f["velocity"][inside] = v - 2.0 * np.minimum(v_r, 0.0) * n_hat
