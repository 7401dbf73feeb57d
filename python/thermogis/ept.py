"""Entwine Point Tiles (EPT): the point-cloud format every QGIS build opens.

QGIS builds without PDAL (Debian 12's 3.22 among them) read only EPT, so thermogis writes an EPT
copy of a cloud: ``ept.json`` (schema, CRS, bounds), ``ept-hierarchy/0-0-0-0.json`` (points per
node) and one binary tile per octree node in ``ept-data/`` (packed little-endian records in schema
order). The octree is built by the Rust core (``thermogis._fusion.ept_octree``).
Spec: https://github.com/connormanning/entwine/blob/master/doc/source/entwine-point-tile.md

Dimension names follow PDAL (``Intensity``, ``ReturnNumber``, ``Classification``, ``Red`` …),
which is what QGIS's renderers look for; extra bytes keep their own names (``thermal_mean`` …),
array-valued extra bytes become one dimension per element (``name_0``, ``name_1`` …).
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .atomic import atomic_dir, check_folder
from .errors import FormatError, InputError, require_file
from .progress import ProgressCallback, report, scaled

EPT_VERSION = "1.0.0"
DEFAULT_SPAN = 128
DEFAULT_MAX_POINTS = 100_000

# laspy's standard dimension names -> PDAL/EPT names (PDAL's Dimension.json).
_PDAL_NAMES = {
    "intensity": "Intensity",
    "return_number": "ReturnNumber",
    "number_of_returns": "NumberOfReturns",
    "synthetic": "Synthetic",
    "key_point": "KeyPoint",
    "withheld": "Withheld",
    "overlap": "Overlap",
    "scanner_channel": "ScannerChannel",
    "scan_direction_flag": "ScanDirectionFlag",
    "edge_of_flight_line": "EdgeOfFlightLine",
    "classification": "Classification",
    "user_data": "UserData",
    "scan_angle_rank": "ScanAngleRank",
    "scan_angle": "ScanAngleRank",
    "point_source_id": "PointSourceId",
    "gps_time": "GpsTime",
    "red": "Red",
    "green": "Green",
    "blue": "Blue",
    "nir": "Infrared",
}
# LAS 1.4 stores the scan angle in 0.006° steps (ASPRS LAS 1.4 R15, PDRF 6); PDAL reports degrees.
SCAN_ANGLE_STEP = 0.006

_KINDS = {"i": "signed", "u": "unsigned", "f": "float", "b": "unsigned"}


@dataclass
class Dimension:
    """One EPT dimension: its name, values (N,) and, for X/Y/Z, scale and offset."""

    name: str
    values: np.ndarray
    scale: float | None = None
    offset: float | None = None
    no_data: float | None = None

    @property
    def dtype(self) -> np.dtype:
        """The little-endian storage type."""
        return self.values.dtype.newbyteorder("<")

    def schema(self) -> dict[str, Any]:
        """The ``ept.json`` schema entry, with statistics over the valid values."""
        entry: dict[str, Any] = {"name": self.name, "type": _KINDS[self.dtype.kind],
                                 "size": int(self.dtype.itemsize)}
        if self.scale is not None:
            entry["scale"] = self.scale
            entry["offset"] = self.offset
        v = self.values.astype(np.float64)
        if self.scale is not None:
            v = v * self.scale + self.offset
        valid = np.isfinite(v)
        if self.no_data is not None:
            valid &= v != self.no_data
        if valid.any():
            vv = v[valid]
            # The EPT specification (as Entwine writes it, and QGIS' EPT provider reads it)
            # puts the statistics directly on the dimension object; QGIS' RGB renderer needs
            # them for its 16-bit stretch.
            var = float(vv.var())
            entry.update({"count": int(vv.size), "minimum": float(vv.min()),
                          "maximum": float(vv.max()), "mean": float(vv.mean()),
                          "stddev": math.sqrt(var), "variance": var})
        return entry


STAT_KEYS = ("count", "minimum", "maximum", "mean", "stddev", "variance")


def dimension_stats(entry: dict[str, Any]) -> dict[str, float]:
    """The statistics of one ``ept.json`` schema entry (empty when it has none).

    Reads them where the EPT specification puts them, on the entry itself; EPT datasets
    written by thermogis 0.1 nested them under ``"stats"``, which is read as a fallback.
    """
    found = {k: entry[k] for k in STAT_KEYS if k in entry}
    nested = entry.get("stats")
    if not found and isinstance(nested, dict):
        found = {k: nested[k] for k in STAT_KEYS if k in nested}
    if "count" in found:
        found["count"] = int(found["count"])
    return found


@dataclass
class EptSummary:
    """What :func:`write_ept` wrote."""

    path: Path
    points: int
    nodes: int
    max_node_points: int
    bounds: list[float]
    dimensions: list[str] = field(default_factory=list)


@dataclass
class EptData:
    """An EPT dataset read back: dimensions (X/Y/Z scaled to CRS units), CRS and hierarchy."""

    dims: dict[str, np.ndarray]
    crs: Any
    info: dict[str, Any]
    hierarchy: dict[str, int]

    @property
    def xyz(self) -> np.ndarray:
        """Coordinates (N, 3) in CRS units."""
        return np.column_stack([self.dims["X"], self.dims["Y"], self.dims["Z"]])


# --------------------------------------------------------------------------- collecting dims

def _unique(name: str, used: set[str]) -> str:
    out = name
    while out in used:
        out = f"{out}_extra"
    used.add(out)
    return out


def _las_dimensions(las: Any) -> list[Dimension]:
    """Every dimension of a laspy ``LasData``: raw XYZ with the header's scale/offset."""
    header = las.header
    dims: list[Dimension] = []
    for axis, name in enumerate("XYZ"):
        dims.append(Dimension(name, np.asarray(las.points[name], dtype=np.int32),
                              float(header.scales[axis]), float(header.offsets[axis])))
    used = {"X", "Y", "Z"}
    fmt = header.point_format
    for name in fmt.standard_dimension_names:
        if name in ("X", "Y", "Z"):
            continue
        values = np.asarray(las.points[name])
        if name == "scan_angle":
            values = (values.astype(np.float64) * SCAN_ANGLE_STEP).astype(np.float32)
        elif values.dtype == np.bool_:
            values = values.astype(np.uint8)
        dims.append(Dimension(_unique(_PDAL_NAMES.get(name, name), used), values))
    no_data_of = _las_no_data(header)
    for info in fmt.extra_dimensions:
        values = np.asarray(las[info.name])
        no_data = no_data_of.get(info.name)
        if info.scales is not None or info.offsets is not None:
            values = values.astype(np.float64)
        if values.ndim == 1:
            dims.append(Dimension(_unique(info.name, used), values, no_data=no_data))
        else:
            for k in range(values.shape[1]):
                dims.append(Dimension(_unique(f"{info.name}_{k}", used),
                                      np.ascontiguousarray(values[:, k])))
    return dims


def _las_no_data(header: Any) -> dict[str, float]:
    """No-data values of the extra bytes whose descriptor marks one valid (options bit 0)."""
    out: dict[str, float] = {}
    try:
        vlr = header.vlrs.get("ExtraBytesVlr")
    except (KeyError, AttributeError):
        return out
    for record in vlr[:1]:
        for struct in record.extra_bytes_structs:
            if struct.options & 1:
                name = struct.name.rstrip(b"\0").decode("ascii", "replace")
                out[name] = float(np.atleast_1d(struct.no_data)[0])
    return out


# Extra bytes thermogis writes with a no-data value (DESIGN.md, "LAS / LAZ output").
THERMAL_NO_DATA = {"thermal_mean": -9999.0, "thermal_sd": -9999.0, "thermal_min": -9999.0,
                   "thermal_max": -9999.0, "thermal_angle": -9999.0, "thermal_range": -9999.0,
                   "emissivity": -9999.0}


def _cloud_dimensions(cloud: Any) -> list[Dimension]:
    """The dimensions of a :class:`thermogis.cloud.Cloud` (xyz, class, rgb, normals, dims)."""
    xyz = np.asarray(cloud.xyz, dtype=np.float64)
    if xyz.ndim != 2 or xyz.shape[1] != 3:
        raise InputError(f"the cloud's xyz must have shape (N, 3), got {xyz.shape}")
    scale = 0.001
    dims: list[Dimension] = []
    for axis, name in enumerate("XYZ"):
        col = xyz[:, axis]
        offset = float(np.round(0.5 * (col.min() + col.max()))) if col.size else 0.0
        raw = np.round((col - offset) / scale)
        if raw.size and np.abs(raw).max() >= 2**31:
            raise InputError("the cloud spans more than ±2,147 km at 1 mm resolution",
                             fix="split the cloud")
        dims.append(Dimension(name, raw.astype(np.int32), scale, offset))
    used = {"X", "Y", "Z"}
    if getattr(cloud, "classification", None) is not None:
        dims.append(Dimension(_unique("Classification", used),
                              np.asarray(cloud.classification, dtype=np.uint8)))
    if getattr(cloud, "rgb", None) is not None:
        rgb = np.asarray(cloud.rgb, dtype=np.uint16)
        for k, name in enumerate(("Red", "Green", "Blue")):
            dims.append(Dimension(_unique(name, used), np.ascontiguousarray(rgb[:, k])))
    if getattr(cloud, "normals", None) is not None:
        normals = np.asarray(cloud.normals, dtype=np.float32)
        for k, name in enumerate(("NormalX", "NormalY", "NormalZ")):
            dims.append(Dimension(_unique(name, used), np.ascontiguousarray(normals[:, k])))
    for name, values in (getattr(cloud, "dims", None) or {}).items():
        values = np.asarray(values)
        if values.dtype == np.bool_:
            values = values.astype(np.uint8)
        dims.append(Dimension(_unique(_PDAL_NAMES.get(name, name), used), values,
                              no_data=THERMAL_NO_DATA.get(name)))
    return dims


def _read_source(source: Any) -> tuple[list[Dimension], Any]:
    if isinstance(source, (str, os.PathLike)):
        path = Path(source)
        require_file(path, what="a point-cloud file", fix="give an existing .las or .laz file")
        import laspy

        from .cloud import las_read_errors

        try:
            las = laspy.read(path)
        except las_read_errors() as e:
            raise FormatError(f"not a readable LAS/LAZ file ({e})", path=path,
                              fix="give a LAS 1.2–1.4 or LAZ file") from None
        try:
            crs = las.header.parse_crs()
        except Exception:  # noqa: BLE001 - a broken CRS record is not fatal for EPT
            crs = None
        return _las_dimensions(las), crs
    if hasattr(source, "header") and hasattr(source, "points"):
        return _las_dimensions(source), source.header.parse_crs()
    if hasattr(source, "xyz"):
        return _cloud_dimensions(source), getattr(source, "crs", None)
    raise TypeError(f"write_ept takes a LAS/LAZ path, a laspy LasData or a Cloud, not {source!r}")


def _srs(crs: Any) -> dict[str, str]:
    if crs is None:
        return {}
    srs: dict[str, str] = {}
    parts = crs.sub_crs_list if crs.is_compound else [crs]
    horizontal = parts[0].to_epsg() if parts else None
    if horizontal is not None:
        srs["authority"] = "EPSG"
        srs["horizontal"] = str(horizontal)
        if len(parts) > 1 and parts[1].to_epsg() is not None:
            srs["vertical"] = str(parts[1].to_epsg())
    srs["wkt"] = crs.to_wkt()
    return srs


# --------------------------------------------------------------------------- writing

def _source_paths(source: Any) -> list[Path]:
    """The input file behind ``source`` (a path, or a Cloud read from one)."""
    if isinstance(source, (str, os.PathLike)):
        return [Path(source)]
    path = getattr(source, "path", None)
    return [Path(path)] if isinstance(path, (str, os.PathLike)) else []


def write_ept(
    source: Any,
    out_dir: str | os.PathLike[str],
    *,
    max_points: int = DEFAULT_MAX_POINTS,
    span: int = DEFAULT_SPAN,
    progress: ProgressCallback | None = None,
) -> EptSummary:
    """Write an EPT copy of a cloud.

    Parameters
    ----------
    source
        A LAS/LAZ path, a laspy ``LasData`` or a :class:`thermogis.cloud.Cloud`.
    out_dir
        The EPT folder to create: new or empty (built beside it, then moved in).
    max_points
        Largest number of points per octree node (tile).
    span
        Sampling-grid cells per node axis (EPT ``span``), a power of two.
    progress
        Optional progress callback; returning ``False`` cancels and leaves no output.

    Returns
    -------
    EptSummary
        The ``ept.json`` path, point and node counts, and the dimension names.
    """
    from . import _fusion

    out_dir = Path(out_dir)
    if max_points < 1:
        raise InputError(f"max_points must be at least 1, got {max_points}")
    if span < 1 or span & (span - 1):
        raise InputError(f"span must be a power of two, got {span}")
    check_folder(out_dir, _source_paths(source))
    report(progress, 0.0, "reading the cloud")
    dims, crs = _read_source(source)
    n = int(dims[0].values.size)
    if n == 0:
        raise InputError("the cloud has no points",
                         path=source if isinstance(source, (str, os.PathLike)) else None)
    xyz = np.column_stack([d.values.astype(np.float64) * d.scale + d.offset for d in dims[:3]])
    lo, hi = xyz.min(axis=0), xyz.max(axis=0)
    centre = 0.5 * (lo + hi)
    half = 0.5 * float((hi - lo).max())
    half = half * (1 + 1e-9) + max(d.scale for d in dims[:3]) if half > 0 else 1.0
    cube = np.concatenate([centre - half, centre + half])
    report(progress, 0.15, "building the octree")
    keys, counts, order = _fusion.ept_octree(np.ascontiguousarray(xyz), tuple(cube[:3]),
                                             2.0 * half, span=span, max_points=max_points)
    keys = keys.reshape(-1, 4)
    record = np.dtype([(d.name, d.dtype) for d in dims])
    records = np.empty(n, dtype=record)
    for d in dims:
        records[d.name] = d.values
    records = records[order]
    info = {
        "version": EPT_VERSION,
        "dataType": "binary",
        "hierarchyType": "json",
        "points": n,
        "span": span,
        "bounds": [float(v) for v in cube],
        "boundsConforming": [float(v) for v in np.concatenate([lo, hi])],
        "schema": [d.schema() for d in dims],
        "srs": _srs(crs),
    }
    hierarchy: dict[str, int] = {}
    tile_progress = scaled(progress, 0.3, 1.0)
    with atomic_dir(out_dir) as tmp:
        (tmp / "ept-data").mkdir()
        (tmp / "ept-hierarchy").mkdir()
        start = 0
        for k, (key, count) in enumerate(zip(keys, counts, strict=True)):
            name = "-".join(str(int(v)) for v in key)
            records[start:start + int(count)].tofile(tmp / "ept-data" / f"{name}.bin")
            hierarchy[name] = int(count)
            start += int(count)
            report(tile_progress, (k + 1) / len(keys), "writing tiles")
        (tmp / "ept-hierarchy" / "0-0-0-0.json").write_text(json.dumps(hierarchy))
        (tmp / "ept.json").write_text(json.dumps(info, indent=1))
    return EptSummary(out_dir / "ept.json", n, len(hierarchy), int(counts.max()),
                      info["bounds"], [d.name for d in dims])


# --------------------------------------------------------------------------- reading

def _hierarchy(root: Path, key: str = "0-0-0-0") -> dict[str, int]:
    path = root / "ept-hierarchy" / f"{key}.json"
    try:
        nodes = json.loads(path.read_text())
    except (OSError, ValueError) as e:
        raise FormatError(f"unreadable EPT hierarchy ({e})", path=path,
                          fix="rewrite the EPT dataset") from None
    out: dict[str, int] = {}
    for k, count in nodes.items():
        if count == -1 and k != key:
            out.update(_hierarchy(root, k))
        elif count >= 0:
            out[k] = int(count)
    return out


def _open_binary_ept(path: str | os.PathLike[str]) -> tuple[Path, dict[str, Any], np.dtype]:
    """The dataset folder, its ``ept.json`` and the point record type of a binary EPT dataset
    (its folder or ``ept.json``); a one-line :class:`FormatError` for anything else."""
    path = Path(path)
    root = path.parent if path.name == "ept.json" else path
    try:
        info = json.loads((root / "ept.json").read_text())
    except (OSError, ValueError) as e:
        raise FormatError(f"not an EPT dataset ({e})", path=root,
                          fix="give a folder holding ept.json") from None
    if info.get("dataType") != "binary":
        raise FormatError(f"EPT dataType {info.get('dataType')!r} is not supported here",
                          path=root / "ept.json", fix="write the dataset with thermogis export-ept")
    kinds = {"signed": "i", "unsigned": "u", "float": "f"}
    record = np.dtype([(s["name"], f"<{kinds[s['type']]}{s['size']}") for s in info["schema"]])
    return root, info, record


def dimension_values(path: str | os.PathLike[str], name: str) -> np.ndarray | None:
    """All values of one dimension of a binary EPT dataset (None when it has no such dimension),
    read tile by tile so that memory holds that one column only (X/Y/Z scaled to CRS units)."""
    root, info, record = _open_binary_ept(path)
    entry = next((s for s in info["schema"] if s.get("name") == name), None)
    if entry is None:
        return None
    parts = []
    for key, count in sorted(_hierarchy(root).items(),
                             key=lambda kv: tuple(int(v) for v in kv[0].split("-"))):
        if count:
            tile = np.memmap(root / "ept-data" / f"{key}.bin", dtype=record, mode="r",
                             shape=(count,))
            parts.append(np.array(tile[name]))
            del tile
    v = np.concatenate(parts) if parts else np.empty(0, dtype=record[name])
    if "scale" in entry:
        v = v.astype(np.float64) * entry["scale"] + entry.get("offset", 0.0)
    return v


def read_ept(path: str | os.PathLike[str]) -> EptData:
    """Read a binary EPT dataset (folder or its ``ept.json``) back into arrays.

    Points come node by node in hierarchy-key order; X, Y and Z are scaled to CRS units.
    """
    root, info, record = _open_binary_ept(path)
    hierarchy = _hierarchy(root)
    parts = []
    for key in sorted(hierarchy, key=lambda k: tuple(int(v) for v in k.split("-"))):
        tile = np.fromfile(root / "ept-data" / f"{key}.bin", dtype=record)
        if tile.size != hierarchy[key]:
            raise FormatError(f"tile {key} has {tile.size} points, the hierarchy says "
                              f"{hierarchy[key]}", path=root, fix="rewrite the EPT dataset")
        parts.append(tile)
    records = np.concatenate(parts) if parts else np.empty(0, dtype=record)
    dims: dict[str, np.ndarray] = {}
    for s in info["schema"]:
        v = records[s["name"]]
        if "scale" in s:
            v = v.astype(np.float64) * s["scale"] + s.get("offset", 0.0)
        dims[s["name"]] = v
    crs = None
    wkt = info.get("srs", {}).get("wkt")
    if wkt:
        import pyproj

        crs = pyproj.CRS.from_wkt(wkt)
    return EptData(dims, crs, info, hierarchy)
