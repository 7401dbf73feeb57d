"""What a segmentation model sees: RGB (+ thermal registered onto the RGB frame), normalised.

Channels ``rgb`` (3) or ``rgbt`` (4). Normalisation is fixed, not learnt from the data, so that
a model card states it once and any image can be prepared alike:

* RGB: ``(value / 255 − 0.5) / 0.25`` per channel;
* thermal, as the card's ``thermal_norm`` says (a card without the key: ``absolute``):

  - ``absolute``: ``(T − THERMAL_MEAN_C) / THERMAL_STD_K`` with T in °C (statistics covering
    the simulated surveys' range: outdoor air −10 … +12 °C, surfaces about −15 … +35 °C);
  - ``image-median``: ``(T − median of the image's readings) / THERMAL_STD_K``: the contrast
    within the image (hot equipment, warm glazing, cool vegetation), which does not move with
    the season and the time of day as absolute temperatures do;

  pixels without a reading (NaN: outside the thermal camera's view, or no data) become 0.
"""

from __future__ import annotations

import numpy as np

from ..cameras import RigEntry, Sensor
from ..errors import InputError

CHANNELS = {"rgb": 3, "rgbt": 4}
"""Input channel sets and their channel counts."""
RGB_MEAN, RGB_STD = 0.5, 0.25
THERMAL_MEAN_C = 0.0
"""Thermal normalisation: the mean, °C."""
THERMAL_STD_K = 10.0
"""Thermal normalisation: the spread, K."""
THERMAL_NORMS = ("absolute", "image-median")
"""The thermal normalisations a model card may name (``thermal_norm``)."""
DEFAULT_THERMAL_NORM = "absolute"
"""The thermal normalisation of a card that names none (models trained before the key)."""
TRAIN_THERMAL_NORM = "image-median"
"""The thermal normalisation that training uses unless told otherwise (the shipped model's)."""


def channel_count(channels: str) -> int:
    """The number of input channels of ``channels`` ("rgb" or "rgbt")."""
    if channels not in CHANNELS:
        raise InputError(f"unknown channel set {channels!r}", fix="use rgb or rgbt")
    return CHANNELS[channels]


def check_rgb(rgb: np.ndarray) -> np.ndarray:
    """``rgb`` as an (H, W, 3) uint8 array, or an InputError naming what it is."""
    a = np.asarray(rgb)
    if a.ndim != 3 or a.shape[2] != 3:
        raise InputError(f"the RGB image has shape {a.shape}, not (H, W, 3)",
                         fix="give a 3-channel colour image")
    if a.dtype != np.uint8:
        raise InputError(f"the RGB image is {a.dtype}, not uint8", fix="give 8-bit colour")
    return a


def check_thermal_norm(thermal_norm: str) -> str:
    """``thermal_norm`` if it is one of :data:`THERMAL_NORMS`, else an InputError."""
    if thermal_norm not in THERMAL_NORMS:
        raise InputError(f"unknown thermal normalisation {thermal_norm!r}",
                         fix=f"use {' or '.join(THERMAL_NORMS)}")
    return thermal_norm


def thermal_description(thermal_norm: str) -> str:
    """The thermal normalisation ``thermal_norm`` as a formula for the model card."""
    ref = THERMAL_MEAN_C if check_thermal_norm(thermal_norm) == "absolute" else "median(T_C)"
    return f"(T_C - {ref}) / {THERMAL_STD_K}, NaN -> 0"


def normalise_thermal(thermal: np.ndarray, thermal_norm: str = DEFAULT_THERMAL_NORM
                      ) -> np.ndarray:
    """The thermal input channel (H, W) float32 of a thermal image (°C, NaN = no reading)
    under ``thermal_norm`` (module doc); an image without any reading gives zeros."""
    t = np.asarray(thermal, np.float32)
    ok = np.isfinite(t)
    if check_thermal_norm(thermal_norm) == "absolute":
        ref = THERMAL_MEAN_C
    else:
        ref = float(np.median(t[ok])) if ok.any() else 0.0
    return np.where(ok, (t - np.float32(ref)) / np.float32(THERMAL_STD_K),
                    np.float32(0.0)).astype(np.float32)


def normalise(rgb: np.ndarray, thermal: np.ndarray | None, channels: str,
              thermal_norm: str = DEFAULT_THERMAL_NORM) -> np.ndarray:
    """The model input (C, H, W) float32 of an RGB image and its registered thermal image."""
    rgb = check_rgb(rgb)
    n = channel_count(channels)
    x = np.empty((n,) + rgb.shape[:2], np.float32)
    x[:3] = (np.moveaxis(rgb, 2, 0).astype(np.float32) / 255.0 - RGB_MEAN) / RGB_STD
    if n == 4:
        if thermal is None:
            raise InputError("the model takes RGB + thermal, but no thermal image was given",
                             fix="give the registered thermal image (CLI: --thermal and --rig)")
        t = np.asarray(thermal, np.float32)
        if t.shape != rgb.shape[:2]:
            raise InputError(f"the thermal image is {t.shape}, the RGB image {rgb.shape[:2]}",
                             fix="register the thermal image onto the RGB frame first")
        x[3] = normalise_thermal(t, thermal_norm)
    return x


def register_thermal(thermal: np.ndarray, rgb_sensor: Sensor, thermal_sensor: Sensor,
                     rig: RigEntry, distance: float | None = None) -> np.ndarray:
    """A thermal image (°C) warped onto the RGB frame through the rig (float32, RGB sensor's
    size, NaN where the thermal camera does not see); far field unless ``distance`` (m)."""
    from ..calibration.register import registration_maps, warp_thermal

    maps = registration_maps(rgb_sensor, thermal_sensor, rig=rig, distance=distance)
    return warp_thermal(thermal, maps)
