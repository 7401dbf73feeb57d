"""ContextCapture / iTwin Capture Modeler BlocksExchange XML importer (and a small writer).

Structure (BlocksExchange v2/v3): ``SpatialReferenceSystems/SRS`` (Id, Definition), ``Block``
with ``SRSId``, ``Photogroups/Photogroup`` (ImageDimensions, CameraModelType, FocalLengthPixels or
FocalLength + SensorSize in mm, PrincipalPoint, Distortion K1 K2 K3 P1 P2, AspectRatio, Skew,
CameraOrientation) holding ``Photo`` (Id, ImagePath, Pose: Rotation M_00…M_22 or
Omega/Phi/Kappa, Center) and ``TiePoints``. Photos without a pose were not registered and are
skipped. Conversions: :mod:`thermogis.camera.conventions` (``contextcapture_*``).
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
from pyproj import CRS
from pyproj.exceptions import CRSError

from ..atomic import atomic_path
from ..camera import conventions as cv
from ..cameras import CameraSet, ImageEntry, Sensor
from ..errors import FormatError, InputError
from .model import PoseModel, image_path_for, localize


def _f(el: ET.Element | None, tag: str, default: float | None = None) -> float:
    node = el.find(tag) if el is not None else None
    if node is None or node.text is None or not node.text.strip():
        if default is None:
            raise FormatError(f"missing <{tag}>", fix="export the block as BlocksExchange XML")
        return default
    try:
        return float(node.text)
    except ValueError:
        raise FormatError(f"<{tag}> is not a number ({node.text!r})",
                          fix="export the block again") from None


def _name(path: str) -> str:
    return path.replace("\\", "/").rsplit("/", 1)[-1]


def block_crs(definition: str) -> tuple[str | None, list[str]]:
    """The CRS to write for a block SRS ``Definition``, and warnings.

    Projected SRSs (``EPSG:32632``, WKT, ``EPSG:2056+5728``) are kept as written; a local
    East-North-Up frame (``ENU:lat,lon``, which ContextCapture writes for ENU blocks) has no CRS
    code: the cameras stay in it, local, with a warning. A geographic SRS (centres in degrees)
    is refused: its coordinates are not metres.
    """
    from .chunkcrs import horizontal

    d = definition.strip()
    if not d:
        return None, []
    if d.upper().startswith("ENU:"):
        return None, [f"the block is in a local East-North-Up frame ({d}): cameras written in "
                      "it without a CRS — export the block in a projected SRS to georeference"]
    try:
        crs = CRS.from_user_input(d)
    except CRSError:
        raise FormatError(f"the block's SRS {d[:80]!r} cannot be read",
                          fix="export the block in a projected SRS given as EPSG:code") from None
    if not horizontal(crs).is_projected:
        raise FormatError(f"the block's SRS {crs.name!r} is not projected (its coordinates are "
                          "not metres)", fix="export the block in a projected SRS such as the "
                          "survey's UTM zone, or in a local ENU frame")
    return d, []


def import_contextcapture(path: str | os.PathLike[str],
                          images: str | os.PathLike[str] | None = None) -> PoseModel:
    """Read a BlocksExchange XML file (first block) into our conventions."""
    p = Path(path)
    try:
        root = ET.parse(p).getroot()
    except FileNotFoundError:
        raise InputError("no such file", path=p, fix="give the BlocksExchange XML") from None
    except ET.ParseError as e:
        raise FormatError(f"not valid XML ({e})", path=p,
                          fix="give the BlocksExchange XML") from None
    if root.tag != "BlocksExchange":
        raise FormatError(f"root element is <{root.tag}>, not <BlocksExchange>", path=p,
                          fix="export from ContextCapture: Block > Export > BlocksExchange XML")
    block = root.find("Block")
    if block is None:
        raise FormatError("no <Block>", path=p, fix="export a block with photos")
    srs = {s.findtext("Id", ""): s.findtext("Definition", "") for s in
           root.findall("SpatialReferenceSystems/SRS")}
    try:
        crs, warnings = block_crs(srs.get(block.findtext("SRSId", ""), "") or "")
    except FormatError as e:
        raise FormatError(e.what, path=p, fix=e.fix) from None
    sensors: dict[str, Sensor] = {}
    entries: list[ImageEntry] = []
    index: dict[str, int] = {}
    skipped: list[str] = []
    try:
        for g, pg in enumerate(block.findall("Photogroups/Photogroup")):
            gname = pg.findtext("Name") or f"photogroup{g}"
            w = int(_f(pg, "ImageDimensions/Width"))
            h = int(_f(pg, "ImageDimensions/Height"))
            if pg.find("FocalLengthPixels") is not None:
                fpx = _f(pg, "FocalLengthPixels")
            else:
                fpx = _f(pg, "FocalLength") * max(w, h) / _f(pg, "SensorSize")
            dist = pg.find("Distortion")
            sensor = cv.contextcapture_sensor(
                w, h, fpx, _f(pg, "PrincipalPoint/x", w / 2.0), _f(pg, "PrincipalPoint/y", h / 2.0),
                k1=_f(dist, "K1", 0.0), k2=_f(dist, "K2", 0.0), k3=_f(dist, "K3", 0.0),
                p1=_f(dist, "P1", 0.0), p2=_f(dist, "P2", 0.0),
                aspect_ratio=_f(pg, "AspectRatio", 1.0), skew=_f(pg, "Skew", 0.0),
                model_type=pg.findtext("CameraModelType", "Perspective"))
            orient = pg.findtext("CameraOrientation", "XRightYDown")
            used = False
            for ph in pg.findall("Photo"):
                ipath = ph.findtext("ImagePath", "")
                name = _name(ipath)
                pose = ph.find("Pose")
                if pose is None or pose.find("Center") is None or pose.find("Rotation") is None:
                    skipped.append(name)
                    continue
                rot = pose.find("Rotation")
                assert rot is not None  # checked above
                if rot.find("M_00") is not None:
                    M = np.array([[_f(rot, f"M_{i}{j}") for j in range(3)] for i in range(3)])
                    o = orient
                elif rot.find("Omega") is not None:
                    M = cv.contextcapture_omega_phi_kappa(_f(rot, "Omega"), _f(rot, "Phi"),
                                                          _f(rot, "Kappa"))
                    o = "XRightYUp"
                else:
                    raise FormatError(f"photo {name!r}: rotation given neither as a matrix nor "
                                      "as Omega/Phi/Kappa", fix="export rotations as matrices")
                C = [_f(pose, "Center/x"), _f(pose, "Center/y"), _f(pose, "Center/z")]
                R, t = cv.contextcapture_pose(M, C, o)
                index[ph.findtext("Id", "")] = len(entries)
                entries.append(ImageEntry(id=name, sensor=gname,
                                          path=image_path_for(name if images else ipath, images),
                                          R=R, t=t))
                used = True
            if used:
                sensors[gname] = sensor
        pts: list[list[float]] = []
        cols: list[list[int]] = []
        obs: list[tuple[int, int]] = []
        uv: list[tuple[float, float]] = []
        for tp in block.findall("TiePoints/TiePoint"):
            meas = [(m.findtext("PhotoId", ""), _f(m, "x"), _f(m, "y"))
                    for m in tp.findall("Measurement")]
            meas = [m for m in meas if m[0] in index]
            if not meas:
                continue
            j = len(pts)
            pts.append([_f(tp, "Position/x"), _f(tp, "Position/y"), _f(tp, "Position/z")])
            col = tp.find("Color")
            cols.append([int(round(255 * _f(col, c, 0.5))) for c in ("Red", "Green", "Blue")])
            for pid, x, y in meas:
                obs.append((j, index[pid]))
                uv.append((x - cv.CONTEXTCAPTURE_PIXEL_SHIFT, y - cv.CONTEXTCAPTURE_PIXEL_SHIFT))
    except FormatError as e:
        raise FormatError(e.what, path=p, fix=e.fix) from None
    cams = CameraSet(sensors=sensors, images=entries, crs=crs)
    model = PoseModel(cams, points=np.array(pts, dtype=np.float64).reshape(-1, 3),
                     colors=np.clip(np.array(cols), 0, 255).astype(np.uint8).reshape(-1, 3),
                     observations=np.array(obs, dtype=np.int64).reshape(-1, 2),
                     uv=np.array(uv, dtype=np.float64).reshape(-1, 2), skipped=skipped,
                     warnings=warnings)
    localize(model)
    return model


def _sub(parent: ET.Element, tag: str, text: object | None = None) -> ET.Element:
    e = ET.SubElement(parent, tag)
    if text is not None:
        e.text = repr(float(text)) if isinstance(text, (float, np.floating)) else str(text)
    return e


def write_contextcapture(path: str | os.PathLike[str], cameras: CameraSet) -> None:
    """Write cameras as BlocksExchange XML (one photogroup per sensor, rotation matrices)."""
    root = ET.Element("BlocksExchange", version="2.1")
    srs = _sub(root, "SpatialReferenceSystems")
    block = _sub(root, "Block")
    _sub(block, "Name", "thermogis")
    if cameras.crs:
        srs_el = _sub(srs, "SRS")
        _sub(srs_el, "Id", 0)
        _sub(srs_el, "Name", cameras.crs)
        _sub(srs_el, "Definition", cameras.crs)
        _sub(block, "SRSId", 0)
    groups = _sub(block, "Photogroups")
    pid = 0
    for name, s in cameras.sensors.items():
        pg = _sub(groups, "Photogroup")
        _sub(pg, "Name", name)
        dims = _sub(pg, "ImageDimensions")
        _sub(dims, "Width", s.width)
        _sub(dims, "Height", s.height)
        _sub(pg, "CameraModelType", "Perspective")
        _sub(pg, "FocalLengthPixels", float(s.fx))
        _sub(pg, "CameraOrientation", "XRightYDown")
        pp = _sub(pg, "PrincipalPoint")
        _sub(pp, "x", float(s.cx + cv.CONTEXTCAPTURE_PIXEL_SHIFT))
        _sub(pp, "y", float(s.cy + cv.CONTEXTCAPTURE_PIXEL_SHIFT))
        d = _sub(pg, "Distortion")
        for tag, v in (("K1", s.k1), ("K2", s.k2), ("K3", s.k3), ("P1", s.p2), ("P2", s.p1)):
            _sub(d, tag, float(v))
        _sub(pg, "AspectRatio", float(s.fy / s.fx))
        _sub(pg, "Skew", 0.0)
        for im in cameras.images:
            if im.sensor != name:
                continue
            ph = _sub(pg, "Photo")
            _sub(ph, "Id", pid)
            pid += 1
            _sub(ph, "ImagePath", im.path)
            pose = _sub(ph, "Pose")
            rot = _sub(pose, "Rotation")
            for i in range(3):
                for j in range(3):
                    _sub(rot, f"M_{i}{j}", float(im.R[i, j]))
            c = _sub(pose, "Center")
            for k, v in zip("xyz", im.center + cameras.offset, strict=True):
                _sub(c, k, float(v))
    ET.indent(root)
    with atomic_path(path) as tmp:
        ET.ElementTree(root).write(tmp, encoding="utf-8", xml_declaration=True)
