"""DJI R-JPEGs (H20T/H20N/H30T, M2EA, M30T, M3T/M3TD, M4T, XT S …): raw counts and °C.

Raw counts are 16-bit little-endian samples in the APP3 segments ("ThermalData"; the XT S keeps
them in APP4), parameters in APP4 ("ThermalParams"), calibration in APP5 (ExifTool
``DJI.pm``/``JPEG.pm``). DJI has not published the counts → temperature model, so °C come from
the optional, separately installed decoder ``dji-thermal-cli`` (AGPL-3.0, a pure-Python port
of DJI's Thermal SDK; https://pypi.org/project/dji-thermal-cli/). It is never required or
bundled: without it, DJI files still give their raw counts and metadata, and asking for °C
raises a :class:`~thermogis.errors.FormatError` that says how to install it.

Super-resolution: M30T/M3T "UHR" images show a 1280×1024 JPEG over 640×512 ThermalData, and
some firmware writes upsampled 1280×1024 ThermalData from a 640×512 sensor. The temperatures
are returned at the ThermalData size; ``meta`` gives the true sensor size
(``SensorWidth``/``SensorHeight``), the JPEG size and ``SuperResolution`` so that cameras.json
gets the intrinsics of the array actually used.
"""

from __future__ import annotations

import dataclasses
import importlib.util
import struct
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import FormatError, InputError, article
from .jpeg import Segment

# Native thermal sensor sizes (DJI product specifications); every other DJI thermal camera
# listed in the module doc has a 640×512 microbolometer.
SENSOR_SIZE = {"H30T": (1280, 1024)}
DEFAULT_SENSOR = (640, 512)
DECODER = "dji-thermal-cli"
INSTALL_HINT = ("install the optional decoder with `pip install dji-thermal-cli` (AGPL-3.0, "
                "Python ≥ 3.12; on 3.11 add --ignore-requires-python), or convert the images "
                "to float32 °C TIFFs with DJI's Thermal Analysis Tool")
# DJI Thermal SDK v1.x limits for user parameters (REFERENCE.md §3.3)
LIMITS = {"distance": (1.0, 25.0), "humidity": (20.0, 100.0), "emissivity": (0.10, 1.00),
          "reflected_temperature": (-40.0, 500.0)}


def jpeg_size(segs: list[Segment]) -> tuple[int, int] | None:
    """(width, height) of the JPEG picture from its SOF segment."""
    for s in segs:
        if s.marker in (0xC0, 0xC1, 0xC2) and len(s.payload) >= 5:
            h = int.from_bytes(s.payload[1:3], "big")
            w = int.from_bytes(s.payload[3:5], "big")
            return w, h
    return None


def _shape_for(nbytes: int, hint: tuple[int, int] | None) -> tuple[int, int] | None:
    cands = [(640, 512), (1280, 1024), (320, 256), (160, 120)]
    if hint:
        cands.insert(0, hint)
    for w, h in cands:
        if w * h * 2 == nbytes:
            return w, h
    return None


def is_dji(segs: list[Segment]) -> bool:
    """True for a DJI-format R-JPEG (raw counts in APP3/APP4, no FLIR FFF)."""
    return thermal_data(segs) is not None


def thermal_data(segs: list[Segment]) -> tuple[np.ndarray, str] | None:
    """The raw counts (H×W uint16) and the segment they came from, or None."""
    hint = jpeg_size(segs)
    for marker, name in ((0xE3, "APP3"), (0xE4, "APP4")):
        parts = [s.payload for s in segs if s.marker == marker]
        if not parts or (marker == 0xE4 and parts[0][:4] == b"\xaa\x55\x12\x06"):
            continue
        data = b"".join(parts)
        shape = _shape_for(len(data), hint)
        if shape is None:
            continue
        w, h = shape
        return np.frombuffer(data, "<u2").reshape(h, w).copy(), name
    return None


def sensor_facts(model: str, raw_shape: tuple[int, int],
                 jpeg_wh: tuple[int, int] | None) -> dict[str, Any]:
    """True sensor size, ThermalData and JPEG sizes, and the super-resolution flag."""
    sw, sh = SENSOR_SIZE.get(model.strip().upper(), DEFAULT_SENSOR)
    h, w = raw_shape
    facts: dict[str, Any] = {"SensorWidth": sw, "SensorHeight": sh,
                             "ThermalDataWidth": w, "ThermalDataHeight": h}
    if jpeg_wh:
        facts["JpegWidth"], facts["JpegHeight"] = jpeg_wh
    facts["SuperResolution"] = bool(w > sw or h > sh or (jpeg_wh and jpeg_wh[0] > w))
    return facts


def have_decoder() -> bool:
    """True when the optional ``dji-thermal-cli`` package is importable."""
    return importlib.util.find_spec("dji_thermal_cli") is not None


def decode(path: Path, emissivity: float | None = None, distance: float | None = None,
           reflected_temperature: float | None = None, air_temperature: float | None = None,
           humidity: float | None = None) -> tuple[np.ndarray, dict[str, Any], list[str]]:
    """°C (float32, NaN = no data), the parameters used (°C, m, %) and clamping notes."""
    if not have_decoder():
        raise FormatError("DJI R-JPEG temperatures need the optional decoder "
                          f"{DECODER}, which is not installed", path=path, fix=INSTALL_HINT)
    notes = []
    given = {"emissivity": emissivity, "distance": distance,
             "reflected_temperature": reflected_temperature, "humidity": humidity}
    far = distance is not None and distance > LIMITS["distance"][1]
    for k, v in given.items():
        if v is None or (k == "distance" and far):
            continue
        lo, hi = LIMITS[k]
        if not lo <= v <= hi:
            raise InputError(f"{k} {v:g} is outside the DJI Thermal SDK range {lo:g}…{hi:g}",
                             path=path, fix=f"give {article(k)} within {lo:g}…{hi:g}")
    import dji_thermal_cli as dtc

    requested = distance
    if far:
        distance = LIMITS["distance"][1]
    try:
        settings = dtc.Settings(distance="embedded" if distance is None else float(distance),
                                humidity=humidity, emissivity=emissivity,
                                reflected_temp=reflected_temperature,
                                ambient_temp=air_temperature, unit="C")
        m = dtc.measure(path, settings, unit="C")
        if far:
            near = dtc.measure(path, dataclasses.replace(settings, distance=_NEAR), unit="C")
    except dtc.SettingsError as e:
        raise InputError(f"DJI decoder refused the parameters ({e})", path=path,
                         fix="check emissivity, distance, humidity and temperatures") from None
    except Exception as e:  # an external decoder: any failure on a file is the file's
        raise FormatError(f"{DECODER} cannot decode this DJI R-JPEG ({e})", path=path,
                          fix="the file is damaged or from an unsupported model; "
                              "update dji-thermal-cli or copy the file again") from None
    t = np.asarray(m.temperature, dtype=np.float32).copy()
    t[t <= -273.0] = np.nan   # its no-data value is absolute zero
    p = m.params
    params = {"emissivity": p.get("emissivity"), "distance": p.get("distance"),
              "reflected_temperature": p.get("reflection"),
              "air_temperature": p.get("ambient_temp"), "humidity": p.get("humidity"),
              "decoder": f"{DECODER} {_version()}", "distance_source": m.distance_source}
    notes.extend(m.notes)
    if far:
        assert requested is not None
        params["distance_requested"] = requested
        note = far_distance_note(requested, t, near.temperature)
        notes.append(note)
        warnings.warn(f"{path}: {note}", UserWarning, stacklevel=2)
    return t, params, notes


_NEAR = 20.0  # m: the second distance the decoder is run at to extrapolate beyond its 25 m


def far_distance_note(requested: float, t25: np.ndarray, t_near: np.ndarray) -> str:
    """What correcting the atmosphere for 25 m instead of ``requested`` metres costs.

    The decoder refuses distances beyond 25 m, so its own change from 20 to 25 m is
    extrapolated linearly to ``requested``; the correction flattens with distance (its
    per-metre change falls from 1 to 25 m), so the figures are upper bounds.
    """
    hi = LIMITS["distance"][1]
    slope = (np.asarray(t25, np.float64) - np.asarray(t_near, np.float64)) / (hi - _NEAR)
    missing = slope * (requested - hi)
    ok = np.isfinite(missing)
    mean = float(np.mean(missing[ok])) if ok.any() else float("nan")
    worst = float(np.max(np.abs(missing[ok]))) if ok.any() else float("nan")
    return (f"distance {requested:g} m is beyond the DJI decoder's "
            f"{LIMITS['distance'][0]:g}–{hi:g} m: its atmosphere correction uses {hi:g} m, "
            f"so temperatures read up to {abs(mean):.2f} K too {'high' if mean < 0 else 'low'} "
            f"on average and {worst:.2f} K "
            f"at the most affected pixels (the decoder's {_NEAR:g}→{hi:g} m change "
            f"extrapolated to {requested:g} m; an upper bound)")


_DESCRIBED = {"distance": "ObjectDistance", "humidity": "RelativeHumidity",
              "emissivity": "Emissivity", "reflection": "ReflectedApparentTemperature",
              "ambient_temp": "AtmosphericTemperature"}


def embedded_params(path: Path) -> dict[str, Any]:
    """The measurement parameters the decoder reads from the file and ``decode`` then uses
    unless overridden (m, %, 0–1, °C), for the models whose APP4 layout is not public; empty
    without the decoder or when it cannot describe the file."""
    if not have_decoder():
        return {}
    import dji_thermal_cli as dtc

    try:
        mp = dtc.describe(path, stats=False)["thermal"]["measurement_params"]
    except Exception:  # noqa: BLE001 - an external decoder; info then shows the values unknown
        return {}
    return {ours: float(mp[k]) for k, ours in _DESCRIBED.items() if mp.get(k) is not None}


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version(DECODER)
    except PackageNotFoundError:
        return "?"


def thermal_params(segs: list[Segment]) -> dict[str, Any]:
    """The stored measurement parameters of ZH20T-type APP4 "ThermalParams" (magic aa551206).

    Offsets from ExifTool ``DJI.pm`` (ThermalParams, ref. forum topic 11401), little-endian:
    0x44 ObjectDistance (m), 0x46 RelativeHumidity (%), 0x48 Emissivity (%), 0x4a Reflection
    (0.1 °C), 0x4c AmbientTemperature (°C); 0x24–0x3c the K1–K4, KF, B1, B2 constants. Other
    models' APP4 layouts are not public; they give an empty dict.
    """
    a4 = b"".join(s.payload for s in segs if s.marker == 0xE4)
    if a4[:4] != b"\xaa\x55\x12\x06" or len(a4) < 0x5A:
        return {}
    k = struct.unpack_from("<7f", a4, 0x24)
    dist, rh, emis, refl, amb = struct.unpack_from("<5H", a4, 0x44)
    return {"ObjectDistance": float(dist), "RelativeHumidity": float(rh),
            "Emissivity": emis / 100.0, "ReflectedApparentTemperature": refl / 10.0,
            "AtmosphericTemperature": float(amb),
            "DJIThermalConstants": dict(zip(("K1", "K2", "K3", "K4", "KF", "B1", "B2"),
                                            (float(x) for x in k), strict=True))}
