"""Coarse thermal image poses from metadata, when no rig pairs them with posed RGB images.

With a rig (``cameras.rig[thermal] = {from: rgb, R, t}``, ``x_thermal = R·x_rgb + t``) each
thermal pose follows exactly from its RGB partner's: that is
:func:`thermogis.calibration.posing.derive_rig_poses` (``thermogis poses thermal``).
Without one, GPS position and gimbal yaw/pitch/roll give a pose good to metres and degrees
only: such images are flagged ``"pose_quality": "coarse"`` so later steps can warn or refuse.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from ..cameras import CameraSet, ImageEntry, Sensor
from ..errors import InputError
from .georef import gps_to_crs, parse_crs

# camera axes (x right, y down, z forward) in the body frame (x forward, y right, z down)
_BODY_FROM_CAM = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
_ENU_FROM_NED = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])


def _rz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _ry(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _rx(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def gimbal_rotation(yaw: float, pitch: float, roll: float = 0.0) -> np.ndarray:
    """World (east, north, up) → camera rotation from gimbal angles in degrees.

    DJI/aerospace convention: yaw clockwise from north, pitch up positive (−90 = nadir), roll
    right-wing-down positive, applied as Z-Y-X in north-east-down.
    """
    ned_from_body = _rz(math.radians(yaw)) @ _ry(math.radians(pitch)) @ _rx(math.radians(roll))
    world_from_cam = _ENU_FROM_NED @ ned_from_body @ _BODY_FROM_CAM
    return world_from_cam.T


def thermal_from_metadata(image_id: str, path: str, sensor: str, lat: float, lon: float,
                          alt: float, yaw: float, pitch: float, roll: float = 0.0,
                          crs: str | None = None, offset: np.ndarray | None = None
                          ) -> ImageEntry:
    """A coarse pose from GPS and gimbal angles (grid convergence and lever arm ignored)."""
    c = parse_crs(crs) if crs is not None else None
    if c is None:
        from .georef import utm_crs

        c = utm_crs(lon, lat)
    C = gps_to_crs(np.array([[lat, lon, alt]]), c)[0] - (np.zeros(3) if offset is None
                                                         else np.asarray(offset, float))
    R = gimbal_rotation(yaw, pitch, roll)
    return ImageEntry(id=image_id, sensor=sensor, path=path, R=R, t=-R @ C,
                      extra={"pose_from": "gps+gimbal", "pose_quality": "coarse"})


def add_coarse_thermal(cameras: CameraSet, entries: list[ImageEntry],
                       sensors: Mapping[str, Sensor] | None = None) -> CameraSet:
    """The set with coarse thermal entries (and their sensors) appended."""
    s = dict(cameras.sensors)
    s.update(sensors or {})
    for e in entries:
        if e.sensor not in s:
            raise InputError(f"sensor {e.sensor!r} is not defined", fix="give its intrinsics")
    return CameraSet(sensors=s, images=list(cameras.images) + list(entries),
                     rig=dict(cameras.rig), crs=cameras.crs, offset=cameras.offset.copy(),
                     root=cameras.root)
