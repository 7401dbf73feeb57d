"""Image metadata: EXIF (TIFF IFDs), XMP (DJI ``drone-dji``, RTK, …), GPS, gimbal and pairing.

Everything found is kept (``read_metadata`` returns a flat dict with EXIF tag names, ``xmp`` a
dict of every XMP property and ``xmp_packet`` the packet text, so no RTK or DJI field is lost).
:func:`initial_pose` turns position and gimbal angles into a first camera pose for
georeferencing, :func:`pair_images` matches a dual camera's thermal and RGB files.

EXIF layout: TIFF 6.0 §2 (IFD = u16 count, 12-byte entries, next-IFD u32) and EXIF 2.32 tag
numbers (CIPA DC-008); XMP: ISO 16684-1 (APP1 ``http://ns.adobe.com/xap/1.0/\\0``).
"""

from __future__ import annotations

import math
import re
import struct
from collections.abc import Iterable
from datetime import datetime, timedelta, timezone
from pathlib import Path
from typing import Any

import numpy as np

from .jpeg import Segment, app_payloads

TAGS = {
    0x010E: "ImageDescription", 0x010F: "Make", 0x0110: "Model", 0x0112: "Orientation",
    0x0131: "Software", 0x0132: "ModifyDate", 0x013B: "Artist", 0x8298: "Copyright",
    0x829A: "ExposureTime", 0x829D: "FNumber", 0x9000: "ExifVersion",
    0x9003: "DateTimeOriginal", 0x9004: "CreateDate", 0x9010: "OffsetTime",
    0x9011: "OffsetTimeOriginal", 0x9206: "SubjectDistance", 0x920A: "FocalLength",
    0x9290: "SubSecTime", 0x9291: "SubSecTimeOriginal", 0xA002: "ExifImageWidth",
    0xA003: "ExifImageHeight", 0xA20E: "FocalPlaneXResolution",
    0xA20F: "FocalPlaneYResolution", 0xA210: "FocalPlaneResolutionUnit",
    0xA404: "DigitalZoomRatio", 0xA405: "FocalLengthIn35mmFormat", 0xA431: "SerialNumber",
    0xA432: "LensInfo", 0xA433: "LensMake", 0xA434: "LensModel", 0xC614: "UniqueCameraModel",
    0x0100: "ImageWidth", 0x0101: "ImageHeight",
}
GPS_TAGS = {
    0x00: "GPSVersionID", 0x01: "GPSLatitudeRef", 0x02: "GPSLatitude", 0x03: "GPSLongitudeRef",
    0x04: "GPSLongitude", 0x05: "GPSAltitudeRef", 0x06: "GPSAltitude", 0x07: "GPSTimeStamp",
    0x08: "GPSSatellites", 0x09: "GPSStatus", 0x0A: "GPSMeasureMode", 0x0B: "GPSDOP",
    0x10: "GPSImgDirectionRef", 0x11: "GPSImgDirection", 0x12: "GPSMapDatum",
    0x1B: "GPSProcessingMethod", 0x1D: "GPSDateStamp",
}
_SIZES = {1: 1, 2: 1, 3: 2, 4: 4, 5: 8, 6: 1, 7: 1, 8: 2, 9: 4, 10: 8, 11: 4, 12: 8}
_FMT = {1: "B", 3: "H", 4: "I", 6: "b", 8: "h", 9: "i", 11: "f", 12: "d"}
_MAX_BINARY = 64   # undefined/byte values longer than this are left out (thumbnails, maker notes)


def _value(tiff: bytes, order: str, typ: int, count: int, raw: bytes) -> Any:
    size = _SIZES.get(typ)
    if size is None or count > 1_000_000:
        return None
    n = size * count
    if n > 4:
        (off,) = struct.unpack(order + "I", raw)
        if off + n > len(tiff):
            return None
        data = tiff[off:off + n]
    else:
        data = raw[:n]
    if typ == 2:
        return data.split(b"\x00", 1)[0].decode("utf-8", "replace").strip()
    if typ in (1, 7) and (typ == 7 or count > 4):
        if n > _MAX_BINARY:
            return None
        return data.hex() if any(b > 126 or b < 32 for b in data) else data.decode("ascii")
    if typ in (5, 10):
        vals = struct.unpack(order + ("I" if typ == 5 else "i") * (2 * count), data)
        out = [vals[i] / vals[i + 1] if vals[i + 1] else float("nan")
               for i in range(0, len(vals), 2)]
    else:
        out = list(struct.unpack(order + _FMT[typ] * count, data))
    return out[0] if count == 1 else out


def _ifd(tiff: bytes, order: str, off: int, names: dict[int, str],
         out: dict[str, Any], prefix: str = "") -> dict[int, Any]:
    """Read one IFD into ``out`` (named tags); return the raw pointer values by tag."""
    pointers: dict[int, Any] = {}
    if off <= 0 or off + 2 > len(tiff):
        return pointers
    (count,) = struct.unpack_from(order + "H", tiff, off)
    for i in range(min(count, 1000)):
        e = off + 2 + 12 * i
        if e + 12 > len(tiff):
            break
        tag, typ, n = struct.unpack_from(order + "HHI", tiff, e)
        v = _value(tiff, order, typ, n, tiff[e + 8:e + 12])
        if tag in (0x8769, 0x8825, 0xA005):
            pointers[tag] = v
            continue
        if v is None:
            continue
        name = names.get(tag, f"{prefix}Tag0x{tag:04X}")
        out.setdefault(name, v)
    return pointers


def parse_exif(payload: bytes) -> dict[str, Any]:
    """EXIF tags of an APP1 ``Exif\\0\\0`` payload (IFD0, Exif IFD, GPS IFD) by name."""
    tiff = payload[6:]
    out: dict[str, Any] = {}
    if len(tiff) < 8 or tiff[:2] not in (b"II", b"MM"):
        return out
    order = "<" if tiff[:2] == b"II" else ">"
    try:
        (ifd0,) = struct.unpack_from(order + "I", tiff, 4)
        ptr = _ifd(tiff, order, ifd0, TAGS, out)
        if isinstance(ptr.get(0x8769), int):
            _ifd(tiff, order, ptr[0x8769], TAGS, out, "Exif")
        if isinstance(ptr.get(0x8825), int):
            _ifd(tiff, order, ptr[0x8825], GPS_TAGS, out, "GPS")
    except struct.error:
        pass
    return out


_XMP_ATTR = re.compile(r'([A-Za-z][\w.-]*:[A-Za-z][\w.-]*)\s*=\s*"([^"]*)"')
_XMP_ELEM = re.compile(r"<([A-Za-z][\w.-]*:[A-Za-z][\w.-]*)(?:\s[^>]*)?>([^<]*)</\1>")


def parse_xmp(packet: str) -> dict[str, str]:
    """Every XMP property with a simple value, as ``{"prefix:Name": "value"}``."""
    out: dict[str, str] = {}
    for k, v in _XMP_ATTR.findall(packet):
        if not k.startswith("xmlns:"):
            out.setdefault(k, v.strip())
    for k, v in _XMP_ELEM.findall(packet):
        if v.strip():
            out.setdefault(k, v.strip())
    return out


def _dms(v: Any, ref: Any, negative: str) -> float | None:
    if isinstance(v, list) and len(v) == 3:
        deg = v[0] + v[1] / 60.0 + v[2] / 3600.0
    elif isinstance(v, (int, float)):
        deg = float(v)
    else:
        return None
    if not math.isfinite(deg):
        return None
    return -deg if isinstance(ref, str) and ref.upper().startswith(negative) else deg


def _num(x: Any) -> float | None:
    try:
        v = float(str(x).strip())
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


def read_metadata(segs: list[Segment]) -> dict[str, Any]:
    """EXIF and XMP of a JPEG, plus the derived summary fields (see :func:`summary`)."""
    meta: dict[str, Any] = {}
    for p in app_payloads(segs, 1, b"Exif\x00"):
        for k, v in parse_exif(p).items():
            meta.setdefault(k, v)
    packets = [p[29:].decode("utf-8", "replace")
               for p in app_payloads(segs, 1, b"http://ns.adobe.com/xap/1.0/\x00")]
    if packets:
        meta["xmp_packet"] = "\n".join(packets)
        meta["xmp"] = parse_xmp(meta["xmp_packet"])
    return meta


def _capture_time(meta: dict[str, Any]) -> str | None:
    s = meta.get("DateTimeOriginal") or meta.get("CreateDate")
    if not isinstance(s, str):
        unix = meta.get("DateTimeOriginalUnix")
        if isinstance(unix, int) and unix > 0:
            try:
                tz = timezone(timedelta(minutes=meta.get("DateTimeOriginalTzMinutes", 0)))
                t = datetime.fromtimestamp(unix, tz) + timedelta(
                    milliseconds=meta.get("DateTimeOriginalMs", 0))
            except (ValueError, OverflowError, OSError):
                return None
            return t.isoformat(timespec="milliseconds")
        return None
    s = s.strip().replace("-", ":", 2)
    try:
        t = datetime.strptime(s[:19], "%Y:%m:%d %H:%M:%S")
    except ValueError:
        return None
    sub = meta.get("SubSecTimeOriginal")
    iso = t.isoformat()
    if isinstance(sub, str) and sub.isdigit():
        iso += "." + sub
    off = meta.get("OffsetTimeOriginal")
    if isinstance(off, str) and re.fullmatch(r"[+-]\d\d:\d\d", off):
        iso += off
    return iso


def summary(meta: dict[str, Any]) -> dict[str, Any]:
    """Position, altitude, attitude, time, camera and optics, from EXIF, XMP or FLIR records.

    Keys (absent when unknown): ``latitude``, ``longitude`` (degrees, WGS 84), ``altitude``
    (m), ``relative_altitude`` (m above take-off), ``gimbal_yaw/pitch/roll``, ``flight_yaw/
    pitch/roll`` (degrees; yaw clockwise from north, pitch −90 = nadir), ``time`` (ISO 8601),
    ``make``, ``model``, ``focal_length`` (mm), ``focal_length_35mm``, ``rtk_flag``.
    """
    xmp = meta.get("xmp", {})

    def x(name: str) -> float | None:
        for k, v in xmp.items():
            if k.split(":", 1)[1] == name:
                return _num(v)
        return None

    s: dict[str, Any] = {}
    lat = _dms(meta.get("GPSLatitude"), meta.get("GPSLatitudeRef"), "S")
    lon = _dms(meta.get("GPSLongitude"), meta.get("GPSLongitudeRef"), "W")
    if lat is None and isinstance(meta.get("FLIRGPS"), dict):
        g = meta["FLIRGPS"]
        lat, lon = g.get("GPSLatitude"), g.get("GPSLongitude")
    if lat is None:
        lat, lon = x("GpsLatitude") or x("Latitude"), x("GpsLongitude") or x("Longitude")
    if lat is not None and lon is not None and not (lat == 0 and lon == 0):
        s["latitude"], s["longitude"] = float(lat), float(lon)
    alt = x("AbsoluteAltitude")
    if alt is None and isinstance(meta.get("GPSAltitude"), (int, float)):
        alt = float(meta["GPSAltitude"]) * (-1 if meta.get("GPSAltitudeRef") == 1 else 1)
    if alt is None and isinstance(meta.get("FLIRGPS"), dict):
        alt = meta["FLIRGPS"].get("GPSAltitude")
    if alt is not None:
        s["altitude"] = float(alt)
    for key, name in (("relative_altitude", "RelativeAltitude"),
                      ("gimbal_yaw", "GimbalYawDegree"), ("gimbal_pitch", "GimbalPitchDegree"),
                      ("gimbal_roll", "GimbalRollDegree"), ("flight_yaw", "FlightYawDegree"),
                      ("flight_pitch", "FlightPitchDegree"), ("flight_roll", "FlightRollDegree"),
                      ("rtk_flag", "RtkFlag"), ("rtk_std_lat", "RtkStdLat"),
                      ("rtk_std_lon", "RtkStdLon"), ("rtk_std_hgt", "RtkStdHgt"),
                      ("lrf_target_distance", "LRFTargetDistance")):
        v = x(name)
        if v is not None:
            s[key] = v
    t = _capture_time(meta)
    if t:
        s["time"] = t
    for key, name in (("make", "Make"), ("model", "Model")):
        if isinstance(meta.get(name), str) and meta[name]:
            s[key] = meta[name]
    if "model" not in s and meta.get("CameraModel"):
        s["model"] = meta["CameraModel"]
    fl = meta.get("FocalLength")
    if isinstance(fl, (int, float)) and math.isfinite(fl) and fl > 0:
        s["focal_length"] = float(fl)
    f35 = meta.get("FocalLengthIn35mmFormat")
    if isinstance(f35, (int, float)) and f35 > 0:
        s["focal_length_35mm"] = float(f35)
    return s


def rotation_from_angles(yaw: float, pitch: float, roll: float = 0.0) -> np.ndarray:
    """World (local ENU) → camera (OpenCV: x right, y down, z forward) rotation.

    ``yaw`` clockwise from north, ``pitch`` up positive (−90 = nadir), ``roll`` right side
    down positive, all in degrees — the DJI gimbal convention.
    """
    psi, th, ph = (math.radians(a) for a in (yaw, pitch, roll))
    f = np.array([math.sin(psi) * math.cos(th), math.cos(psi) * math.cos(th), math.sin(th)])
    r = np.array([math.cos(psi), -math.sin(psi), 0.0])
    d = np.cross(f, r)
    r2 = math.cos(ph) * r + math.sin(ph) * d
    d2 = np.cross(f, r2)
    return np.vstack([r2, d2, f])


def initial_pose(meta_summary: dict[str, Any]) -> dict[str, Any] | None:
    """First guess of a camera's position and orientation (None without a position).

    Returns ``{"latitude", "longitude", "altitude", "R_enu"}`` where ``R_enu`` is the world
    (local east-north-up at the camera) → camera rotation from the gimbal angles (the flight
    angles when no gimbal angles are stored; a nadir view when neither is).
    """
    s = meta_summary
    if "latitude" not in s:
        return None
    yaw = s.get("gimbal_yaw", s.get("flight_yaw", 0.0))
    pitch = s.get("gimbal_pitch", -90.0 if "flight_yaw" not in s else s.get("flight_pitch",
                                                                              -90.0))
    roll = s.get("gimbal_roll", 0.0)
    return {"latitude": s["latitude"], "longitude": s["longitude"],
            "altitude": s.get("altitude"), "yaw": yaw, "pitch": pitch, "roll": roll,
            "R_enu": rotation_from_angles(yaw, pitch, roll).tolist()}


_SUFFIX = re.compile(r"(?i)[_-](t|r|ir|thermal|w|v|z|rgb|vis|visible|wide|zoom)$")
_THERMAL = {"t", "r", "ir", "thermal"}


def pair_images(paths: Iterable[str | Path]) -> list[tuple[Path, Path]]:
    """Match thermal and RGB files of a dual camera by name (thermal, rgb) pairs.

    DJI names a capture's files ``<base>_T`` / ``_R`` (thermal) and ``_W`` / ``_V`` / ``_Z``
    (visible); FLIR Duo and similar cameras write ``<base>_R`` beside ``<base>`` or
    ``<base>_RGB``. Files that do not pair are left out.
    """
    thermal: dict[str, Path] = {}
    visible: dict[str, list[Path]] = {}
    for p in map(Path, paths):
        m = _SUFFIX.search(p.stem)
        base = p.stem[:m.start()] if m else p.stem
        key = str(p.parent / base).lower()
        if m and m.group(1).lower() in _THERMAL:
            thermal[key] = p
        else:
            visible.setdefault(key, []).append(p)
    pairs = []
    order = {"w": 0, "v": 1, "rgb": 2, "": 3, "vis": 4, "visible": 4, "wide": 0, "z": 5,
             "zoom": 5}
    for key, t in sorted(thermal.items()):
        cands = visible.get(key)
        if not cands:
            continue

        def rank(p: Path) -> int:
            m = _SUFFIX.search(p.stem)
            return order.get(m.group(1).lower() if m else "", 9)

        pairs.append((t, min(cands, key=rank)))
    return pairs


def initial_intrinsics(meta: dict[str, Any], width: int, height: int) -> dict[str, Any] | None:
    """A first pinhole model for the temperature array (square pixels, centred, no distortion).

    From, in order: the FLIR horizontal ``FieldOfView``; the 35 mm-equivalent focal length
    (CIPA DC-008: equivalent to the 43.27 mm diagonal of the 36×24 mm frame); the focal length
    with the EXIF focal-plane resolution. Computed on the array's own size, so a
    super-resolution JPEG over a smaller ThermalData array does not mislead it. The principal
    point is the centre, ``((w − 1) / 2, (h − 1) / 2)``, in the OpenCV pixel convention.
    """
    fx = None
    source = ""
    fov = meta.get("FieldOfView")
    s = meta.get("summary") or summary(meta)
    if isinstance(fov, (int, float)) and 1.0 < fov < 179.0:
        fx, source = (width / 2.0) / math.tan(math.radians(fov) / 2.0), "FieldOfView"
    elif s.get("focal_length_35mm"):
        fx = s["focal_length_35mm"] * math.hypot(width, height) / math.hypot(36.0, 24.0)
        source = "FocalLengthIn35mmFormat"
    else:
        res, unit = meta.get("FocalPlaneXResolution"), meta.get("FocalPlaneResolutionUnit")
        per_mm = {2: 1 / 25.4, 3: 0.1, 4: 1.0, 5: 1000.0}.get(unit) if isinstance(unit, int) \
            else None
        if s.get("focal_length") and isinstance(res, (int, float)) and res > 0 and per_mm:
            fx, source = s["focal_length"] * res * per_mm, "FocalLength×FocalPlaneResolution"
    if fx is None or not math.isfinite(fx) or fx <= 0:
        return None
    return {"width": int(width), "height": int(height), "fx": fx, "fy": fx,
            "cx": (width - 1) / 2.0, "cy": (height - 1) / 2.0, "source": source}
