"""Agisoft Metashape camera XML (File > Export > Export Cameras > Agisoft XML) importer.

Structure: ``document/chunk`` with ``sensors/sensor`` (type, resolution, ``calibration`` with f,
cx, cy, b1, b2, k1…k4, p1…p4; the ``class="adjusted"`` one wins), ``components/component``
(optional ``transform``: component → chunk), ``cameras/camera`` (``transform``: 4×4 camera →
component, row-major; no transform = not aligned, skipped), and the chunk ``transform``
(rotation, translation, scale: chunk → world) and ``reference`` (the CRS as WKT). For a
georeferenced chunk the world is geocentric (ECEF); the cameras are then moved into a projected
CRS (the chunk's, or the UTM zone of the survey) by a similarity fitted to the exactly projected
camera centres (its residual is the map projection's non-linearity over the survey, reported).
Conversions: :mod:`thermogis.camera.conventions` (``metashape_*``).
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
from pyproj import CRS, Transformer

from ..camera import conventions as cv
from ..cameras import CameraSet, ImageEntry, Sensor
from ..errors import FormatError, InputError
from .exif import IMAGE_SUFFIXES
from .model import PoseModel, image_path_for, localize


def _nums(text: str | None, n: int, what: str) -> np.ndarray:
    try:
        a = np.array([float(v) for v in (text or "").split()])
    except ValueError:
        a = np.zeros(0)
    if a.size != n:
        raise FormatError(f"{what} needs {n} numbers", fix="export the cameras again")
    return a


def _calibration(sensor: ET.Element) -> ET.Element | None:
    cals = sensor.findall("calibration")
    for c in cals:
        if c.get("class") == "adjusted":
            return c
    return cals[0] if cals else None


def _sensor(el: ET.Element) -> Sensor:
    label = el.get("label", el.get("id", ""))
    kind = el.get("type", "frame")
    if kind != "frame":
        raise FormatError(f"Metashape sensor {label!r} has type {kind!r}; only 'frame' "
                          "(perspective) sensors are supported", fix="use frame cameras")
    cal = _calibration(el)
    res = cal.find("resolution") if cal is not None else None
    if res is None:
        res = el.find("resolution")
    if res is None or cal is None or cal.find("f") is None:
        raise FormatError(f"Metashape sensor {label!r} has no calibration",
                          fix="align the photos (or calibrate the camera) before exporting")
    vals = {t: float(cal.findtext(t, "0") or 0) for t in
            ("f", "cx", "cy", "b1", "b2", "k1", "k2", "k3", "k4", "p1", "p2", "p3", "p4")}
    return cv.metashape_sensor(int(res.get("width", 0)), int(res.get("height", 0)), label=label,
                               **vals)


def _similarity(el: ET.Element | None) -> tuple[np.ndarray, np.ndarray, float] | None:
    if el is None:
        return None
    rot, tr, sc = el.find("rotation"), el.find("translation"), el.find("scale")
    if rot is None and tr is None and sc is None:
        return None
    R = _nums(rot.text, 9, "transform rotation").reshape(3, 3) if rot is not None else np.eye(3)
    t = _nums(tr.text, 3, "transform translation") if tr is not None else np.zeros(3)
    s = float(sc.text) if sc is not None and sc.text else 1.0
    return R, t, s


def _image_name(label: str, images: Path | None) -> str:
    if Path(label).suffix.lower() in IMAGE_SUFFIXES:
        return Path(label).name
    if images is not None:
        for suf in IMAGE_SUFFIXES + tuple(s.upper() for s in IMAGE_SUFFIXES):
            if (images / f"{label}{suf}").exists():
                return f"{label}{suf}"
    return label


def import_metashape(path: str | os.PathLike[str], images: str | os.PathLike[str] | None = None,
                     crs: str | None = None) -> PoseModel:
    """Read a Metashape camera XML (first chunk) into our conventions."""
    from .georef import GeorefResult, apply_to_cameras, parse_crs, robust_similarity, utm_crs

    p = Path(path)
    try:
        root = ET.parse(p).getroot()
    except FileNotFoundError:
        raise InputError("no such file", path=p, fix="give the Metashape camera XML") from None
    except ET.ParseError as e:
        raise FormatError(f"not valid XML ({e})", path=p, fix="give the Metashape XML") from None
    chunk = root.find("chunk") if root.tag == "document" else None
    if chunk is None:
        raise FormatError("not a Metashape camera XML (<document><chunk>)", path=p,
                          fix="export with File > Export > Export Cameras (Agisoft XML)")
    img_dir = Path(images) if images is not None else None
    try:
        sensor_el = {s.get("id"): s for s in chunk.findall("sensors/sensor")}
        comps = {c.get("id"): _similarity(c.find("transform"))
                 for c in chunk.findall("components/component")}
        chunk_T = _similarity(chunk.find("transform"))
        sensors: dict[str, Sensor] = {}
        entries: list[ImageEntry] = []
        skipped: list[str] = []
        for cam in chunk.iter("camera"):
            label = cam.get("label", cam.get("id", ""))
            name = _image_name(label, img_dir)
            tr = cam.find("transform")
            if tr is None or not (tr.text or "").strip() or cam.get("enabled") == "false":
                skipped.append(name)
                continue
            sid = cam.get("sensor_id")
            if sid not in sensor_el:
                raise FormatError(f"camera {label!r} names unknown sensor {sid}",
                                  fix="export all sensors")
            sname = sensor_el[sid].get("label") or f"sensor{sid}"
            if sname not in sensors:
                sensors[sname] = _sensor(sensor_el[sid])
            T = _nums(tr.text, 16, f"camera {label!r} transform").reshape(4, 4)
            comp = comps.get(cam.get("component_id"))
            if comp is not None:
                Rc, tc, sc = comp
                A = np.eye(4)
                A[:3, :3] = sc * Rc
                A[:3, 3] = tc
                T = A @ T
            if chunk_T is not None:
                R, t = cv.metashape_pose(T, chunk_T[0], chunk_T[1], chunk_T[2])
            else:
                R, t = cv.metashape_pose(T)
            entries.append(ImageEntry(id=name, sensor=sname, path=image_path_for(name, images),
                                      R=R, t=t))
    except FormatError as e:
        raise FormatError(e.what, path=p, fix=e.fix) from None
    cams = CameraSet(sensors=sensors, images=entries)
    model = PoseModel(cams, skipped=skipped)
    ref = chunk.findtext("reference")
    ref_crs = None
    if ref and chunk_T is not None:
        try:
            ref_crs = CRS.from_wkt(ref) if ref.strip().upper().startswith(("GEOG", "PROJ", "COMP",
                                                                          "LOCAL", "GEOC")) \
                else CRS.from_user_input(ref)
        except Exception:  # noqa: BLE001 - pyproj's CRSError; an unknown CRS stays local
            ref_crs = None
    if (ref_crs is not None and ref is not None and not ref.strip().upper().startswith("LOCAL")
            and len(entries) >= 3):
        ecef = np.array([im.center for im in entries])
        geoc = CRS.from_epsg(4978)
        if crs is not None:
            target = parse_crs(crs)
        elif ref_crs.is_projected:
            target = ref_crs
        else:
            lon, lat, _ = Transformer.from_crs(geoc, CRS.from_epsg(4979), always_xy=True
                                               ).transform(*ecef.mean(0))
            target = utm_crs(lon, lat)
        x, y, z = Transformer.from_crs(geoc, target.to_3d(), always_xy=True).transform(
            ecef[:, 0], ecef[:, 1], ecef[:, 2])
        proj = np.column_stack([x, y, z])
        S, inl = robust_similarity(ecef, proj, threshold=np.inf)
        g = GeorefResult(S, target, np.zeros(3), [im.id for im in entries],
                         proj - S.apply(ecef), inl)
        model.cameras = apply_to_cameras(cams, g)
        model.cameras.offset = np.zeros(3)
        localize(model)
    return model
