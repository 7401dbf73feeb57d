"""Point-cloud conversion: LAS / LAZ / PLY / EPT, CRS assignment and reprojection, cropping,
thinning and the LAS 1.4 upgrade, streamed chunk by chunk (``thermogis convert``).

What a conversion keeps: every dimension (the legacy ``scan_angle_rank`` becomes the 1.4
``scan_angle`` on an upgrade, :func:`thermogis.cloud.scan_angle_steps`), every extra byte, every
VLR and EVLR byte for byte, except what it re-expresses or cannot keep, each said in a note:

* a replaced CRS (``crs`` on a cloud with another one, or ``reproject``): one CRS record of the
  new CRS (WKT in LAS 1.4 / formats 6–10, GeoTIFF keys before), liblas's private copy dropped;
* the COPC index of a ``.copc.laz`` input (the output is plain LAZ; COPC is not written, see
  :func:`thermogis.cloud.check_output_path`);
* an earlier run summary (Text Area Description VLR) is replaced by this run's, which holds it
  as ``source_summary``;
* waveforms (formats 4, 5, 9, 10): the wave packet fields are kept (4 → 9, 5 → 10 on an
  upgrade) and so are packets stored in the file (LAS 1.3: the record after the points, which
  laspy does not read, copied byte for byte; LAS 1.4 and upgrades: the first EVLR), the
  header's pointer to them updated; packets in an external ``.wdp`` file are not copied (a note
  says so); PLY and EPT outputs carry the fields, not the packets.

Units: ``crop`` corners and the ``thin`` spacing are metres in the output CRS, converted to its
unit like ``fuse``'s lengths (:mod:`thermogis.units`): in a CRS in feet, 100 m is 328.08 ft, and
the box's corners are divided by the metres per foot; in a geographic CRS ``crop`` is in degrees
and ``thin`` is refused.
"""

from __future__ import annotations

import contextlib
import copy
import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..atomic import atomic_path, check_file, check_folder, output_run
from ..cloud import parse_crs
from ..errors import InputError, OutputError
from ..progress import ProgressCallback, report, scaled
from .crop import Polygons, as_polygons, box_mask, check_box, polygons_in
from .formats import Source, Writer, ept_root, kind_of, open_source, open_writer
from .reproject import Reprojection, horizontal_part, plan
from .thin import VoxelThinner

if TYPE_CHECKING:
    import laspy
    import pyproj

__all__ = ["ConversionSummary", "Polygons", "convert_cloud"]

DEFAULT_CHUNK_SIZE = 1_000_000
"""Points read, transformed and written at a time: about 190 bytes a point when reprojecting
(the benchmark: 19 MB for 100 000 points of format 3), so about 190 MB."""
LAS_VERSIONS = ("1.4",)


@dataclass
class ConversionSummary:
    """What :func:`convert_cloud` wrote."""

    path: Path
    kind: str
    points_in: int
    points_out: int
    chunks: int
    crs: str | None
    notes: list[str] = field(default_factory=list)


def _check_output(dst: Path, inputs: list[Path]) -> str:
    kind = kind_of(dst)
    if kind == "copc":
        from ..cloud import check_output_path

        check_output_path(dst)  # the one COPC refusal, with its how-to
    if kind == "unknown":
        raise OutputError(f"unknown output extension {dst.suffix!r}", path=dst,
                          fix="end the name in .las, .laz or .ply, or give a folder name "
                              "(no extension) for EPT")
    if kind == "ept":
        check_folder(ept_root(dst), inputs)
    else:
        check_file(dst, inputs, suffixes=(".las", ".laz", ".ply"))
    return kind


def _metres_per_unit(crs: pyproj.CRS | None) -> tuple[float, float, bool]:
    """Metres per horizontal and vertical unit, and whether the CRS is geographic."""
    if crs is None:
        return 1.0, 1.0, False
    if horizontal_part(crs).is_geographic:
        return 1.0, 1.0, True
    from ..units import axis_metres

    h, v = axis_metres(crs)
    return h, v, False


def _pow10(x: float) -> float:
    return float(10.0 ** np.floor(np.log10(x) + 1e-9))


def _rescale(header: laspy.LasHeader, source: Source, reprojection: Reprojection) -> bool:
    """Scales (same resolution in metres, rounded down to a power of ten) and offsets (the
    transformed centre of the input's bounds) for reprojected coordinates; False when the
    input's header has no usable bounds (the offsets are then still to be set)."""
    sh, sv, sgeo = _metres_per_unit(source.crs)
    th, tv, tgeo = _metres_per_unit(reprojection.crs)
    scales = np.asarray(source.header.scales, dtype=np.float64).copy()
    res_h = scales[0] * (111_320.0 if sgeo else sh)  # metres
    scales[:2] = 1e-7 if tgeo else _pow10(res_h / th)
    if reprojection.heights:
        scales[2] = _pow10(scales[2] * sv / tv)
    header.scales = scales
    if not _has_bounds(source.header):
        return False  # the first chunk gives the offsets (_Converter)
    lo, hi = np.asarray(source.header.mins), np.asarray(source.header.maxs)
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                        for z in (lo[2], hi[2])])
    cx, cy, cz = reprojection.apply(corners[:, 0], corners[:, 1], corners[:, 2], source.path)
    header.offsets = np.floor([cx.mean(), cy.mean(), cz.mean() if reprojection.heights
                               else header.offsets[2]])
    return True


def _has_bounds(header: laspy.LasHeader) -> bool:
    """Whether the header's bounding box is usable (some writers leave it zero)."""
    lo, hi = np.asarray(header.mins), np.asarray(header.maxs)
    return bool(np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.all(hi >= lo)
                and np.any(hi > lo))


def _is_crs_record(vlr: Any) -> bool:
    uid = vlr.user_id.rstrip("\0")
    return uid == "LASF_Projection" or (uid == "liblas" and vlr.record_id == 2112)


def _summary_text(records: list[Any]) -> str | None:
    for v in records:
        if v.user_id.rstrip("\0") == "LASF_Spec" and v.record_id == 3:
            data = bytes(getattr(v, "record_data", b"") or b"")
            return data.rstrip(b"\0").decode("utf-8", "replace")
    return None


def _target_header(source: Source, las_version: str | None, crs: pyproj.CRS | None,
                   crs_changed: bool, reprojection: Reprojection | None,
                   summary: dict[str, Any], notes: list[str]) -> laspy.LasHeader:
    import laspy
    from laspy.vlrs.vlrlist import VLRList

    from ..cloud import LAS14_FORMAT, WAVEFORM_FORMATS, summary_vlr

    header = copy.deepcopy(source.header)
    fmt = header.point_format.id
    if las_version == "1.4" and (str(header.version) != "1.4" or fmt < 6):
        target = LAS14_FORMAT.get(fmt, fmt)
        header.point_count = 0  # LasData(header) would allocate that many points
        header = laspy.convert(laspy.LasData(header), point_format_id=target,
                               file_version="1.4").header
        if fmt in (0, 2):
            notes.append(f"point format {fmt} has no GPS time; LAS 1.4 format {target} holds "
                         "one: gps_time is 0")
        if source.crs is not None and not crs_changed:
            crs_changed = True  # formats 6-10 take the CRS as OGC WKT only (LAS 1.4 R15)
            notes.append("the CRS records are re-expressed as one OGC WKT record (LAS 1.4 "
                         "formats 6–10 allow no GeoTIFF keys)")
        if fmt < 6:
            notes.append(f"upgraded LAS {source.header.version} format {fmt} → LAS 1.4 format "
                         f"{target}: scan_angle_rank (whole degrees) is now scan_angle "
                         "(0.006° steps)")
    records = list(header.vlrs) + list(header.evlrs or [])
    if any(v.user_id.rstrip("\0") == "copc" for v in records):
        notes.append("the COPC index (copc info VLR, hierarchy EVLR) is not kept: the output "
                     "is not COPC")
    if fmt in WAVEFORM_FORMATS and header.global_encoding.waveform_data_packets_external:
        notes.append(f"point format {fmt} refers to waveform packets in the external file "
                     f"{source.path.with_suffix('.wdp').name}; copy it beside the output "
                     "under the output's name (.wdp)")
    if source.waveform is not None and str(header.version) == "1.4":
        header.evlrs = VLRList([source.waveform, *(header.evlrs or [])])  # upgraded
    if header.evlrs and header.global_encoding.waveform_data_packets_internal:
        # the writer points the header at the first EVLR: the waveform packets go first
        header.evlrs = VLRList(sorted(header.evlrs, key=lambda v: v.record_id != 65535))
    previous = _summary_text(records)
    if previous is not None:
        try:
            summary["source_summary"] = json.loads(previous)
        except ValueError:
            summary["source_summary"] = previous

    def dropped(v: Any) -> bool:
        uid = v.user_id.rstrip("\0")
        return uid == "copc" or (uid == "LASF_Spec" and v.record_id == 3) or (
            crs_changed and _is_crs_record(v))

    header.vlrs = VLRList(v for v in header.vlrs if not dropped(v))
    if header.evlrs is not None:
        header.evlrs = VLRList(v for v in header.evlrs if not dropped(v))
    if crs_changed and crs is not None:
        try:
            header.add_crs(crs)
        except Exception as e:  # noqa: BLE001 - laspy's GeoTIFF keys cover EPSG codes only
            raise OutputError(f"the CRS {crs.name!r} cannot be written as LAS "
                              f"{header.version} GeoTIFF keys ({e})", path=source.path,
                              fix="add --las-version 1.4 (the CRS is then an OGC WKT record)"
                              ) from None
    if reprojection is not None and not _rescale(header, source, reprojection):
        notes.append("the input's header has no bounds: the offsets come from the first "
                     "points")
    header.vlrs.append(summary_vlr(summary))
    header.generating_software = "thermogis"
    return header


class _Converter:
    """Per chunk: reproject, crop, thin, re-express in the target format."""

    def __init__(self, source: Source, header: laspy.LasHeader,
                 reprojection: Reprojection | None, box: tuple[float, ...] | None,
                 polygons: Polygons | None, thinner: VoxelThinner | None) -> None:
        self.source, self.header = source, header
        self.reprojection, self.box, self.polygons, self.thinner = (reprojection, box, polygons,
                                                                    thinner)
        self.same_format = source.header.point_format.dtype() == header.point_format.dtype()
        self.legacy = source.header.point_format.id < 6 <= header.point_format.id
        self.filters = any(v is not None for v in (reprojection, box, polygons, thinner))
        self.offsets_pending = False  # set by _convert: the first chunk gives the offsets

    def __call__(self, rec: laspy.ScaleAwarePointRecord) -> laspy.ScaleAwarePointRecord:
        import laspy

        from ..cloud import scan_angle_steps

        if not self.filters:  # a pure format change: the records as they are, no copy
            array = rec.array
            mask = None
        else:
            x, y, z = (np.asarray(rec[a], dtype=np.float64) for a in "xyz")
            if self.reprojection is not None:
                x, y, z = self.reprojection.apply(x, y, z, self.source.path)
            mask = np.ones(len(x), dtype=bool)
            if self.box is not None:
                mask &= box_mask(self.box, x, y)  # type: ignore[arg-type]
            if self.polygons is not None:
                mask &= self.polygons.contains(x, y)
            if self.thinner is not None:
                idx = np.flatnonzero(mask)
                mask[idx] = self.thinner.keep(np.column_stack([x[idx], y[idx], z[idx]]))
            # every chunk is a fresh array (the sources never hand one out twice): kept whole,
            # it is re-used, not copied
            array = rec.array if mask.all() else rec.array[mask]
        if self.same_format:
            out = laspy.ScaleAwarePointRecord(array, self.header.point_format,
                                              self.header.scales, self.header.offsets)
        else:
            src = laspy.PackedPointRecord(array, self.source.header.point_format)
            out = laspy.ScaleAwarePointRecord.zeros(len(array), header=self.header)
            out.copy_fields_from(src)
            if self.legacy:
                out["scan_angle"] = scan_angle_steps(src["scan_angle_rank"])
        if self.reprojection is not None and mask is not None:
            if self.offsets_pending and len(x):
                self.header.offsets = np.floor([x.min(), y.min(), z.min()])
                out = laspy.ScaleAwarePointRecord(out.array, self.header.point_format,
                                                  self.header.scales, self.header.offsets)
                self.offsets_pending = False
            scales, offsets = self.header.scales, self.header.offsets
            for k, (axis, v) in enumerate(zip("XYZ", (x, y, z), strict=True)):
                raw = np.round((v[mask] - offsets[k]) / scales[k])
                if raw.size and np.abs(raw).max() >= 2**31:
                    raise InputError(f"reprojected {axis.lower()} coordinates do not fit LAS "
                                     f"integers at scale {scales[k]:g}", path=self.source.path,
                                     fix="crop the cloud first, or choose another target CRS")
                out[axis] = raw.astype(np.int32)
        return out


def convert_cloud(
    src: str | os.PathLike[str],
    dst: str | os.PathLike[str],
    *,
    crs: Any = None,
    reproject: Any = None,
    crop: tuple[float, float, float, float] | None = None,
    crop_polygon: str | os.PathLike[str] | Polygons | None = None,
    thin: float | None = None,
    las_version: str | None = None,
    chunk_size: int = DEFAULT_CHUNK_SIZE,
    progress: ProgressCallback | None = None,
) -> ConversionSummary:
    """Convert a point cloud between LAS, LAZ, PLY and EPT, streamed ``chunk_size`` points at a
    time (EPT output and PLY input hold the cloud in memory; see :mod:`thermogis.conversion`).

    Parameters
    ----------
    src, dst
        ``.las``/``.laz``/``.ply`` files or EPT folders (``ept.json`` or a name without an
        extension); the format of ``dst`` follows its name. ``dst`` must not exist (inside an
        output run with ``overwrite``, an existing file may be replaced) and is never ``src``.
    crs
        The CRS the coordinates are in: assigns one to a cloud without, or replaces (repairs) a
        wrong one; coordinates are not changed.
    reproject
        Transform the coordinates to this CRS (pyproj; refused where PROJ lacks the grid).
    crop
        Keep points with xmin ≤ x ≤ xmax and ymin ≤ y ≤ ymax (metres in the output CRS,
        converted to its unit; degrees in a geographic CRS).
    crop_polygon
        Keep points inside these polygons (a GeoPackage/Shapefile path or :class:`Polygons`),
        reprojected into the output CRS.
    thin
        Keep the first point of every cube of this side (metres, converted).
    las_version
        ``"1.4"``: upgrade LAS 1.0–1.3 and formats 0–5 to LAS 1.4 formats 6–10.
    chunk_size
        Points per chunk (memory).
    progress
        Optional callback ``(fraction, message)``; returning ``False`` cancels and leaves
        nothing behind.

    Returns
    -------
    ConversionSummary
        Output path and kind, points read and written, chunks, the output CRS and the notes
        (what was re-expressed or not kept).

    Examples
    --------
    >>> import thermogis
    >>> s = thermogis.convert_cloud("cloud.laz", "thinned.laz", thin=0.5, las_version="1.4")
    >>> 0 < s.points_out <= s.points_in
    True
    """
    src, dst = Path(src), Path(dst)
    if chunk_size < 1:
        raise InputError(f"the chunk size must be at least 1, got {chunk_size}",
                         fix="give a positive number of points")
    if las_version not in (None, *LAS_VERSIONS):
        raise InputError(f"unknown LAS version {las_version!r}", fix="give 1.4")
    assigned = parse_crs(crs, "--crs")
    target = parse_crs(reproject, "--reproject")
    if crop is not None:
        crop = check_box(crop)
    if crop is not None and crop_polygon is not None:
        raise InputError("give a crop box or a crop polygon, not both",
                         fix="use --crop or --crop-polygon")
    thinning = None if thin is None else float(thin)
    if thinning is not None and not (np.isfinite(thinning) and thinning > 0):
        raise InputError(f"the thinning spacing must be > 0 metres, got {thin}",
                         fix="give --thin a positive number of metres")
    inputs = [src] + ([Path(crop_polygon)] if isinstance(crop_polygon, (str, os.PathLike))
                      else [])
    with output_run():
        kind = _check_output(dst, inputs)
        source = open_source(src)
        return _convert(source, dst, kind, assigned, target, crop, crop_polygon, thinning,
                        las_version, chunk_size, progress)


def _convert(source: Source, dst: Path, kind: str, assigned: pyproj.CRS | None,
             target: pyproj.CRS | None, crop: tuple[float, float, float, float] | None,
             crop_polygon: Any, thinning: float | None, las_version: str | None,
             chunk_size: int, progress: ProgressCallback | None) -> ConversionSummary:
    notes: list[str] = []
    crs = source.crs
    crs_changed = False
    if assigned is not None:
        if crs is None:
            notes.append(f"the CRS {assigned.name!r} is assigned (the input had none)")
            crs, crs_changed = assigned, True
        elif not crs.equals(assigned):
            notes.append(f"the input's CRS {crs.name!r} is replaced by {assigned.name!r} "
                         "(coordinates unchanged)")
            crs, crs_changed = assigned, True
    reprojection = None
    if target is not None:
        reprojection = plan(crs, target, source.path)
        notes += reprojection.notes
        crs, crs_changed = reprojection.crs, True
    h_m, v_m, geographic = _metres_per_unit(crs)
    box = None
    if crop is not None:
        box = crop if geographic else tuple(v / h_m for v in crop)
    polygons = None
    if crop_polygon is not None:
        polygons = polygons_in(as_polygons(crop_polygon), crs)
    thinner = None
    if thinning is not None:
        from ..units import axis_metres

        h, v = axis_metres(crs, source.path)
        thinner = VoxelThinner((thinning / h, thinning / h, thinning / v))
    from .. import __version__

    summary: dict[str, Any] = {
        "software": f"thermogis {__version__}", "step": "convert",
        "inputs": {"cloud": str(source.path),
                   "crop_polygon": None if polygons is None or polygons.path is None
                   else str(polygons.path)},
        "crs": None if crs is None else crs.name,
        "reproject": None if target is None else target.name,
        "crop": None if crop is None else list(crop), "thin": thinning,
        "las_version": las_version}
    header = _target_header(source, las_version, crs, crs_changed, reprojection, summary,
                            notes)
    if kind != "las" and header.point_format.id in (4, 5, 9, 10):
        notes.append("the waveform packets are not carried into PLY/EPT (the wave packet "
                     "fields are)")
    convert = _Converter(source, header, reprojection, box, polygons, thinner)
    convert.offsets_pending = reprojection is not None and not _has_bounds(source.header)
    n_in = n_out = chunks = 0
    total = max(source.count, 1)
    reading = scaled(progress, 0.0, 0.8 if kind == "ept" else 1.0)
    report(progress, 0.0, "converting")
    target_path = ept_root(dst) if kind == "ept" else dst
    with (atomic_path(dst) if kind != "ept" else contextlib.nullcontext(target_path)) as tmp:
        waveform = source.waveform if str(header.version) == "1.3" else None
        writer = None  # opened on the first chunk, whose points may set the offsets

        def opened() -> Writer:
            return open_writer(kind, tmp, header, crs, scaled(progress, 0.8, 1.0), waveform)

        try:
            for rec in source.chunks(chunk_size):
                out = convert(rec)
                writer = writer or opened()
                writer.write(out)
                n_in += len(rec)
                n_out += len(out)
                chunks += 1
                report(reading, n_in / total, "converting")
            writer = writer or opened()
        except BaseException:
            if writer is not None:
                writer.abort()
            raise
        writer.close()
    report(progress, 1.0, "converted")
    return ConversionSummary(target_path / "ept.json" if kind == "ept" else dst, kind, n_in,
                             n_out, chunks, None if crs is None else crs.name, notes)
