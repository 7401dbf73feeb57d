"""The radiometric chain: raw sensor counts ↔ object temperature (REFERENCE.md §3.2).

Planck-type calibration (T in K, S the raw signal, constants from the camera's CameraInfo)::

    S(T) = R1 / (R2 · (exp(B / T) − F)) − O        T(S) = B / ln(R1 / (R2 · (S + O)) + F)

Two atmosphere models are provided:

``"flir"`` (default) — what FLIR Tools computes, and what IRimage (Pereyra Irujo et al. 2015,
https://github.com/gpereyrairujo/IRimage, ``IRimage.ijm`` §2.4/2.7) transcribes: one
atmospheric transmission over the *whole* object distance,
``τ = X·exp(−√d·(α1 + β1·√h2o)) + (1 − X)·exp(−√d·(α2 + β2·√h2o))``, and
``S_obj = (S − (1 − τ)·S_atm − (1 − ε)·τ·S_refl) / (ε·τ)``. An external IR window
(transmission τ_w, reflectance 0, emitting ``(1 − τ_w)·S_win``) sits in front of the lens.

``"thermimage"`` — Thermimage ``raw2temp`` (Tattersall, after Minkina & Dudzik 2009,
https://github.com/gtatters/Thermimage/blob/master/R/raw2temp.R): the window half-way, and the
atmosphere split into two paths of *d/2* each, ``τ1 = τ2 = τ(d/2)``. Because √(d/2) enters
twice, its total attenuation is that of √(2d), not √d: at 5 m this moves results by ~0.1 °C
against FLIR Tools, which is why the default follows FLIR Tools.

Water vapour (both models): ``h2o = RH/100 · exp(1.5587 + 0.06939·T − 0.00027816·T² +
0.00000068455·T³)`` with T the air temperature in °C.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace
from typing import Any

import numpy as np

MODELS = ("flir", "thermimage")
KELVIN = 273.15


@dataclass(frozen=True)
class RadiometricParams:
    """Everything the chain needs: object/atmosphere parameters and the camera constants.

    Temperatures in °C, distance in m, humidity in percent (0…100).
    """

    emissivity: float
    distance: float
    reflected_temperature: float
    air_temperature: float
    humidity: float
    planck_r1: float
    planck_r2: float
    planck_b: float
    planck_f: float
    planck_o: float
    alpha1: float = 0.006569
    alpha2: float = 0.012620
    beta1: float = -0.002276
    beta2: float = -0.006670
    atm_x: float = 1.9
    window_temperature: float | None = None
    window_transmission: float = 1.0
    model: str = "flir"

    def with_overrides(self, **changes: Any) -> RadiometricParams:
        """A copy with the non-``None`` values of ``changes`` replaced."""
        return replace(self, **{k: v for k, v in changes.items() if v is not None})

    def to_dict(self) -> dict[str, Any]:
        """The parameters as plain JSON-able values."""
        return {k: (float(v) if isinstance(v, (int, float, np.floating)) else v)
                for k, v in asdict(self).items()}


def water_content(humidity: float, air_temperature: float) -> float:
    """Water vapour term h2o of the atmospheric model (humidity in %, air in °C)."""
    t = air_temperature
    with np.errstate(all="ignore"):
        return (humidity / 100.0) * float(
            np.exp(1.5587 + 0.06939 * t - 0.00027816 * t**2 + 0.00000068455 * t**3))


def _tau(p: RadiometricParams, path: Any, h2o: float) -> Any:
    with np.errstate(all="ignore"):
        s = np.sqrt(np.maximum(path, 0.0))
        sh = np.sqrt(h2o)
        t = (p.atm_x * np.exp(-s * (p.alpha1 + p.beta1 * sh))
             + (1.0 - p.atm_x) * np.exp(-s * (p.alpha2 + p.beta2 * sh)))
    return float(t) if np.ndim(t) == 0 else t


def transmission(p: RadiometricParams, distance: Any = None) -> Any:
    """Total atmospheric transmission between object and camera under ``p.model``.

    ``distance`` (m, scalar or array) replaces ``p.distance`` when given.
    """
    d = p.distance if distance is None else distance
    h2o = water_content(p.humidity, p.air_temperature)
    if p.model == "thermimage":
        return _tau(p, np.divide(d, 2.0), h2o) ** 2
    return _tau(p, d, h2o)


def signal(p: RadiometricParams, temperature_c: np.ndarray | float) -> np.ndarray:
    """Planck signal S(T) for a temperature in °C (blackbody, no atmosphere)."""
    t = np.asarray(temperature_c, dtype=np.float64) + KELVIN
    with np.errstate(all="ignore"):
        return p.planck_r1 / (p.planck_r2 * (np.exp(p.planck_b / t) - p.planck_f)) - p.planck_o


def temperature(p: RadiometricParams, s: np.ndarray | float) -> np.ndarray:
    """Inverse Planck T(S) in °C for a blackbody signal (NaN where undefined)."""
    s = np.asarray(s, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        arg = p.planck_r1 / (p.planck_r2 * (s + p.planck_o)) + p.planck_f
        t = p.planck_b / np.log(arg) - KELVIN
    return np.where(np.isfinite(t) & (arg > 1.0), t, np.nan)


def _window_temperature(p: RadiometricParams) -> float:
    return p.air_temperature if p.window_temperature is None else p.window_temperature


def _terms(p: RadiometricParams, emissivity: Any = None, distance: Any = None) -> tuple[Any, Any]:
    """Gain and offset with ``S_obj = gain · S − offset`` (the chain is affine in S)."""
    if p.model not in MODELS:
        raise ValueError(f"unknown atmosphere model {p.model!r}; use one of {MODELS}")
    with np.errstate(all="ignore"):
        return _affine(p, emissivity, distance)


def _affine(p: RadiometricParams, emissivity: Any, distance: Any) -> tuple[Any, Any]:
    e = p.emissivity if emissivity is None else np.asarray(emissivity, dtype=np.float64)
    d = p.distance if distance is None else np.asarray(distance, dtype=np.float64)
    tw = p.window_transmission
    s_refl = float(signal(p, p.reflected_temperature))
    s_atm = float(signal(p, p.air_temperature))
    s_win = float(signal(p, _window_temperature(p)))
    if p.model == "thermimage":
        t1 = t2 = _tau(p, np.divide(d, 2.0), water_content(p.humidity, p.air_temperature))
        gain = 1.0 / (e * t1 * tw * t2)
        offset = ((1.0 - t1) / (e * t1) * s_atm
                  + (1.0 - t2) / (e * t1 * tw * t2) * s_atm
                  + (1.0 - tw) / (e * t1 * tw) * s_win
                  + (1.0 - e) / e * s_refl)
        return gain, offset
    tau = transmission(p, d)
    # S = τw·(ε·τ·S_obj + (1−ε)·τ·S_refl + (1−τ)·S_atm) + (1−τw)·S_win, solved for S_obj
    gain = 1.0 / (e * tau * tw)
    offset = ((1.0 - tw) * s_win / (tw * e * tau)
              + (1.0 - tau) * s_atm / (e * tau)
              + (1.0 - e) / e * s_refl)
    return gain, offset


def raw_to_celsius(raw: np.ndarray, p: RadiometricParams) -> np.ndarray:
    """Object temperature (°C, float32, NaN where the signal is out of the calibration).

    Integer counts go through a lookup table over their range (the same float64 formula per
    count, evaluated once per distinct value: bit-identical and ~10× faster on 640×512).
    """
    raw = np.asarray(raw)
    if raw.dtype.kind in "ui" and raw.size > 4096:
        lo, hi = int(raw.min()), int(raw.max())
        if hi - lo < 1 << 17:
            lut = _celsius(np.arange(lo, hi + 1, dtype=np.float64), p)
            return lut[raw - np.asarray(lo, raw.dtype)] if lo else lut[raw]
    return _celsius(raw.astype(np.float64), p)


def observed_celsius(raw: np.ndarray, p: RadiometricParams, *, emissivity: Any = None,
                     distance: Any = None) -> np.ndarray:
    """Temperatures of individual observations with their own emissivity and distance.

    For the fusion (REFERENCE.md §3.2): each (point, image) observation has its true
    camera-to-point distance from the reconstruction and its surface's emissivity. ``raw``,
    ``emissivity`` and ``distance`` broadcast together; ``None`` keeps ``p``'s value.
    """
    return _celsius(np.asarray(raw, dtype=np.float64), p, emissivity, distance)


def _celsius(r: np.ndarray, p: RadiometricParams, emissivity: Any = None,
             distance: Any = None) -> np.ndarray:
    gain, offset = _terms(p, emissivity, distance)
    # T(S_obj) with S_obj = gain·raw − offset: arg = R1 / (R2 · (S_obj + O)) + F
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        denom = r * gain + (p.planck_o - offset)
        arg = p.planck_r1 / (p.planck_r2 * denom) + p.planck_f
        t = np.asarray(p.planck_b / np.log(arg) - KELVIN, dtype=np.float32)
    return np.where((denom > 0) & (arg > 1.0), t, np.float32(np.nan))


def celsius_to_raw(t_obj: np.ndarray | float, p: RadiometricParams, *, emissivity: Any = None,
                   distance: Any = None) -> np.ndarray:
    """Raw counts the camera would record for an object at ``t_obj`` °C (inverse chain)."""
    gain, offset = _terms(p, emissivity, distance)
    return (signal(p, t_obj) + offset) / gain
