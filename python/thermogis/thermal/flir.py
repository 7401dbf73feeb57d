"""FLIR radiometric images: R-JPEG (APP1 FFF), standalone FFF and SEQ frames → raw counts.

The raw thermal image of the RawData record is either plain 16-bit samples in the record's
byte order, or a 16-bit greyscale PNG. PNG stores samples big-endian; cameras whose RawData
record is little-endian write the PNG samples byte-swapped (ExifTool's note "most FLIR cameras
using the PNG format seem to write the 16-bit raw image data in the wrong byte order"; the
ThermaCAM EX320, whose record is big-endian, does not). So: swap PNG samples when the record is
little-endian, unless the other order is clearly smoother (FLIR One images break the rule).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import FormatError
from . import fff
from .jpeg import PathArg
from .planck import RadiometricParams

_FIX = "the file is damaged or not a FLIR radiometric image; copy it again from the camera"


def _decode_png(img: bytes, path: PathArg) -> np.ndarray:
    import cv2

    try:
        a = cv2.imdecode(np.frombuffer(img, np.uint8), cv2.IMREAD_UNCHANGED)
    except cv2.error:
        a = None
    if a is None or a.ndim != 2 or a.dtype != np.uint16:
        raise FormatError("the raw thermal PNG cannot be decoded (corrupt or truncated)",
                          path=path, fix=_FIX)
    return a


def _roughness(a: np.ndarray) -> float:
    """Mean absolute difference between horizontal neighbours (on a subsample)."""
    x = a[:: max(1, a.shape[0] // 64)].astype(np.int32)
    return float(np.abs(np.diff(x, axis=1)).mean()) if x.shape[1] > 1 else 0.0


def raw_counts(f: fff.FFF, info: dict[str, Any]) -> tuple[np.ndarray, dict[str, Any]]:
    """The raw thermal image (H×W uint16) and facts about how it was stored."""
    width, height, img, order = fff.raw_record(f)
    facts: dict[str, Any] = {"RawThermalImageWidth": width, "RawThermalImageHeight": height}
    if img.startswith(fff.PNG_SIGNATURE):
        facts["RawThermalImageType"] = "PNG"
        a = _decode_png(img, f.path)
        swapped = a.byteswap()
        # the right byte order gives a smooth image; the wrong one turns the low byte's
        # noise into jumps of hundreds of counts between neighbours
        r_keep, r_swap = _roughness(a), _roughness(swapped)
        if max(r_keep, r_swap) > 2.0 * min(r_keep, r_swap):
            swap = r_swap < r_keep
        else:
            swap = order == "<"
        a = swapped if swap else a
        facts["RawThermalImageByteSwapped"] = bool(swap)
        if a.shape != (height, width):
            facts["RawThermalImageSizeMismatch"] = f"PNG {a.shape[1]}×{a.shape[0]}"
    else:
        facts["RawThermalImageType"] = "TIFF"
        if not (0 < width <= 8192 and 0 < height <= 8192):
            raise FormatError(f"FLIR raw thermal image has an impossible size {width}×{height}",
                              path=f.path, fix=_FIX)
        n = width * height * 2
        if len(img) < n:
            raise FormatError("FLIR raw thermal image is truncated", path=f.path, fix=_FIX)
        a = np.frombuffer(img[:n], dtype=order + "u2").reshape(height, width)
    return np.ascontiguousarray(a, dtype=np.uint16), facts


def params_from_info(info: dict[str, Any], model: str = "flir") -> RadiometricParams:
    """The radiometric parameters stored by the camera (humidity NaN when the file has none)."""
    rh = info.get("RelativeHumidity")
    return RadiometricParams(
        emissivity=info["Emissivity"], distance=info["ObjectDistance"],
        reflected_temperature=info["ReflectedApparentTemperature"],
        air_temperature=info["AtmosphericTemperature"],
        humidity=float("nan") if rh is None else float(rh),
        planck_r1=info["PlanckR1"], planck_r2=info["PlanckR2"], planck_b=info["PlanckB"],
        planck_f=info["PlanckF"], planck_o=float(info["PlanckO"]),
        alpha1=info["AtmosphericTransAlpha1"], alpha2=info["AtmosphericTransAlpha2"],
        beta1=info["AtmosphericTransBeta1"], beta2=info["AtmosphericTransBeta2"],
        atm_x=info["AtmosphericTransX"], window_temperature=info["IRWindowTemperature"],
        window_transmission=info["IRWindowTransmission"], model=model,
    )


def read_fff(f: fff.FFF) -> tuple[np.ndarray, dict[str, Any]]:
    """Raw counts and all FLIR metadata of one parsed FFF container."""
    info = fff.camera_info(f)
    raw, facts = raw_counts(f, info)
    meta: dict[str, Any] = {"FFFCreator": f.creator, "FFFVersion": f.version}
    meta.update(info)
    meta.update(facts)
    for extra in (fff.embedded_image(f), fff.pip_info(f), fff.gps_info(f)):
        if extra:
            meta.update(extra)
    return raw, meta
