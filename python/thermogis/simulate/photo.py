"""The simulated drone's RGB photos: JPEG with the GPS position in EXIF, as a real drone writes it.

EXIF GPS tags (CIPA DC-008, Exif 2.3 §4.6.6): GPSLatitudeRef ``N``/``S`` (1), GPSLatitude as
degrees, minutes, seconds rationals (2), GPSLongitudeRef (3), GPSLongitude (4),
GPSAltitudeRef 0 = above the reference (5), GPSAltitude metres (6). The height written is the
one :func:`thermogis.poses.georef.gps_to_crs` reads back (ellipsoidal, EPSG:4979), so a survey
georeferenced from its photos' GPS lands on the reported positions.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np


def crs_to_gps(xyz: np.ndarray, crs: str) -> np.ndarray:
    """Positions (N, 3) in a projected ``crs`` (height in metres) to latitude, longitude, height."""
    from pyproj import CRS, Transformer

    c = CRS.from_user_input(crs)
    tr = Transformer.from_crs(c.to_3d(), CRS.from_epsg(4979), always_xy=True)
    a = np.asarray(xyz, np.float64).reshape(-1, 3)
    lon, lat, h = tr.transform(a[:, 0], a[:, 1], a[:, 2])
    return np.column_stack([lat, lon, h])


def _dms(deg: float) -> tuple[float, float, float]:
    d = abs(deg)
    whole = float(np.floor(d))
    minutes = float(np.floor((d - whole) * 60.0))
    return whole, minutes, (d - whole - minutes / 60.0) * 3600.0


def write_jpeg(path: str | Path, rgb: np.ndarray, lla: tuple[float, float, float] | None = None,
               quality: int = 90) -> None:
    """Write an (H, W, 3) uint8 RGB image as JPEG, with EXIF GPS when ``lla`` is given."""
    from PIL import Image

    im = Image.fromarray(np.ascontiguousarray(rgb, dtype=np.uint8), "RGB")
    exif = Image.Exif()
    if lla is not None:
        lat, lon, h = (float(v) for v in lla)
        exif[0x8825] = {1: "N" if lat >= 0 else "S", 2: _dms(lat),
                        3: "E" if lon >= 0 else "W", 4: _dms(lon),
                        5: 0 if h >= 0 else 1, 6: abs(h)}
    im.save(path, format="JPEG", quality=quality, exif=exif)
