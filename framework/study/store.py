"""Study store: each finished variant on disk as it completes, so a killed study keeps it and resumes.

Beside the study output ``OUT.nc`` the directory ``OUT.nc.parts/`` holds ``index.json``
(the study configuration and its variants) and one netCDF file per finished variant,
``variant-<hash of its task>.nc`` (the task: the resolved config and the study settings
that shape its result: shock window, snapshots, repeat), each written atomically (a temporary file,
then a rename): a part file is whole or absent, whatever killed the study. A part holds
the variant's result exactly (metrics as JSON, whose floats round-trip bitwise, and its
final and snapshot particle states as float64 arrays), so a study assembled from parts
equals one that never stopped. The directory is removed once ``OUT.nc`` holds a study
that was not interrupted.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np

from framework.study.config import StudyConfig, Variant

_STATE_FIELDS = ("position", "velocity", "density", "pressure", "internal_energy", "smoothing_length")


def parts_dir(output: str | Path) -> Path:
    """The directory of the finished variants of the study written to ``output``."""
    output = Path(output)
    return output.with_name(output.name + ".parts")


class StudyStore:
    """The finished variants of one study output (see the module docstring)."""

    def __init__(self, output: str | Path):
        self.output = Path(output)
        self.path = parts_dir(output)
        self._study: StudyConfig | None = None

    def exists(self) -> bool:
        return (self.path / "index.json").is_file()

    def stored_study(self) -> dict:
        """The study configuration the parts belong to (what ``--resume`` runs without a TOML)."""
        return json.loads((self.path / "index.json").read_text())["study"]

    def begin(self, study: StudyConfig, variants: list[Variant], resume: bool) -> dict[int, dict]:
        """Start writing parts; with ``resume`` return the finished results of ``variants``
        by variant index (matched by task), else discard any earlier parts."""
        if not resume:
            self.discard()
        self.path.mkdir(exist_ok=True)
        self._study = study
        found = self._finished() if resume else {}
        index = {"study": study.model_dump(mode="json"), "output": self.output.name,
                 "variants": [{"index": v.index, "label": v.label, "file": self._file_name(v)} for v in variants]}
        _write_text(self.path / "index.json", json.dumps(index, indent=1) + "\n")
        done = {}
        for v in variants:
            result = found.get(self._task(v))
            if result is not None:
                done[v.index] = {**result, "index": v.index}
        return done

    def add(self, variant: Variant, result: dict) -> None:
        """Write one finished variant (atomically)."""
        from framework.writer import write_netcdf  # noqa: PLC0415

        write_netcdf(_part_dataset(self._task(variant), variant.label, result), self.path / self._file_name(variant))

    def discard(self) -> None:
        shutil.rmtree(self.path, ignore_errors=True)

    def _task(self, variant: Variant) -> str:
        """What a part must match to stand for ``variant``: its payload without position and label."""
        payload = {k: v for k, v in variant.payload(self._study).items() if k not in ("index", "label")}
        return json.dumps(payload, sort_keys=True)

    def _file_name(self, variant: Variant) -> str:
        return f"variant-{hashlib.sha256(self._task(variant).encode()).hexdigest()[:16]}.nc"

    def _finished(self) -> dict[str, dict]:
        """Task JSON -> result, of every readable part."""
        import xarray as xr  # noqa: PLC0415

        out = {}
        for part in sorted(self.path.glob("variant-*.nc")):
            try:
                with xr.open_dataset(part, engine="netcdf4") as ds:
                    config, result = _part_result(ds.load())
            except (OSError, ValueError, KeyError):
                continue  # not a part this version wrote: its variant runs again
            out[config] = result
        return out


def _write_text(path: Path, text: str) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    with os.fdopen(fd, "w") as fh:
        fh.write(text)
    os.replace(tmp, path)


def _plain(value):
    """A metric as a JSON value: numpy scalars become Python numbers."""
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.floating):
        return float(value)
    return value


def _part_dataset(task: str, label: str, result: dict):
    """One result as a Dataset: attrs for status and metrics, the particle states concatenated
    along ``row`` (state 0 the final one, then the snapshots), ``state_start`` their offsets."""
    import xarray as xr  # noqa: PLC0415

    states = ([result["final"]] if result["final"] is not None else []) + list(result["snapshots"] or [])
    data = {}
    dim = states[0]["position"].shape[1] if states else 1
    for name in _STATE_FIELDS:
        rows = [s[name] for s in states] or [np.zeros((0, dim) if name in ("position", "velocity") else 0)]
        arr = np.concatenate(rows)
        data[name] = (("row", "axis") if arr.ndim == 2 else ("row",), arr)
    counts = [len(s["density"]) for s in states]
    data["state_start"] = ("state", np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64) if counts
                           else np.zeros(0, np.int64))
    data["state_count"] = ("state", np.array(counts, np.int64))
    data["state_time"] = ("state", np.array([s["time"] for s in states], float))
    attrs = {"task": task, "label": label, "status": result["status"],
             "message": result["message"] or "", "worker": result.get("worker", ""),
             "metrics": json.dumps({k: _plain(v) for k, v in result["metrics"].items()}),
             "has_final": int(result["final"] is not None)}
    return xr.Dataset(data, attrs=attrs)


def _part_result(ds) -> tuple[str, dict]:
    """A part Dataset -> (its task JSON, the result it was written from)."""
    states = []
    for start, count, time in zip(ds["state_start"].values, ds["state_count"].values, ds["state_time"].values):
        rows = slice(int(start), int(start + count))
        states.append({"time": float(time), **{name: ds[name].values[rows] for name in _STATE_FIELDS}})
    has_final = bool(ds.attrs["has_final"])
    final = states[0] if has_final else None
    snapshots = states[1:] if has_final else states
    result = {"status": str(ds.attrs["status"]), "message": str(ds.attrs["message"]),
              "worker": str(ds.attrs["worker"]), "metrics": json.loads(ds.attrs["metrics"]),
              "final": final, "snapshots": snapshots or None}
    return str(ds.attrs["task"]), result
