"""Run output as an xarray Dataset (schema: docs/user-guide.md, Output) and atomic netCDF4 I/O.

An output path is owned by one run (:class:`OutputLock`) and an existing file is replaced
only when asked, and only if it is a netCDF/HDF5 file (:func:`check_replaceable`).
"""

from __future__ import annotations

import fcntl
import json
import os
import socket
import tempfile
import time
from importlib import metadata
from pathlib import Path

import numpy as np
import xarray as xr

from framework.particles import FIELDS

AXES = ("x", "y", "z")
#: HDF5 (>= 1.10, read at every open) locks files: a reader of a running run's file
#: (xarray, ncview) holds a shared lock and the next append failed, which stopped the
#: run. Appends here do not lock, unless the user set the variable; a locked file is
#: then retried for APPEND_WAIT seconds.
os.environ.setdefault("HDF5_USE_FILE_LOCKING", "FALSE")
APPEND_WAIT = 30.0
#: output variable -> ParticleSet field (the diagnostic ``total_energy`` is the sum m U)
SNAPSHOT_FIELDS = {"position": "position", "velocity": "velocity", "density": "density",
                   "pressure": "pressure", "internal_energy": "internal_energy",
                   "specific_total_energy": "total_energy", "smoothing_length": "smoothing_length"}
DIAGNOSTICS = {
    "step_time": ("code time", "simulated time after the step"),
    "dt": ("code time", "time step"),
    "total_mass": ("code mass", "total mass of the particles"),
    "total_energy": ("code mass velocity^2", "total energy sum m U"),
    "total_momentum": ("code mass velocity", "total momentum sum m v"),
    "n_active": ("1", "number of particles in the domain"),
    "n_floored": ("1", "particles whose density or pressure was raised to the floor"),
}


def package_versions() -> dict[str, str]:
    out = {}
    for dist in ("gsph", "numpy", "numba", "scipy", "pluggy", "pydantic", "xarray", "netCDF4"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = "not installed"
    return out


def build_dataset(dimension: int, snapshots: list[dict], diagnostics: dict[str, list],
                  extra: dict | None = None, attrs: dict | None = None, step_offset: int = 0) -> xr.Dataset:
    """Assemble snapshots (dicts of arrays keyed by field, with ``ids`` and ``time``).

    The ``particle`` dimension runs over every id up to the largest seen; a particle
    absent from a snapshot (not yet injected, or removed) is NaN there.
    """
    # ids are allocated contiguously, so the particle dimension is simply 0..max id
    max_id = max((int(s["ids"].max()) for s in snapshots if s["ids"].size), default=-1)
    all_ids = np.arange(max_id + 1)
    n_t, n_p = len(snapshots), all_ids.size
    axes = list(AXES[:dimension])
    data_vars = {}
    mass = np.full(n_p, np.nan)
    boundary = np.zeros(n_p, np.int8)
    for name, field in SNAPSHOT_FIELDS.items():
        kind, _, units, long_name = FIELDS[field]
        shape = (n_t, n_p, dimension) if kind == "vector" else (n_t, n_p)
        arr = np.full(shape, np.nan)
        for t, snap in enumerate(snapshots):
            arr[t, snap["ids"]] = snap[field]
        dims = ("time", "particle", "axis") if kind == "vector" else ("time", "particle")
        data_vars[name] = (dims, arr, {"units": units, "long_name": long_name})
    for snap in snapshots:
        mass[snap["ids"]] = snap["mass"]
        boundary[snap["ids"]] = snap["fixed"]
    data_vars["mass"] = ("particle", mass, {"units": FIELDS["mass"][2], "long_name": "particle mass"})
    data_vars["boundary"] = ("particle", boundary, {"units": "1", "long_name": "1 for boundary particles "
                                                    "that keep their state, else 0"})
    for name, values in diagnostics.items():
        units, long_name = DIAGNOSTICS[name]
        arr = np.asarray(values, float)
        dims = ("step", "axis") if name == "total_momentum" else ("step",)
        data_vars[name] = (dims, arr.reshape(len(values), dimension) if name == "total_momentum" else arr,
                           {"units": units, "long_name": long_name})
    for name in (snapshots[0].get("extra", {}) if snapshots else {}):
        dims, _, var_attrs = snapshots[0]["extra"][name]
        per = [np.asarray(s["extra"][name][1]) for s in snapshots]
        if dims and dims[0] == "particle":
            arr = np.full((n_t, n_p) + per[0].shape[1:], np.nan)
            for t, (snap, values) in enumerate(zip(snapshots, per)):
                arr[t, snap["ids"]] = values
        else:
            arr = np.stack(per)
        data_vars[name] = (("time",) + tuple(dims), arr, var_attrs)
    data_vars["snapshot_step"] = ("time", np.array([s["step"] for s in snapshots], np.int64),
                                  {"units": "1", "long_name": "number of steps taken at the snapshot"})
    for name, (dims, arr, var_attrs) in (extra or {}).items():
        data_vars[name] = (dims, arr, var_attrs)
    n_steps = len(diagnostics.get("dt", []))
    coords = {
        "time": ("time", np.array([s["time"] for s in snapshots], float),
                 {"units": "code time", "long_name": "snapshot time"}),
        "particle": ("particle", all_ids.astype(np.int64), {"units": "1", "long_name": "stable particle id"}),
        "axis": ("axis", axes, {"units": "1", "long_name": "Cartesian axis"}),
        "step": ("step", np.arange(step_offset + 1, step_offset + n_steps + 1),
                 {"units": "1", "long_name": "step number"}),
    }
    return xr.Dataset(data_vars, coords=coords, attrs=_netcdf_attrs(attrs or {}))


def open_run(path: str | Path) -> xr.Dataset:
    """The output of one run, loaded into memory, in the (time, particle) view of the schema."""
    with xr.open_dataset(path, engine="netcdf4") as stored:
        return stored.load()


def exact_solution(ds: xr.Dataset, t: float | None = None, positions: np.ndarray | None = None
                   ) -> dict[str, np.ndarray] | None:
    """The exact density, velocity (along x) and pressure of a run's output, or None where
    its problem has none: the problem is rebuilt from the stored ``config`` attribute and
    evaluated at time ``t`` (default: the last snapshot) at ``positions`` (n, d) (default:
    the fluid particles of the snapshot nearest ``t``)."""
    from framework.config import RunConfig  # noqa: PLC0415

    problem = RunConfig.load(json.loads(ds.attrs["config"])).instantiate("problem")
    times = ds["time"].values
    t = float(times[-1]) if t is None else float(t)
    if positions is None:
        snap = ds.isel(time=int(np.argmin(np.abs(times - t))))
        keep = ~ds["boundary"].values.astype(bool) & np.isfinite(snap["density"].values)
        positions = snap["position"].values[keep]
    return problem.exact(t, np.asarray(positions, float).reshape(-1, problem.dimension))


def _netcdf_attrs(attrs: dict) -> dict:
    """netCDF attributes must be str or numbers: dicts become JSON, None becomes ''."""
    out = {}
    for key, value in attrs.items():
        if isinstance(value, (dict, list, tuple)):
            value = json.dumps(value, sort_keys=True)
        elif value is None:
            value = ""
        elif isinstance(value, (bool, np.bool_)):
            value = int(value)
        out[key] = value
    return out


def follow_umask(path: str | Path) -> None:
    """Give ``path`` the mode a new file gets from the umask (``mkstemp`` makes 0600)."""
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(path, 0o666 & ~umask)


def write_netcdf(ds: xr.Dataset, path: str | Path) -> Path:
    """Write atomically: a temporary file beside ``path``, then rename over it."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        ds.to_netcdf(tmp, engine="netcdf4")
        follow_umask(tmp)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def check_output_path(path: str | Path) -> Path:
    """Fail early (before any work) if ``path`` cannot be written."""
    path = Path(path)
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        if parent.exists():
            raise OSError(f"output directory is not a directory (a file is in the way): {parent}")
        raise OSError(f"output directory does not exist: {parent}")
    if not os.access(parent, os.W_OK):
        raise OSError(f"output directory is not writable: {parent}")
    if path.exists() and path.is_dir():
        raise OSError(f"output path is a directory: {path}")
    return path


#: leading bytes of netCDF classic/64-bit/CDF-5 and of HDF5 (netCDF-4) files
FILE_SIGNATURES = (b"CDF\x01", b"CDF\x02", b"CDF\x05", b"\x89HDF\r\n\x1a\n")


def check_replaceable(path: str | Path, overwrite: bool) -> None:
    """Refuse to replace an existing ``path`` that is not a netCDF/HDF5 file (by its leading
    bytes) or is read-only (OSError), or any existing one unless ``overwrite`` (FileExistsError)."""
    path = Path(path)
    if not path.exists():
        return
    with open(path, "rb") as fh:
        head = fh.read(8)
    if not head.startswith(FILE_SIGNATURES):
        raise OSError(f"refusing to replace {path}: it exists and is not a netCDF/HDF5 file")
    if not os.access(path, os.W_OK) or not path.stat().st_mode & 0o222:  # (root may write anything)
        raise OSError(f"refusing to replace {path}: it is read-only")
    if not overwrite:
        raise FileExistsError(f"output {path} exists")


class OutputBusyError(OSError):
    """Another run holds the lock of this output path."""


class OutputLock:
    """Exclusive ownership of an output path for a run's lifetime: ``flock`` on the sibling
    ``<path>.lock``, which holds the owner's pid and host; released (and removed) on exit."""

    def __init__(self, path: str | Path):
        self.output = Path(path)
        self.path = self.output.with_name(self.output.name + ".lock")
        self._fd: int | None = None

    def acquire(self) -> OutputLock:
        while True:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                owner = os.read(fd, 256).decode(errors="replace").split()
                os.close(fd)
                pid, host = (owner + ["unknown", "unknown"])[:2]
                raise OutputBusyError(f"output {self.output} is being written by another run (pid {pid} on "
                                      f"{host}); wait for it to finish or choose another output") from None
            try:
                if os.stat(self.path).st_ino == os.fstat(fd).st_ino:  # not removed by its last owner meanwhile
                    break
            except FileNotFoundError:
                pass
            os.close(fd)
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()} {socket.gethostname()}\n".encode())
        self._fd = fd
        return self

    def release(self) -> None:
        if self._fd is not None:
            self.path.unlink(missing_ok=True)
            os.close(self._fd)
            self._fd = None

    def __enter__(self) -> OutputLock:
        return self

    def __exit__(self, *exc) -> None:
        self.release()


class SnapshotWriter:
    """Write a run to netCDF as it goes: the file is valid after every snapshot.

    The first call writes everything so far to a temporary file and renames it over
    ``path`` (an existing file is replaced only once the new run has a snapshot);
    later calls append the new snapshots and steps along the unlimited ``time``,
    ``particle`` and ``step`` dimensions; ``finish`` sets the final attributes, and
    ``replace`` rewrites the whole run (after a failure: with the steps since the last
    snapshot and the failed state).
    """

    UNLIMITED = ("time", "particle", "step")

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.n_time = self.n_step = self.n_particle = 0

    def write(self, full: xr.Dataset, delta: xr.Dataset | None, totals: tuple[int, int, int] | None = None
              ) -> None:
        """First call: ``full`` is the whole run so far. Later calls: ``delta`` holds only the
        new snapshots and steps, and ``totals`` the new (time, step, particle) sizes."""
        if self.n_time == 0:
            self.replace(full)
        else:
            self._append(delta)
            self.n_time, self.n_step, self.n_particle = totals

    def replace(self, full: xr.Dataset) -> None:
        """Write the whole run ``full`` to a temporary file and rename it over ``path``."""
        encoding = {name: {"zlib": False} for name in full.data_vars}
        fd, tmp = tempfile.mkstemp(dir=self.path.parent, prefix=f".{self.path.name}.", suffix=".tmp")
        os.close(fd)
        try:
            full.to_netcdf(tmp, engine="netcdf4", unlimited_dims=list(self.UNLIMITED), encoding=encoding)
            follow_umask(tmp)
            os.replace(tmp, self.path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
        self.n_time, self.n_step, self.n_particle = full.sizes["time"], full.sizes["step"], full.sizes["particle"]

    def _open(self):
        """The file opened for appending, retried while another process holds a lock on it."""
        import netCDF4  # noqa: PLC0415

        deadline = time.monotonic() + APPEND_WAIT
        while True:
            try:
                return netCDF4.Dataset(self.path, "a")
            except OSError as exc:
                if time.monotonic() > deadline:
                    raise OSError(f"cannot append to {self.path} for {APPEND_WAIT:g} s ({exc}); another "
                                  "process holds it open with HDF5 file locking (HDF5_USE_FILE_LOCKING); "
                                  "the snapshots written so far are intact") from exc
                time.sleep(0.1)

    def _append(self, delta: xr.Dataset) -> None:
        with self._open() as nc:
            t0, s0, p0 = self.n_time, self.n_step, self.n_particle
            for name, var in delta.variables.items():
                dims = var.dims
                if name in ("axis",) or not dims:
                    continue
                key = []
                for dim in dims:
                    if dim == "time":
                        key.append(slice(t0, t0 + delta.sizes["time"]))
                    elif dim == "step":
                        key.append(slice(s0, s0 + delta.sizes["step"]))
                    elif dim == "particle" and dims == ("particle",):
                        key.append(slice(p0, delta.sizes["particle"]))  # only the new particles
                    elif dim == "particle":
                        key.append(slice(0, delta.sizes["particle"]))
                    else:
                        key.append(slice(None))
                if "time" not in dims and "step" not in dims and "particle" not in dims:
                    continue  # static variables were written with the first snapshot
                values = var.values[p0:] if dims == ("particle",) else var.values
                nc.variables[name][tuple(key)] = values
            nc.setncatts(_netcdf_attrs(dict(delta.attrs)))
            nc.sync()

    def finish(self, attrs: dict) -> None:
        with self._open() as nc:
            nc.setncatts(_netcdf_attrs(attrs))

