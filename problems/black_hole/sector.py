r"""One sector of the disc: azimuth wrapping at its seam and its rotational-periodic images.

With ``sectors`` = n > 1 only 0 <= theta < 2 pi / n is simulated; fluid leaving it through
one edge re-enters through the other, rotated, and every particle within ``IMAGE_REACH``
smoothing lengths of the sector after a rotation by a multiple of 2 pi / n has a fixed
image there (``ParticleSet.images``, refreshed by the method at every stage). For a
rotation-invariant method this is the full disc to round-off, without the azimuthal modes
that are not multiples of n.
"""

from __future__ import annotations

import math

import numpy as np

from framework.particles import Images, ParticleSet, rotated

#: a particle has rotated images where they lie within this many of its smoothing lengths of
#: the sector: two kernel supports (2 h each) and a margin, so that the images next to the
#: sector have full neighbourhoods of their own (their gradients are exact)
IMAGE_REACH = 5.0
#: a sector is -SEAM <= theta < 2 pi / sectors - SEAM: round-off never moves a particle on
#: an edge back and forth between the two edges
SEAM = 1e-9


def wrap_azimuth(theta, period):
    """theta into [-SEAM, period - SEAM)."""
    return np.mod(theta + SEAM, period) - SEAM


def sector_azimuth(x) -> np.ndarray:
    """Azimuth of the positions x in [-SEAM, 2 pi - SEAM)."""
    return wrap_azimuth(np.arctan2(x[:, 1], x[:, 0]), 2.0 * math.pi)


class SectorImages:
    """The images of one sector of angle 2 pi / ``sectors``: their ids and, for each, the key
    source id * sectors + shift (the image is the source rotated by shift sectors)."""

    def __init__(self, sectors: int):
        self.n = sectors
        self.angle = 2.0 * math.pi / sectors
        self.ids = np.zeros(0, np.int64)
        self.keys = np.zeros(0, np.int64)

    def wrap(self, state) -> None:
        """Fluid particles that left the sector through one edge re-enter through the other."""
        if self.n == 1:
            return
        f, sector = state.fields, self.angle
        turns = np.floor((sector_azimuth(f["position"]) + SEAM) / sector)
        out = np.nonzero(~state.fixed & (turns >= 1))[0]
        angle = -turns[out] * sector
        for name in ("position", "velocity"):
            f[name][out] = rotated(f[name][out], np.cos(angle), np.sin(angle))

    def update(self, state) -> None:
        """Rotated copies (by multiples of the sector angle) of every particle that comes
        within ``IMAGE_REACH`` smoothing lengths of the sector from outside it: fixed
        particles the method refreshes from their source (``ParticleSet.sync_images``), so
        the sector's edges are rotational-periodic. Images that are still needed keep their
        ids."""
        n = self.n
        if n == 1:
            return
        f, sector = state.fields, self.angle
        ids, keys_old = self.ids, self.keys
        src = np.nonzero(~np.isin(state.ids, ids))[0]
        x = f["position"][src]
        r = np.hypot(x[:, 0], x[:, 1])
        theta = sector_azimuth(x)
        h = f["smoothing_length"][src] if "smoothing_length" in f else 1.5 * np.sqrt(f["mass"][src] / f["density"][src])
        shift = np.arange(1, n)
        phi = theta[:, None] + shift[None, :] * sector  # image azimuth, outside the sector
        gap = np.minimum(phi - sector, 2.0 * math.pi - phi)  # angle to the nearer sector edge
        dist = np.where(gap < 0.5 * math.pi, r[:, None] * np.sin(np.maximum(gap, 0.0)), r[:, None])
        i_src, i_shift = np.nonzero(dist < IMAGE_REACH * h[:, None])
        keys = state.ids[src[i_src]] * n + shift[i_shift]
        still = np.isin(keys_old, keys)
        new = ~np.isin(keys, keys_old)
        if not still.all():
            state.keep(~np.isin(state.ids, ids[~still]))
            ids, keys_old = ids[still], keys_old[still]
        if new.any():
            rows = np.searchsorted(state.ids, keys[new] // n)
            fields = {name: arr[rows].copy() for name, arr in state.fields.items()}
            copies = ParticleSet(fields["position"], fields["velocity"], fields["mass"], fields["density"],
                                 fixed=np.ones(rows.size, bool))
            copies.fields = fields
            first = state.next_id
            state.append(copies)
            ids = np.concatenate([ids, first + np.arange(rows.size)])
            keys_old = np.concatenate([keys_old, keys[new]])
        self.ids, self.keys = ids, keys_old
        angle = (keys_old % n) * sector
        state.images = Images(np.searchsorted(state.ids, ids), np.searchsorted(state.ids, keys_old // n),
                              np.cos(angle), np.sin(angle))
        state.sync_images(list(state.fields))
