"""ParaView files of a run output: one VTU per snapshot with a PVD collection, or one XDMF time series.

Every snapshot becomes an unstructured grid of VTK vertex cells, one per live particle
(those present at that time; an injected or removed particle appears only where it
exists), positions padded to 3D. The point data are every per-particle variable of the
output, values and float64 kept: ``density``, ``pressure``, ``internal_energy``,
``smoothing_length``, ``velocity`` (a 3-vector, padded), ``mass``, ``boundary`` (1 for
boundary particles), a problem's own per-particle variables, and ``particle_id`` (the
stable id). Files are written through meshio; the XDMF data are inline XML (one file).
The output is read only through :func:`framework.output.open_run`.
"""

from __future__ import annotations

from pathlib import Path
from xml.etree import ElementTree as ET

import numpy as np

FORMATS = ("vtu", "xdmf")
#: a requested time matches a stored one within this fraction of the largest stored |time|
TIME_TOLERANCE = 1e-9


class ExportError(ValueError):
    """Input that cannot be exported: the message is one line."""


def load(path: str | Path):
    """The run output at ``path`` (:func:`framework.output.open_run`), or ExportError."""
    from framework.output import open_run  # noqa: PLC0415 (xarray: keeps the CLI light)

    path = Path(path)
    if not path.is_file():
        raise ExportError(f"no such file: {path}")
    try:
        ds = open_run(path)
    except (OSError, ValueError) as exc:
        raise ExportError(f"cannot read {path} as netCDF: {str(exc).splitlines()[0]}") from None
    if "config" not in ds.attrs or "position" not in ds or "variant" in ds.dims:
        raise ExportError(f"{path} is not the output of a gsph run (`gsph run`)")
    if not ds.sizes.get("time"):
        raise ExportError(f"{path} holds no snapshot")
    return ds


def select(ds, times=None) -> list[int]:
    """Snapshot indices of ``times`` (every snapshot when None); a time that is not stored is an error."""
    stored = ds["time"].values
    if times is None:
        return list(range(stored.size))
    scale = TIME_TOLERANCE * max(float(np.abs(stored).max()), 1.0)
    picked = []
    for t in times:
        k = int(np.argmin(np.abs(stored - t)))
        if abs(stored[k] - t) > scale:
            raise ExportError(f"time {t:g} is not stored; the snapshots are at "
                              f"{', '.join(f'{s:g}' for s in stored)}")
        picked.append(k)
    return picked


def _pad3(values: np.ndarray) -> np.ndarray:
    out = np.zeros(values.shape[:-1] + (3,), values.dtype)
    out[..., : values.shape[-1]] = values
    return out


def snapshot(ds, k: int) -> tuple[float, np.ndarray, dict[str, np.ndarray]]:
    """(time, points (n, 3), point data) of the live particles of snapshot ``k``."""
    live = np.isfinite(ds["position"].values[k, :, 0])
    points = _pad3(ds["position"].values[k, live])
    data = {}
    for name, var in ds.data_vars.items():
        if name == "position" or "particle" not in var.dims[:2] or var.dtype.kind not in "biuf":
            continue
        if var.dims[0] == "time":
            values = var.values[k, live]
        elif var.dims[0] == "particle":
            values = var.values[live]
        else:
            continue
        if var.dims[-1] == "axis":
            values = _pad3(values)
        if values.dtype.kind in "bi" and values.dtype.itemsize < 4:  # meshio's XML writer has no int8
            values = values.astype(np.int32)
        data[name] = np.ascontiguousarray(values)
    data["particle_id"] = ds["particle"].values[live].astype(np.int64)
    return float(ds["time"].values[k]), points, data


def _vertices(n: int) -> list[tuple[str, np.ndarray]]:
    return [("vertex", np.arange(n, dtype=np.int64).reshape(-1, 1))]


def write_vtu(ds, indices: list[int], out: Path) -> list[Path]:
    """One ``OUT_NNNN.vtu`` per snapshot beside ``out``, and ``out`` the PVD collection of their times."""
    import meshio  # noqa: PLC0415 (only exporting needs it)

    root = ET.Element("VTKFile", type="Collection", version="0.1", byte_order="LittleEndian")
    collection = ET.SubElement(root, "Collection")
    written = []
    for k in indices:
        t, points, data = snapshot(ds, k)
        piece = out.with_name(f"{out.stem}_{k:04d}.vtu")
        meshio.write(piece, meshio.Mesh(points, _vertices(len(points)), point_data=data), file_format="vtu")
        ET.SubElement(collection, "DataSet", timestep=repr(t), group="", part="0", file=piece.name)
        written.append(piece)
    ET.indent(root)
    ET.ElementTree(root).write(out, xml_declaration=True, encoding="utf-8")
    return [out, *written]


def write_xdmf(ds, indices: list[int], out: Path) -> list[Path]:
    """``out``: an XDMF temporal collection with one uniform grid (own points) per snapshot."""
    from meshio.xdmf import TimeSeriesWriter  # noqa: PLC0415 (only exporting needs it)

    with TimeSeriesWriter(out, data_format="XML") as writer:
        for k in indices:
            t, points, data = snapshot(ds, k)
            grid = ET.SubElement(writer.collection, "Grid", Name=f"snapshot_{k:04d}", GridType="Uniform")
            ET.SubElement(grid, "Time", Value=repr(t))
            writer.points(grid, points)
            writer.cells(_vertices(len(points)), grid)
            grid.find("Topology").set("NodesPerElement", "1")
            writer.point_data(data, grid)
    return [out]


def export(path: str | Path, fmt: str, out: str | Path | None = None, times=None, overwrite: bool = False
           ) -> list[Path]:
    """Write the snapshots at ``times`` (default: all) of the run output ``path`` as ``fmt``
    (``"vtu"``: ``out`` is the .pvd, default RUN.pvd; ``"xdmf"``: default RUN.xdmf); returns the files.
    Existing files are replaced only with ``overwrite``."""
    from framework.writer import check_output_path  # noqa: PLC0415

    if fmt not in FORMATS:
        raise ExportError(f"unknown format {fmt!r}; valid: {', '.join(FORMATS)}")
    ds = load(path)
    indices = select(ds, times)
    out = Path(out) if out else Path(path).with_suffix(".pvd" if fmt == "vtu" else ".xdmf")
    try:
        check_output_path(out)
    except OSError as exc:
        raise ExportError(str(exc)) from None
    pieces = [out.with_name(f"{out.stem}_{k:04d}.vtu") for k in indices] if fmt == "vtu" else []
    taken = [p for p in (out, *pieces) if p.exists()]
    if taken and not overwrite:
        raise ExportError(f"{taken[0]} exists ({len(taken)} file(s) would be replaced); pass --overwrite")
    return (write_vtu if fmt == "vtu" else write_xdmf)(ds, indices, out)
