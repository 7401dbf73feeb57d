"""Agisoft Metashape camera XML (File > Export > Export Cameras > Agisoft XML) importer.

Structure: ``document/chunk`` with ``sensors/sensor`` (type, resolution, ``calibration`` with f,
cx, cy, b1, b2, k1…k4, p1…p4; the ``class="adjusted"`` one wins), ``components/component``
(optional ``transform``), ``cameras/camera`` (``transform``: 4×4 camera → internal, row-major; no
transform = not aligned, skipped), the chunk ``transform`` (rotation, translation, scale) and
``reference`` (the chunk CRS as WKT; may be compound or ``LOCAL_CS``). The same layout sits in a
project's chunk ``doc.xml``.

Which transform takes a camera to the world (:func:`world_transforms`): Metashape ≥ 1.7 gives each
component its own internal → world transform and repeats the active component's as the chunk
transform (seen in a real Metashape 2.0.2 export, geograypher's ``composite_georef_cameras.xml``,
and a real 1.7 project doc.xml, issue 12: both transforms equal), so a component transform is
used alone, never composed with the chunk's; files without one (Metashape ≤ 1.6) use the chunk
transform. A component transform *relative* to the chunk (chunk · component) is accepted only
where the data prove it: a georeferenced chunk whose cameras land on the Earth's surface that way
and not the other.

For a georeferenced chunk the world is geocentric on the chunk CRS's own datum
(:mod:`.chunkcrs`); the cameras are moved into a projected CRS (``crs``, else the chunk's, else the
UTM zone of the survey) by a similarity fitted to the exactly projected camera centres (its
residual is the map projection's non-linearity over the survey). Conversions:
:mod:`thermogis.camera.conventions` (``metashape_*``).
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from pyproj import CRS

from ..camera import conventions as cv
from ..cameras import CameraSet, ImageEntry, Sensor
from ..errors import FormatError, InputError
from .exif import IMAGE_SUFFIXES
from .model import PoseModel, image_path_for, localize

if TYPE_CHECKING:
    from .chunkcrs import ChunkFrame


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


def _image_name(label: str, images: Path | None, keep_folders: bool = False) -> str:
    """The image file a camera label names: its base name, or with ``keep_folders`` its path
    (labels such as ``nadir/102MEDIA/DJI_0002.JPG`` repeat base names across folders)."""
    if Path(label).suffix.lower() in IMAGE_SUFFIXES:
        return label.replace("\\", "/").lstrip("/") if keep_folders else Path(label).name
    if images is not None:
        for suf in IMAGE_SUFFIXES + tuple(s.upper() for s in IMAGE_SUFFIXES):
            if (images / f"{label}{suf}").exists():
                return f"{label}{suf}"
    return label


def _matrix(sim: tuple[np.ndarray, np.ndarray, float] | None) -> np.ndarray | None:
    if sim is None:
        return None
    R, t, sc = sim
    A = np.eye(4)
    A[:3, :3] = sc * R
    A[:3, 3] = t
    return A


def world_transforms(cams: list[tuple[str | None, np.ndarray]],
                     comps: dict[str | None, np.ndarray | None], chunk: np.ndarray | None,
                     georeferenced: Callable[[np.ndarray], bool]) -> list[np.ndarray]:
    """Camera → world 4×4 of each ``(component id, camera → internal)`` (see module doc).

    ``georeferenced`` tells whether camera centres (N, 3) lie on the Earth's surface; it decides
    only between a full and a chunk-relative component transform.
    """
    full, relative = [], []
    for cid, T in cams:
        A = comps.get(cid)
        if A is None:
            A = chunk if chunk is not None else np.eye(4)
        full.append(A @ T)
        relative.append((chunk @ A @ T) if chunk is not None and comps.get(cid) is not None
                        else A @ T)
    if all(np.allclose(f, r) for f, r in zip(full, relative, strict=True)) or not full:
        return full

    def centres(ts: list[np.ndarray]) -> np.ndarray:
        return np.array([t[:3, 3] for t in ts])

    if not georeferenced(centres(full)) and georeferenced(centres(relative)):
        return relative
    return full


def import_metashape(path: str | os.PathLike[str], images: str | os.PathLike[str] | None = None,
                     crs: str | None = None) -> PoseModel:
    """Read a Metashape camera XML (first chunk) into our conventions.

    ``crs``: the projected CRS to write (default: the chunk's if projected, else UTM). A file
    whose cameras are geocentric but that names no chunk CRS is refused unless ``crs`` is given;
    it is then taken as the chunk's CRS too (its datum's geocentric frame), with a warning.
    """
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
    try:
        return _import_chunk(chunk, Path(images) if images is not None else None, images, crs)
    except FormatError as e:
        raise FormatError(e.what, path=p, fix=e.fix) from None


def _import_chunk(chunk: ET.Element, img_dir: Path | None,
                  images: str | os.PathLike[str] | None, crs: str | None) -> PoseModel:
    from .chunkcrs import ChunkFrame, parse_chunk_crs, translation_is_geocentric
    from .georef import parse_crs

    sensor_el = {s.get("id"): s for s in chunk.findall("sensors/sensor")}
    comps = {c.get("id"): _matrix(_similarity(c.find("transform")))
             for c in chunk.findall("components/component")}
    chunk_T = _matrix(_similarity(chunk.find("transform")))
    sensors: dict[str, Sensor] = {}
    posed: list[tuple[str, str, str | None, np.ndarray]] = []
    skipped: list[str] = []
    labels = [c.get("label", c.get("id", "")) for c in chunk.iter("camera")]
    bases = [_image_name(lb, img_dir) for lb in labels]
    keep = len(set(bases)) < len(bases)  # the same file name in several folders
    for cam in chunk.iter("camera"):
        label = cam.get("label", cam.get("id", ""))
        name = _image_name(label, img_dir, keep)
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
        posed.append((name, sname, cam.get("component_id"), T))

    warnings: list[str] = []
    ref_text = chunk.findtext("reference") or ""
    ref_crs = parse_chunk_crs(ref_text)
    given = parse_crs(crs) if crs is not None else None
    frame = ChunkFrame(ref_crs) if ref_crs is not None else None
    probe = frame or ChunkFrame(given or CRS.from_epsg(4326))
    transforms = [t for t in (chunk_T, *comps.values()) if t is not None]
    geocentric_file = any(translation_is_geocentric(t[:3, 3]) for t in transforms)
    worlds = world_transforms([(c, T) for _, _, c, T in posed], comps, chunk_T,
                              probe.on_surface if geocentric_file else lambda _c: False)
    centres = np.array([w[:3, 3] for w in worlds]).reshape(-1, 3)
    on_earth = geocentric_file and len(centres) > 0 and probe.on_surface(centres)
    if frame is None and on_earth:
        if given is None:
            raise FormatError("the camera positions are geocentric (Earth-centred) but the file "
                              "names no coordinate system (no chunk <reference>, or a local one)",
                              fix="export the cameras with the chunk's coordinate system, or "
                                  "give --crs with the chunk's coordinate system")
        frame = ChunkFrame(given)
        warnings.append(f"the file names no coordinate system: its geocentric positions are "
                        f"taken on the datum of --crs ({given.name})")
    elif frame is not None and not on_earth and len(centres):
        if geocentric_file:
            raise FormatError(f"the transforms put the cameras "
                              f"{np.abs(probe.heights(centres)).max() / 1000:.0f} km from the "
                              "Earth's surface, whether the component transform is taken alone "
                              "or after the chunk's",
                              fix="export the cameras again from the georeferenced chunk")
        warnings.append(f"the chunk names {frame.crs.name!r} but is not georeferenced: cameras "
                        "written in its local frame, without a CRS")
        frame = None
    entries = []
    for (name, sname, _c, _T), W in zip(posed, worlds, strict=True):
        R, t = cv.metashape_pose(W)
        entries.append(ImageEntry(id=name, sensor=sname, path=image_path_for(name, images),
                                  R=R, t=t))
    cams = CameraSet(sensors=sensors, images=entries)
    model = PoseModel(cams, skipped=skipped, warnings=warnings)
    if frame is not None and on_earth:
        model.cameras = _to_projected(cams, frame, given)
        model.warnings.extend(frame.notes)
        localize(model)
    return model


def _to_projected(cams: CameraSet, frame: ChunkFrame, given: CRS | None) -> CameraSet:
    """The cameras moved from the chunk's geocentric frame into a projected CRS (module doc)."""
    from .chunkcrs import horizontal, unbound
    from .georef import GeorefResult, apply_to_cameras, robust_similarity, umeyama, utm_crs

    ecef = np.array([im.center for im in cams.images])
    if given is not None:
        target = given
    elif horizontal(frame.crs).is_projected:
        target = unbound(frame.crs)
    else:
        target = utm_crs(*frame.lonlat(ecef))
    proj = frame.to(target, ecef)
    if frame.notes and target.is_compound:  # no geoid model: ellipsoidal heights, so say so
        target = unbound(horizontal(target))
        proj = frame.to(target, ecef)
    if len(ecef) >= 3:
        S, inl = robust_similarity(ecef, proj, threshold=np.inf)
    else:  # one or two cameras: a local tangent frame from three nearby probe points
        probe = ecef[0] + np.array([[0.0, 0.0, 0.0], [100.0, 0.0, 0.0], [0.0, 100.0, 0.0],
                                    [0.0, 0.0, 100.0]])
        S = umeyama(probe, frame.to(target, probe))
        inl = np.ones(len(ecef), dtype=bool)
    g = GeorefResult(S, target, np.zeros(3), [im.id for im in cams.images],
                     proj - S.apply(ecef), inl)
    out = apply_to_cameras(cams, g)
    out.offset = np.zeros(3)
    return out
