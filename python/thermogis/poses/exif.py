"""EXIF facts the pose steps use: GPS position, 35 mm focal length, image size."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from PIL import Image, UnidentifiedImageError

from ..errors import FormatError, InputError

IMAGE_SUFFIXES = (".jpg", ".jpeg", ".png", ".tif", ".tiff")


@dataclass
class ExifInfo:
    """What one image's header says (``None`` where it says nothing)."""

    width: int
    height: int
    lat: float | None = None
    lon: float | None = None
    alt: float | None = None
    focal_35mm: float | None = None


def _deg(v: object) -> float:
    d, m, s = (float(x) for x in v)  # type: ignore[attr-defined]
    return d + m / 60.0 + s / 3600.0


def read_exif(path: str | os.PathLike[str]) -> ExifInfo:
    """Size, GPS (WGS84 degrees, metres) and 35 mm-equivalent focal length of an image."""
    from ..images import require_complete_jpeg

    p = Path(path)
    require_complete_jpeg(p, fix="copy the image again, or remove it from the folder")
    try:
        with Image.open(p) as im:
            w, h = im.size
            ex = im.getexif()
    except FileNotFoundError:
        raise InputError("no such image", path=p, fix="check the image folder") from None
    except (UnidentifiedImageError, OSError):
        raise FormatError("not a readable image", path=p, fix="give JPEG/PNG/TIFF images") from None
    info = ExifInfo(width=w, height=h)
    gps = ex.get_ifd(0x8825)
    try:
        if 2 in gps and 4 in gps:
            south = str(gps.get(1, "N")).upper().startswith("S")
            west = str(gps.get(3, "E")).upper().startswith("W")
            info.lat = _deg(gps[2]) * (-1.0 if south else 1.0)
            info.lon = _deg(gps[4]) * (-1.0 if west else 1.0)
            if 6 in gps:
                info.alt = float(gps[6]) * (-1.0 if gps.get(5) in (1, b"\x01") else 1.0)
    except (TypeError, ValueError, ZeroDivisionError):
        info.lat = info.lon = info.alt = None
    f35 = ex.get_ifd(0x8769).get(0xA405)
    if f35:
        info.focal_35mm = float(f35)
    return info


def list_images(folder: str | os.PathLike[str]) -> list[str]:
    """Image file names in a folder, sorted."""
    d = Path(folder)
    if not d.is_dir():
        raise InputError("not a folder", path=d, fix="give the folder holding the RGB images")
    names = sorted(f.name for f in d.iterdir() if f.suffix.lower() in IMAGE_SUFFIXES)
    if not names:
        raise InputError("no images (jpg, png, tif) in the folder", path=d,
                         fix="give the folder holding the RGB images")
    return names
