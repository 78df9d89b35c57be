"""ParticleSet: a struct of arrays; fields are allocated when a component asks for them."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: field name -> (per-particle shape: "scalar" | "vector", dtype, units, long_name)
FIELDS = {
    "position": ("vector", np.float64, "code length", "particle position"),
    "velocity": ("vector", np.float64, "code velocity", "particle velocity"),
    "mass": ("scalar", np.float64, "code mass", "particle mass"),
    "density": ("scalar", np.float64, "code mass / code length^d", "density"),
    "pressure": ("scalar", np.float64, "code pressure", "pressure"),
    "internal_energy": ("scalar", np.float64, "code velocity^2", "specific internal energy"),
    "total_energy": ("scalar", np.float64, "code velocity^2", "specific total energy U = e + v^2/2"),
    "smoothing_length": ("scalar", np.float64, "code length", "smoothing length h"),
    "sound_speed": ("scalar", np.float64, "code velocity", "adiabatic sound speed"),
}


class ParticleSet:
    """Particles of one run: ``ids`` are stable across injection and removal.

    ``fixed`` marks boundary particles that keep their state (their rates are zeroed).
    ``rates[name]`` holds d(name)/dt for the evolved fields.
    ``images`` (set by a problem, cleared when particles are added or removed): boundary
    particles that are rotated copies of others, refreshed by :meth:`sync_images`.
    """

    def __init__(self, position, velocity, mass, density, *, pressure=None,
                 internal_energy=None, ids=None, fixed=None):
        position = np.asarray(position, np.float64)
        if position.ndim == 1:
            position = position.reshape(-1, 1)
        n, d = position.shape
        self.dimension = d
        self.fields: dict[str, np.ndarray] = {}
        self.fields["position"] = np.array(position, order="C")  # always a copy: the set owns its arrays
        self.fields["velocity"] = np.array(np.asarray(velocity, np.float64).reshape(n, d), order="C")
        self.fields["mass"] = np.broadcast_to(np.asarray(mass, np.float64), (n,)).copy()
        self.fields["density"] = np.broadcast_to(np.asarray(density, np.float64), (n,)).copy()
        if pressure is not None:
            self.fields["pressure"] = np.broadcast_to(np.asarray(pressure, np.float64), (n,)).copy()
        if internal_energy is not None:
            self.fields["internal_energy"] = np.broadcast_to(
                np.asarray(internal_energy, np.float64), (n,)).copy()
        self.ids = np.arange(n, dtype=np.int64) if ids is None else np.asarray(ids, np.int64).copy()
        self.fixed = np.zeros(n, bool) if fixed is None else np.asarray(fixed, bool).copy()
        self.rates: dict[str, np.ndarray] = {}
        self.next_id = int(self.ids.max()) + 1 if n else 0
        self.images: Images | None = None

    def __len__(self) -> int:
        return self.fields["position"].shape[0]

    def __getattr__(self, name):
        fields = self.__dict__.get("fields", {})
        if name in fields:
            return fields[name]
        raise AttributeError(f"ParticleSet has no field {name!r} (allocated: {sorted(fields)})")

    def require(self, *names: str) -> None:
        """Allocate the named fields (zeros) if they do not exist yet."""
        n, d = len(self), self.dimension
        for name in names:
            if name not in self.fields:
                kind, dtype, *_ = FIELDS[name]
                self.fields[name] = np.zeros((n, d) if kind == "vector" else n, dtype)

    def require_rates(self, names) -> None:
        for name in names:
            if name == "position":
                self.rates["position"] = self.fields["velocity"]
            elif name not in self.rates or self.rates[name].shape != self.fields[name].shape:
                self.rates[name] = np.zeros_like(self.fields[name])

    def permute(self, order: np.ndarray) -> None:
        """Store the particles in the order ``order`` (a permutation): every field, rate,
        id and flag moves with its particle, so outputs (sorted by id) are unchanged."""
        for name in self.fields:
            self.fields[name] = self.fields[name][order]
        self.ids, self.fixed = self.ids[order], self.fixed[order]
        self.images = None
        for name in self.rates:
            self.rates[name] = self.fields["velocity"] if name == "position" else self.rates[name][order]

    def keep(self, mask: np.ndarray) -> None:
        """Remove the particles where ``mask`` is False (sinks)."""
        for name in self.fields:
            self.fields[name] = np.ascontiguousarray(self.fields[name][mask])
        self.ids, self.fixed = self.ids[mask], self.fixed[mask]
        self.rates = {}
        self.images = None

    def append(self, other: ParticleSet) -> None:
        """Add particles (sources); they get fresh ids."""
        for name in self.fields:
            self.fields[name] = np.concatenate([self.fields[name], other.fields[name]])
        n_new = len(other)
        self.ids = np.concatenate([self.ids, np.arange(self.next_id, self.next_id + n_new)])
        self.fixed = np.concatenate([self.fixed, other.fixed])
        self.next_id += n_new
        self.rates = {}
        self.images = None

    def sync_images(self, names) -> None:
        """Copy the named fields from each image's source: scalars as they are, vectors
        rotated about the z axis (a rotational-periodic boundary is exact to round-off)."""
        im = self.images
        if im is None:
            return
        for name in names:
            a = self.fields.get(name)
            if a is None:
                continue
            a[im.target] = a[im.source] if a.ndim == 1 else rotated(a[im.source], im.cos, im.sin)


def rotated(vectors: np.ndarray, cos, sin) -> np.ndarray:
    """The rows of ``vectors`` rotated about the z axis by the angles of ``cos``, ``sin``."""
    out = vectors.copy()
    out[:, 0] = cos * vectors[:, 0] - sin * vectors[:, 1]
    out[:, 1] = sin * vectors[:, 0] + cos * vectors[:, 1]
    return out


@dataclass
class Images:
    """Boundary particles ``target`` (storage indices) that copy ``source``, rotated by
    the angle whose cosine and sine are ``cos``, ``sin``."""

    target: np.ndarray
    source: np.ndarray
    cos: np.ndarray
    sin: np.ndarray
