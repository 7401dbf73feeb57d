"""Thermal image poses: from the paired RGB image through the rig, or coarsely from metadata.

With a rig (``cameras.rig[thermal] = {from: rgb, R, t}``, ``x_thermal = R·x_rgb + t``) each
thermal pose follows exactly from its RGB partner's (:func:`thermogis.camera.apply_rig`).
Without one, GPS position and gimbal yaw/pitch/roll give a pose good to metres and degrees only:
such images are flagged ``"pose_quality": "coarse"`` so later steps can warn or refuse.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from ..camera import apply_rig
from ..cameras import CameraSet, ImageEntry, Sensor
from ..errors import InputError
from .georef import gps_to_crs, parse_crs

# camera axes (x right, y down, z forward) in the body frame (x forward, y right, z down)
_BODY_FROM_CAM = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
_ENU_FROM_NED = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])


def thermal_from_rig(cameras: CameraSet, pairs: Mapping[str, str], thermal_sensor: str,
                     paths: Mapping[str, str] | None = None) -> CameraSet:
    """Add one thermal image per ``pairs`` item (thermal id → RGB image id) posed by the rig."""
    if thermal_sensor not in cameras.rig:
        raise InputError(f"no rig entry for sensor {thermal_sensor!r} in cameras.json",
                         fix="run the calibration step, or use the coarse metadata fallback")
    if thermal_sensor not in cameras.sensors:
        raise InputError(f"sensor {thermal_sensor!r} is not defined in cameras.json",
                         fix="add the thermal sensor's intrinsics")
    rig = cameras.rig[thermal_sensor]
    by_id = {im.id: im for im in cameras.images}
    added = []
    for tid, rid in pairs.items():
        rgb = by_id.get(rid)
        if rgb is None:
            continue  # the RGB partner was not registered: no pose
        if rgb.sensor != rig.from_sensor:
            raise InputError(f"image {rid!r} was taken with {rgb.sensor!r}, but the rig mounts "
                             f"{thermal_sensor!r} on {rig.from_sensor!r}",
                             fix="pair thermal images with images of the rig's RGB sensor")
        R, t = apply_rig(rgb.R, rgb.t, rig)
        added.append(ImageEntry(id=tid, sensor=thermal_sensor,
                                path=(paths or {}).get(tid, tid), R=R, t=t, time=rgb.time,
                                extra={"pose_from": "rig", "paired_rgb": rid}))
    return CameraSet(sensors=dict(cameras.sensors), images=list(cameras.images) + added,
                     rig=dict(cameras.rig), crs=cameras.crs, offset=cameras.offset.copy(),
                     root=cameras.root)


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
