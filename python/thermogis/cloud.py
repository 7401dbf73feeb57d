"""Point clouds: reading LAS/LAZ/PLY, writing LAS 1.4 with thermal extra bytes and a CRS.

LAS details (DESIGN.md "LAS / LAZ output", REFERENCE.md §2): LAS 1.4, point format 7 (RGB) or 8
(RGB + NIR), scale 0.001 m unless the input had its own, the CRS as an OGC WKT VLR with the
global-encoding WKT bit (laspy's ``add_crs``), every input dimension kept, thermal attributes as
extra bytes of one family (``thermal_*``), a Classification Lookup VLR and a Text Area
Description VLR with a JSON summary of the run.

What a read → write keeps (checked on every sample in ``shared/data/las`` by the tests):
every dimension (the legacy ``scan_angle_rank``, whole degrees, becomes the 1.4 ``scan_angle``
in 0.006° steps), every extra byte with its descriptor, every VLR and EVLR byte for byte,
except those the writer re-expresses or cannot keep:

* CRS records (GeoTIFF keys, WKT) → one OGC WKT VLR of the same CRS (unparseable keys stay;
  liblas's private WKT copy stays too, unless the caller replaced the CRS: then it goes);
* the Extra Bytes VLR → laspy's, describing the same extra bytes; lookup and summary → ours;
* waveforms (point formats 4, 5, 9, 10): the wave packet fields, descriptors (LASF_Spec
  100–354) and packets (EVLR 65535 or external ``.wdp``) are not kept, because the output is
  point format 7/8 (thermogis's format; laspy reads the fields but not the packets, and PDAL's
  readers.las refuses these formats outright: https://pdal.io/stages/readers.las.html); said
  in a warning and in the run summary (``dropped``);
* a COPC input's index (``copc`` VLR and hierarchy EVLR): the output is plain LAZ, and no COPC
  writer exists in laspy, so ``.copc.laz`` outputs are refused (:func:`check_output_path`).
"""

from __future__ import annotations

import copy
import json
import os
import struct
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .atomic import atomic_path, check_file
from .classes import CLASS_NAMES, lookup_name
from .errors import FormatError, InputError, OutputError, require_file

if TYPE_CHECKING:
    import laspy
    import pyproj

    from .classify.result import Classification
    from .fusion import FusionResult

NO_DATA = -9999.0

# name, numpy type, description (unit in the description, REFERENCE.md §2.2)
THERMAL_DIMS: tuple[tuple[str, str, str], ...] = (
    ("thermal_mean", "f4", "fused temperature [degC]"),
    ("thermal_sd", "f4", "SD of observations [K]"),
    ("thermal_count", "u2", "number of observations"),
    ("thermal_min", "f4", "min observation [degC]"),
    ("thermal_max", "f4", "max observation [degC]"),
    ("thermal_angle", "f4", "mean incidence angle [deg]"),
    ("thermal_range", "f4", "mean camera distance [m]"),
)


@dataclass
class Cloud:
    """A point cloud in a projected CRS (f64 coordinates) with its attributes.

    ``las`` keeps the source record when the cloud was read from LAS/LAZ, so that writing it
    back keeps every dimension and VLR; ``dims`` holds further per-point arrays (from PLY or
    added by the caller), written as extra bytes.
    """

    xyz: np.ndarray
    crs: pyproj.CRS | None = None
    rgb: np.ndarray | None = None
    classification: np.ndarray | None = None
    normals: np.ndarray | None = None
    dims: dict[str, np.ndarray] = field(default_factory=dict)
    las: laspy.LasData | None = None
    path: Path | None = None

    def __len__(self) -> int:
        return len(self.xyz)

    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper corners of the bounding box."""
        return self.xyz.min(axis=0), self.xyz.max(axis=0)


def _check_xyz(xyz: np.ndarray, path: Path | None) -> np.ndarray:
    xyz = np.ascontiguousarray(xyz, dtype=np.float64)
    if xyz.ndim != 2 or xyz.shape[1] != 3:
        raise InputError(f"coordinates must have shape (N, 3), got {xyz.shape}", path=path)
    if len(xyz) == 0:
        raise InputError("the cloud has no points", path=path, fix="give a non-empty cloud")
    if not np.all(np.isfinite(xyz)):
        bad = int((~np.isfinite(xyz).all(axis=1)).sum())
        raise InputError(f"{bad} points have NaN or infinite coordinates", path=path,
                         fix="remove them (e.g. with PDAL filters.range) and retry")
    return xyz


def parse_crs(crs: Any, option: str | None = None) -> pyproj.CRS | None:
    """``crs`` as a pyproj CRS (``None`` or ``""``: none); an unknown one is an InputError that
    names the ``option`` it came from."""
    if crs is None or crs == "":
        return None
    import pyproj

    if isinstance(crs, pyproj.CRS):
        return crs
    try:
        return pyproj.CRS.from_user_input(crs)
    except pyproj.exceptions.CRSError:
        where = f" ({option})" if option else ""
        raise InputError(f"unknown CRS {crs!r}{where}",
                         fix="give an EPSG code such as EPSG:25832") from None


def read_cloud(path: str | os.PathLike[str], crs: Any = None) -> Cloud:
    """Read a LAS/LAZ (laspy + lazrs) or PLY cloud.

    ``crs`` overrides (or supplies, for PLY) the coordinate reference system.

    Returns
    -------
    Cloud
        ``xyz`` (N×3 float64, CRS coordinates), ``crs`` (a pyproj CRS, or None), and the
        colours, classification, normals and other dimensions the file holds.

    Examples
    --------
    >>> import thermogis
    >>> cloud = thermogis.read_cloud("cloud.laz")
    >>> cloud.xyz.shape[1], cloud.xyz.dtype, cloud.crs.to_epsg()
    (3, dtype('float64'), 25832)
    """
    path = Path(path)
    require_file(path, what="a point-cloud file", fix="check the --cloud path")
    suffix = path.suffix.lower()
    if suffix in (".las", ".laz"):
        cloud = _read_las(path)
    elif suffix == ".ply":
        cloud = _read_ply_cloud(path)
    else:
        raise FormatError(f"unknown point-cloud format {suffix!r}", path=path,
                          fix="give a .las, .laz or .ply file")
    if crs is not None:
        cloud.crs = parse_crs(crs)
    return cloud


def las_read_errors() -> tuple[type[BaseException], ...]:
    """What laspy and its LAZ backend raise on a damaged or truncated file (lazrs raises a
    RuntimeError subclass of its own, e.g. "IoError: failed to fill whole buffer")."""
    import laspy

    errors: tuple[type[BaseException], ...] = (laspy.errors.LaspyException, OSError,
                                               ValueError, EOFError)
    try:
        import lazrs
    except ImportError:
        return errors
    return (*errors, lazrs.LazrsError)


def _read_las(path: Path) -> Cloud:
    import laspy

    try:
        las = laspy.read(path)
    except las_read_errors() as e:
        raise FormatError(f"not a readable LAS/LAZ file ({e})", path=path,
                          fix="check the file (e.g. with lasinfo) or re-export it") from None
    xyz = _check_xyz(las_xyz(las), path)
    try:
        crs = las.header.parse_crs(prefer_wkt=True)
    except Exception:  # noqa: BLE001 - an unparseable CRS is reported as absent
        crs = None
    names = set(las.point_format.dimension_names)
    rgb = None
    if {"red", "green", "blue"} <= names:
        rgb = np.empty((len(las.points), 3), np.uint16)
        for i, c in enumerate(("red", "green", "blue")):
            rgb[:, i] = las[c]
    normals = None
    for trio in (("normal_x", "normal_y", "normal_z"), ("nx", "ny", "nz")):
        if set(trio) <= names:
            normals = np.column_stack([np.asarray(las[n], dtype=np.float64) for n in trio])
    return Cloud(xyz=xyz, crs=crs, rgb=rgb, classification=np.asarray(las.classification,
                 dtype=np.uint8), normals=normals, las=las, path=path)


def las_xyz(las: laspy.LasData | laspy.ScaleAwarePointRecord) -> np.ndarray:
    """The coordinates of ``las`` (a LasData or a chunk's point record; N×3 float64): the
    stored integers × scale + offset, as laspy's ``las.x`` computes them (to the bit), written
    straight into one array (a third of the time of stacking ``las.x, las.y, las.z``)."""
    rec = las.points if hasattr(las, "header") else las
    raw = rec.array
    xyz = np.empty((len(raw), 3))
    for i, (name, scale, offset) in enumerate(zip("XYZ", rec.scales, rec.offsets, strict=True)):
        np.multiply(raw[name], scale, out=xyz[:, i])
        xyz[:, i] += offset
    return xyz


def _read_ply_cloud(path: Path) -> Cloud:
    from .ply import read_ply

    v, _ = read_ply(path)
    if not {"x", "y", "z"} <= set(v):
        raise FormatError("PLY vertices lack x, y, z", path=path, fix="re-export the cloud")
    xyz = _check_xyz(np.column_stack([v.pop("x"), v.pop("y"), v.pop("z")]), path)
    rgb = None
    if {"red", "green", "blue"} <= set(v):
        cols = [v.pop(c) for c in ("red", "green", "blue")]
        scale = 257 if cols[0].dtype == np.uint8 else 1
        rgb = (np.column_stack(cols).astype(np.uint32) * scale).astype(np.uint16)
    normals = None
    if {"nx", "ny", "nz"} <= set(v):
        normals = np.column_stack([v.pop(c) for c in ("nx", "ny", "nz")]).astype(np.float64)
    cls = v.pop("classification", None)
    return Cloud(xyz=xyz, rgb=rgb, normals=normals,
                 classification=None if cls is None else cls.astype(np.uint8), dims=v, path=path)


def read_mesh(path: str | os.PathLike[str]) -> tuple[np.ndarray, np.ndarray]:
    """Read a triangle mesh (PLY): vertices (N, 3) f64 and triangles (M, 3) u32."""
    from .ply import read_ply

    v, tris = read_ply(path)
    if tris is None or len(tris) == 0 or not {"x", "y", "z"} <= set(v):
        raise FormatError("no triangle faces found", path=path,
                          fix="give a PLY mesh with vertex x, y, z and faces")
    xyz = np.column_stack([v["x"], v["y"], v["z"]]).astype(np.float64)
    if int(tris.max()) >= len(xyz):
        raise FormatError("a face names a missing vertex", path=path, fix="re-export the mesh")
    return xyz, tris


def classification_lookup_vlr() -> laspy.VLR:
    """The LAS Classification Lookup VLR (LASF_Spec, record 0): 256 × {u8 class, char[15]}."""
    import laspy

    data = b"".join(struct.pack("<B15s", code, lookup_name(code).encode("ascii"))
                    for code in sorted(CLASS_NAMES))
    data += b"\0" * (256 * 16 - len(data))
    return laspy.VLR(user_id="LASF_Spec", record_id=0, description="Classification Lookup",
                     record_data=data)


def summary_vlr(summary: dict[str, Any]) -> laspy.VLR:
    """A Text Area Description VLR (LASF_Spec, record 3) with a JSON summary."""
    import laspy

    text = json.dumps(summary, sort_keys=True, default=str).encode("utf-8") + b"\0"
    return laspy.VLR(user_id="LASF_Spec", record_id=3, description="thermogis run summary",
                     record_data=text)


WAVEFORM_FORMATS = (4, 5, 9, 10)
"""Point formats with wave packets (ASPRS LAS 1.4 R15, point data record formats 4, 5, 9, 10)."""
SCAN_ANGLE_STEP = 0.006
"""Degrees per unit of the LAS 1.4 ``scan_angle`` (PDRF 6–10); PDRF 0–5 store whole degrees."""
LAS14_FORMAT = {0: 6, 1: 6, 2: 7, 3: 7, 4: 9, 5: 10}
"""The LAS 1.4 point format holding every dimension of a legacy one (ASPRS LAS 1.4 R15: 6 = 1 +
the 1.4 fields, 7 = 6 + RGB, 9 = 6 + wave packets, 10 = 7 + wave packets); 0 and 2 gain GPS time."""


def scan_angle_steps(rank: np.ndarray) -> np.ndarray:
    """The legacy ``scan_angle_rank`` (PDRF 0–5, whole degrees, i8) as the LAS 1.4 ``scan_angle``
    (PDRF 6–10, 0.006° steps, i16) (ASPRS LAS 1.4 R15, formats 0 and 6)."""
    return np.round(np.asarray(rank, dtype=np.float64) / SCAN_ANGLE_STEP).astype(np.int16)


def check_output_path(path: str | os.PathLike[str]) -> Path:
    """Refuse, before any work, an output the writer cannot make (by suffix)."""
    path = Path(path)
    if path.name.lower().endswith(".copc.laz"):
        raise OutputError("writing COPC is not supported (laspy, thermogis's LAS library, has "
                          "no COPC writer)", path=path,
                          fix="write .laz, then index it with PDAL writers.copc or untwine")
    if path.suffix.lower() not in (".las", ".laz"):
        raise OutputError(f"unknown output format {path.suffix!r}", path=path,
                          fix="write .las or .laz")
    return path


def _dropped_record(vlr: Any) -> bool:
    """Records the output cannot keep: COPC index, waveform descriptors and packets."""
    if vlr.user_id.rstrip("\0") == "copc":
        return True
    return vlr.user_id.rstrip("\0") == "LASF_Spec" and (
        100 <= vlr.record_id <= 354 or vlr.record_id == 65535)


def las_notes(cloud: Cloud) -> list[str]:
    """What writing ``cloud`` as LAS/LAZ will not keep, one sentence each (empty: everything)."""
    if cloud.las is None:
        return []
    header = cloud.las.header
    notes = []
    fmt = header.point_format.id
    if fmt in WAVEFORM_FORMATS:
        where = ("inside the file" if header.global_encoding.waveform_data_packets_internal
                 else "in an external .wdp file")
        notes.append(f"point format {fmt} carries waveforms (packets {where}); they are not "
                     f"kept: the output is point format {_target_format(fmt)} without wave "
                     "packet fields, descriptors or packets")
    records = list(header.vlrs) + list(cloud.las.evlrs or [])
    if any(v.user_id.rstrip("\0") == "copc" for v in records):
        notes.append("the COPC index (copc info VLR, hierarchy EVLR) is not kept: the output "
                     "is plain LAS/LAZ")
    if cloud.crs is not None and _crs_replaced(cloud) and any(map(_is_liblas_crs, records)):
        notes.append(f"the CRS is replaced by {cloud.crs.name!r}: liblas's copy of the file's "
                     "own CRS (liblas 2112) is not kept")
    return notes


def _is_liblas_crs(vlr: Any) -> bool:
    """liblas's private WKT copy of the CRS (user id ``liblas``, record 2112)."""
    return vlr.user_id.rstrip("\0") == "liblas" and vlr.record_id == 2112


def _crs_replaced(cloud: Cloud) -> bool:
    """The cloud's CRS is not the one its LAS file declares (given by the caller instead)."""
    if cloud.las is None or cloud.crs is None:
        return False
    try:
        own = cloud.las.header.parse_crs(prefer_wkt=True)
    except Exception:  # noqa: BLE001 - an unparseable CRS counts as absent, as in _read_las
        own = None
    return own is None or not own.equals(cloud.crs)


def _drop_evlrs(las: laspy.LasData, drop: Any) -> None:
    if las.evlrs is not None:
        from laspy.vlrs.vlrlist import VLRList

        las.evlrs = VLRList(v for v in las.evlrs if not drop(v))


def _target_format(fmt: int) -> int:
    return 8 if fmt in (8, 10) else 7


def _new_dims(las: laspy.LasData, params: list[laspy.ExtraBytesParams]
              ) -> list[laspy.ExtraBytesParams]:
    """Those of ``params`` whose name is not a dimension of ``las`` yet."""
    have = set(las.point_format.dimension_names)
    return [p for p in params if p.name not in have]


def _base_las(cloud: Cloud, add: list[laspy.ExtraBytesParams] | None = None) -> laspy.LasData:
    """A LAS 1.4 record set (PDRF 7, or 8 with NIR) holding every input dimension, and the extra
    dimensions ``add`` that it does not have yet (zero), built in one record."""
    import laspy

    add = add or []

    if cloud.las is not None:
        src = cloud.las
        fmt = src.header.point_format.id
        target = _target_format(fmt)
        if fmt != target or str(src.header.version) != "1.4":
            las = laspy.convert(src, point_format_id=target, file_version="1.4")
            if new := _new_dims(las, add):
                add_dims(las, new)
        else:
            # A new record: the writer changes VLRs and extra bytes, the source cloud stays as
            # read; the input's packed fields are copied whole into it.
            header = copy.deepcopy(src.header)
            las = laspy.LasData(header=header,
                                points=_extended(header, src.points.array, _new_dims(src, add)))
        if fmt < 6:  # laspy.convert leaves the 1.4 scan_angle at 0
            las.scan_angle = scan_angle_steps(src.scan_angle_rank)
        stale = _crs_replaced(cloud)
        drop = lambda v: _dropped_record(v) or (stale and _is_liblas_crs(v))  # noqa: E731
        las.vlrs = [v for v in las.vlrs if not drop(v)]
        _drop_evlrs(las, drop)
        las.header.global_encoding.waveform_data_packets_internal = False
        las.header.global_encoding.waveform_data_packets_external = False
        # Coordinates may have been changed (e.g. georeferenced); re-quantising unchanged ones
        # gives back the same integers.
        las.x, las.y, las.z = cloud.xyz[:, 0], cloud.xyz[:, 1], cloud.xyz[:, 2]
        return las
    header = laspy.LasHeader(point_format=7, version="1.4")
    header.scales = np.array([0.001, 0.001, 0.001])
    header.offsets = np.floor(cloud.xyz.min(axis=0))
    las = laspy.LasData(header)
    las.x, las.y, las.z = cloud.xyz[:, 0], cloud.xyz[:, 1], cloud.xyz[:, 2]
    if cloud.rgb is not None:
        las.red, las.green, las.blue = (cloud.rgb[:, k] for k in range(3))
    if cloud.classification is not None:
        las.classification = cloud.classification
    extra = [laspy.ExtraBytesParams(k, np.asarray(v).dtype) for k, v in cloud.dims.items()
             if np.asarray(v).ndim == 1]
    if cloud.normals is not None:
        extra += [laspy.ExtraBytesParams(n, "f4") for n in ("normal_x", "normal_y", "normal_z")]
    extra += [p for p in add if p.name not in {e.name for e in extra}]
    if extra := _new_dims(las, extra):
        add_dims(las, extra)
    standard = set(las.point_format.standard_dimension_names)
    for k, v in cloud.dims.items():
        if np.asarray(v).ndim == 1:
            if k in standard:  # e.g. a PLY's intensity: into the LAS dimension, if it fits
                _check_fits(k, np.asarray(v), np.asarray(las[k]).dtype, cloud.path)
            las[k] = v
    if cloud.normals is not None:
        for i, n in enumerate(("normal_x", "normal_y", "normal_z")):
            las[n] = cloud.normals[:, i].astype(np.float32)
    return las


def _check_fits(name: str, values: np.ndarray, dtype: np.dtype, path: Path | None) -> None:
    """Refuse values that the standard LAS dimension ``name`` of type ``dtype`` would change
    (numpy would wrap a negative intensity to 65 531, cut 3.7 to 3)."""
    if not np.issubdtype(dtype, np.integer) or values.size == 0:
        return
    info = np.iinfo(dtype)
    v = values.astype(np.float64)
    if np.isfinite(v).all() and (v == np.round(v)).all() and v.min() >= info.min \
            and v.max() <= info.max:
        return
    raise FormatError(f"the cloud's {name!r} values ({v.min():g} to {v.max():g}) do not fit "
                      f"LAS {name} ({np.dtype(dtype).name}, whole numbers "
                      f"{info.min}..{info.max})", path=path,
                      fix=f"rescale {name!r} to that range or rename the property so that it "
                          "is written as an extra byte")


def add_dims(las: laspy.LasData, params: list[laspy.ExtraBytesParams]) -> None:
    """Add the extra dimensions ``params`` to ``las`` (laspy's ``add_extra_dims``), copying the
    record's packed fields as one block per record: laspy copies dimension by dimension, each
    bit field on its own (3.8 s at 10 M points of PDRF 7 against 0.8-0.9 s here)."""
    las.points = _extended(las.header, las.points.array, params)


def _extended(header: laspy.LasHeader, old: np.ndarray, params: list[laspy.ExtraBytesParams]
              ) -> laspy.ScaleAwarePointRecord:
    """A new record of ``header``'s format plus the extra dimensions ``params`` (added to
    ``header``), holding the records ``old`` (the new dimensions zero)."""
    import laspy

    if params:
        header.add_extra_dims(params)
    new = laspy.ScaleAwarePointRecord.zeros(len(old), header=header)
    _copy_fields(old, new.array)
    return new


def _copy_fields(old: np.ndarray, new: np.ndarray) -> None:
    """Copy the point records ``old`` into the first fields of ``new`` (the same fields at the
    same offsets, extra bytes after them): as one block of bytes per record where the layout
    allows it, else field by field."""
    prefix = all(new.dtype.fields[k][:2] == old.dtype.fields[k][:2] for k in old.dtype.names)
    if prefix and old.flags.c_contiguous and new.flags.c_contiguous and len(old):
        size = old.dtype.itemsize
        new.view(np.uint8).reshape(len(new), -1)[:, :size] = \
            old.view(np.uint8).reshape(len(old), -1)
        return
    for name in old.dtype.names:
        new[name] = old[name]


def _thermal_params() -> list[laspy.ExtraBytesParams]:
    import laspy

    return [laspy.ExtraBytesParams(name, typ, description=desc,
                                   no_data=[0 if typ == "u2" else NO_DATA])
            for name, typ, desc in THERMAL_DIMS]


def _set_thermal(las: laspy.LasData, result: FusionResult) -> None:
    """Set the ``thermal_*`` extra bytes (which :func:`_output_las` has added) from ``result``."""
    count = np.minimum(result.count, np.iinfo(np.uint16).max).astype(np.uint16)
    las["thermal_count"] = count
    for name, arr in (("thermal_mean", result.mean), ("thermal_sd", result.sd),
                      ("thermal_min", result.min), ("thermal_max", result.max),
                      ("thermal_angle", result.angle), ("thermal_range", result.range)):
        las[name] = np.where(np.isfinite(arr), arr, NO_DATA).astype(np.float32)


def _extra_params(extra: dict[str, tuple[np.ndarray, str]]) -> list[laspy.ExtraBytesParams]:
    import laspy

    return [laspy.ExtraBytesParams(name, np.asarray(values).dtype, description=desc)
            for name, (values, desc) in extra.items()]


def _set_extra(las: laspy.LasData, extra: dict[str, tuple[np.ndarray, str]], n: int) -> None:
    for name, (values, _) in extra.items():
        if len(values) != n:
            raise ValueError(f"extra byte {name} does not belong to this cloud (sizes differ)")
    for name, (values, _) in extra.items():
        las[name] = np.asarray(values).astype(las[name].dtype)


def write_cloud(
    path: str | os.PathLike[str],
    cloud: Cloud,
    result: FusionResult | None = None,
    *,
    classified: Classification | None = None,
    summary: dict[str, Any] | None = None,
    extra_bytes: dict[str, tuple[np.ndarray, str]] | None = None,
) -> None:
    """Write ``cloud`` (and a fusion ``result``, a classification ``classified``) as LAS 1.4 /
    LAZ (by suffix), atomically.

    Refuses an existing file, the cloud's own input file (:func:`thermogis.atomic.check_file`)
    and ``.copc.laz`` outputs. What the output cannot keep (:func:`las_notes`) is warned about
    and listed in the summary as ``dropped``. ``extra_bytes`` (name → (values, description))
    adds further extra bytes of the values' type, or overwrites an existing dimension's values
    (``thermogis audit``'s ``building_id``, ``surface_id``, ``anomaly_id``).

    Returns
    -------
    None
        The file holds every input dimension plus the ``thermal_*`` extra bytes of ``result``
        (DESIGN.md "LAS / LAZ output") and the run summary VLR.

    Examples
    --------
    >>> import laspy, thermogis
    >>> cloud = thermogis.read_cloud("cloud.laz")
    >>> result = thermogis.fuse(cloud, thermogis.read_cameras("cameras.json"))
    >>> thermogis.write_cloud("fused.laz", cloud, result)
    >>> sorted(laspy.read("fused.laz").point_format.extra_dimension_names)[:4]
    ['thermal_angle', 'thermal_count', 'thermal_max', 'thermal_mean']
    """
    path = check_output_path(path)
    check_file(path, [cloud.path] if cloud.path is not None else [], suffixes=(".las", ".laz"))
    las = _output_las(cloud, result, classified=classified, summary=summary,
                      extra_bytes=extra_bytes)
    with atomic_path(path) as tmp:
        las.write(tmp, do_compress=path.suffix.lower() == ".laz")


def write_fused_chunks(path: str | os.PathLike[str], cloud_path: Path, result: FusionResult,
                       summary: dict[str, Any], chunk_size: int = 1_000_000) -> None:
    """:func:`write_cloud` of a LAS/LAZ input and its fusion ``result``, streamed: the input
    read and the output written ``chunk_size`` points at a time (laspy's chunk iterator and
    writer), in the input order, with the same dimensions, VLRs and summary."""
    write_chunks(path, cloud_path, summary, chunk_size, result=result)


def write_chunks(path: str | os.PathLike[str], cloud_path: Path, summary: dict[str, Any],
                 chunk_size: int = 1_000_000, *, result: FusionResult | None = None,
                 classified: Classification | None = None,
                 extra_bytes: dict[str, tuple[np.ndarray, str]] | None = None) -> None:
    """:func:`write_cloud` of a LAS/LAZ (COPC) or EPT input with its fusion ``result``, its
    classification ``classified`` and/or ``extra_bytes`` (name → (values per point, its
    description)), streamed ``chunk_size`` points at a time in the input order (an EPT's: its
    nodes in hierarchy-key order; see :func:`write_fused_chunks`)."""
    import dataclasses

    import laspy

    from .conversion.formats import open_source

    path = check_output_path(path)
    check_file(path, [cloud_path], suffixes=(".las", ".laz"))
    fused = ("mean", "sd", "count", "min", "max", "angle", "range")
    classes = ("classification", "component", "building_id", "class_confidence")
    sizes = [len(result.mean)] if result is not None else []
    sizes += [len(classified)] if classified is not None else []
    sizes += [len(v) for v, _ in (extra_bytes or {}).values()]
    source = open_source(Path(cloud_path))  # LAS/LAZ (COPC read as LAZ) or EPT, in order
    with atomic_path(path) as tmp:
        crs = source.crs
        writer = None
        start = 0
        try:
            for chunk in source.chunks(chunk_size):
                las = laspy.LasData(header=copy.deepcopy(source.header), points=chunk)
                part = Cloud(xyz=las_xyz(las), crs=crs, las=las,
                             path=cloud_path)
                stop = start + len(chunk)
                sub = None if result is None else dataclasses.replace(
                    result, **{k: getattr(result, k)[start:stop] for k in fused})
                cls = None if classified is None else dataclasses.replace(
                    classified, **{k: getattr(classified, k)[start:stop] for k in classes})
                extra = None if extra_bytes is None else {
                    k: (v[start:stop], d) for k, (v, d) in extra_bytes.items()}
                with warnings.catch_warnings():
                    if writer is not None:  # las_notes: warned of with the first chunk
                        warnings.simplefilter("ignore")
                    out = _output_las(part, sub, classified=cls, summary=summary,
                                      extra_bytes=extra)
                if writer is None:
                    writer = laspy.open(tmp, mode="w", header=out.header,
                                        do_compress=path.suffix.lower() == ".laz")
                writer.write_points(out.points)
                start = stop
        finally:
            if writer is not None:
                writer.close()
    if any(k != start for k in sizes):
        raise ValueError("the result does not belong to this cloud (sizes differ)")


def _output_las(cloud: Cloud, result: FusionResult | None = None, *,
                classified: Classification | None = None,
                summary: dict[str, Any] | None = None,
                extra_bytes: dict[str, tuple[np.ndarray, str]] | None = None) -> laspy.LasData:
    """The LAS 1.4 records :func:`write_cloud` writes (warning of what the output drops)."""
    if result is not None and len(result.mean) != len(cloud):
        raise ValueError("the fusion result does not belong to this cloud (sizes differ)")
    if classified is not None and len(classified) != len(cloud):
        raise ValueError("the classification does not belong to this cloud (sizes differ)")
    notes = las_notes(cloud)
    add = _thermal_params() if result is not None else []
    if classified is not None:
        from .classify.output import class_params

        add += class_params()
    if extra_bytes:
        add += _extra_params(extra_bytes)
    las = _base_las(cloud, add)  # one record with every output dimension
    if cloud.crs is not None:
        # add_crs replaces the CRS VLRs only; a CRS EVLR would make a second WKT record.
        _drop_evlrs(las, lambda v: v.user_id == "LASF_Projection")
        las.header.add_crs(cloud.crs)
    if result is not None:
        _set_thermal(las, result)
    if classified is not None:
        from .classify.output import set_classification

        set_classification(las, classified)
    if extra_bytes:
        _set_extra(las, extra_bytes, len(cloud))
    las.vlrs = [v for v in las.vlrs if not (v.user_id == "LASF_Spec" and v.record_id in (0, 3))]
    las.vlrs.append(classification_lookup_vlr())
    for note in notes:
        warnings.warn(f"{cloud.path}: {note}", stacklevel=3)
    if summary is not None:
        las.vlrs.append(summary_vlr({**summary, "dropped": notes} if notes else summary))
    las.header.generating_software = "thermogis"
    return las
