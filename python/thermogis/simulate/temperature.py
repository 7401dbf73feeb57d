"""The ground-truth surface temperature of a district on a winter morning.

Outdoor air about −5 °C, indoor about 17 °C, overcast. Each material has a base temperature
(the envelope from its U-value, ``Te + U·(Ti − Te)·R_se``, so windows are warmest, old brick
warmer than insulated render; roofs and lawns slightly below the air; running equipment and
recently parked cars hot); on top come a smooth
spatial variation (a few long-wavelength waves, a per-building offset for different insulation,
a slight warming with height on facades), the thermal bridges the district declares (Gaussian
profile across a line or around a point, +2 … +6 K), hot fan tops and chimney heads, and
optionally a linear drift with time (the morning warming up during the flight).

The field is queried at surface points together with the face each lies on, so that the material
and the bridges of that face apply: ``field.at(points, faces, time_s)``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .district import (
    FACADE,
    GLAZING,
    MATERIAL_INDEX,
    MATERIALS,
    ROOF,
    District,
    segment_distance,
)

OUTDOOR_C = -5.0
INDOOR_C = 17.0

R_SE = 0.04
"""External surface resistance, m²K/W (EN ISO 6946: h_e = 25 W/m²K)."""

# Thermal transmittance of the envelope materials, W/m²K (modern insulated render on the
# campus, solid 1900s brick in the city, double glazing of the 1990s).
U_VALUE: dict[str, float] = {"plaster": 0.35, "brick": 1.5, "glass": 2.0}


def envelope_surface_c(u_value: float, outdoor_c: float = OUTDOOR_C) -> float:
    """Outer surface temperature of a wall in steady state: ``Te + U·(Ti − Te)·R_se``."""
    return outdoor_c + u_value * (INDOOR_C - outdoor_c) * R_SE


# Base surface temperature per material, °C (an overcast winter morning, before sunrise): the
# envelope from its U-value; roofs and lawns slightly below the air from the residual radiation
# to the sky, paved ground slightly above it (heat stored in the ground).
BASE_C: dict[str, float] = {
    "asphalt": -4.0, "grass": -5.8, "paving": -4.4,
    **{m: envelope_surface_c(u) for m, u in U_VALUE.items()},
    "membrane": -5.8, "tile": -5.5,
    "hvac_casing": 6.0, "hvac_fan": 18.0, "chimney": 10.0,
    "equipment_casing": 4.0,
    "car_paint": -1.0, "car_hood": 9.0, "car_glass": -3.0,
    "bark": -4.5, "foliage": -5.5,
}
_HEATED = ("hvac_casing", "hvac_fan", "chimney", "equipment_casing", "car_hood")


def _base_c(material: str, outdoor_c: float) -> float:
    """Base temperature of ``material`` at outdoor air ``outdoor_c`` (BASE_C at −5 °C)."""
    if material in U_VALUE:
        return envelope_surface_c(U_VALUE[material], outdoor_c)
    if material in _HEATED:
        return BASE_C[material]
    return BASE_C[material] + (outdoor_c - OUTDOOR_C)


# Drift with time, K per hour (the sky brightens: roofs and ground warm first).
DRIFT_K_PER_H: dict[str, float] = {"membrane": 1.0, "tile": 1.0, "grass": 0.6, "asphalt": 0.5,
                                   "paving": 0.5, "foliage": 0.6, "car_hood": -4.0}


@dataclass
class TemperatureField:
    """The true surface temperature of a :class:`District`, queryable at any surface point.

    Parameters
    ----------
    district : the mesh and its per-face attributes
    drift : scale of the drift with time (0 = a static field, 1 = the default rates)
    seed : seed of the smooth variation and the per-building offsets
    outdoor_c : outdoor air, °C (another season or time of day): the envelope follows
        ``envelope_surface_c``, the passive surfaces shift with the air, running equipment,
        chimneys and warm car hoods keep their temperature
    """

    district: District
    drift: float = 0.0
    seed: int = 0
    outdoor_c: float = OUTDOOR_C
    base: np.ndarray = field(init=False)
    rate: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        rng = np.random.default_rng(self.seed + 7919)
        d = self.district
        self.base = np.array([_base_c(m.name, self.outdoor_c) for m in MATERIALS])
        self.rate = np.array([DRIFT_K_PER_H.get(m.name, 0.0) for m in MATERIALS]) / 3600.0
        # Per-building offsets (insulation differs from building to building), per component.
        nb = max(d.n_buildings, 1)
        self._bld_offset = rng.normal(0.0, 0.3, size=(nb, 2))  # [roof, facade]
        # Smooth variation: three plane waves, wavelengths 8…30 m, total amplitude ≈ 0.5 K.
        self._k = rng.normal(size=(3, 3))
        self._k /= np.linalg.norm(self._k, axis=1, keepdims=True)
        self._k *= (2 * np.pi / rng.uniform(8.0, 30.0, size=3))[:, None]
        self._phase = rng.uniform(0, 2 * np.pi, size=3)
        self._amp = np.array([0.3, 0.2, 0.15])
        # Everything that is constant per face, folded into per-face arrays.
        mat = d.material.astype(np.int64)
        comp = d.component
        bld = d.building.astype(np.int64)
        is_b = bld >= 0
        off = self._bld_offset[np.where(is_b, bld, 0) % nb]
        roofish = comp == ROOF
        wallish = np.isin(comp, (FACADE, GLAZING))
        const = self.base[mat].copy()
        const += np.where(is_b & roofish, off[:, 0], 0.0) + np.where(is_b & wallish, off[:, 1], 0.0)
        cap = (mat == MATERIAL_INDEX["chimney"]) & (d.normals[:, 2] > 0.9)
        const += np.where(cap, 12.0, 0.0)  # the flue gas heats the chimney cap most
        self._face_const = const
        self._face_zgrad = np.where(wallish, 0.06, 0.0)
        self._is_fan = mat == MATERIAL_INDEX["hvac_fan"]

    def at(self, points: np.ndarray, faces: np.ndarray,
           time_s: float | np.ndarray = 0.0) -> np.ndarray:
        """True temperature (°C, float64) at surface ``points`` (N, 3) lying on ``faces`` (N,).

        ``time_s`` is the time since the start of the flight (scalar or per point); it matters
        only when ``drift`` is non-zero.
        """
        d = self.district
        points = np.asarray(points, float).reshape(-1, 3)
        faces = np.asarray(faces).reshape(-1).astype(np.int64)
        t = self._face_const[faces]
        t += (np.sin(points @ self._k.T + self._phase) * self._amp).sum(axis=1)
        t += self._face_zgrad[faces] * points[:, 2]  # warm air rises inside
        fan = self._is_fan[faces]
        if fan.any():  # fan grilles: warm rings
            t[fan] += 4.0 * np.cos(points[fan, 0] * 2.1) * np.cos(points[fan, 1] * 2.3)
        # Thermal bridges of each face (up to two).
        br = d.bridges
        for slot in range(d.bridges_of.shape[1]):
            bi = d.bridges_of[faces, slot]
            sel = np.flatnonzero(bi >= 0)
            if sel.size == 0:
                continue
            b = bi[sel]
            dist = segment_distance(points[sel], br.p0[b], br.p1[b])
            t[sel] += br.excess[b] * np.exp(-0.5 * (dist / br.width[b]) ** 2)
        if self.drift:
            t += self.drift * self.rate[d.material[faces]] * np.asarray(time_s, float)
        return t

    def at_faces(self, faces: np.ndarray) -> np.ndarray:
        """Temperature at the centroids of ``faces`` (a quick per-face view)."""
        d = self.district
        c = d.vertices[d.triangles[faces]].mean(axis=1)
        return self.at(c, faces)
