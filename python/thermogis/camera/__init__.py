"""The camera model (pinhole + Brown–Conrady), as the Rust core implements it.

All projection goes through the Rust core (``thermogis._fusion``); these functions validate
and convert arrays. Conventions are those of :mod:`thermogis.cameras` (OpenCV).
Importers of other suites' conventions live in :mod:`thermogis.camera.conventions`.
"""

from __future__ import annotations

import numpy as np

from ..cameras import ImageEntry, RigEntry, Sensor


def sensor_array(sensor: Sensor) -> np.ndarray:
    """The 11 numbers the core takes: width, height, fx, fy, cx, cy, k1, k2, p1, p2, k3."""
    return np.array([sensor.width, sensor.height, sensor.fx, sensor.fy, sensor.cx, sensor.cy,
                     sensor.k1, sensor.k2, sensor.p1, sensor.p2, sensor.k3], dtype=np.float64)


def _points(a: np.ndarray, cols: int, name: str) -> np.ndarray:
    a = np.ascontiguousarray(a, dtype=np.float64)
    if a.ndim != 2 or a.shape[1] != cols:
        raise ValueError(f"{name} must have shape (N, {cols}), got {a.shape}")
    return a


def _pose(R: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    R = np.ascontiguousarray(R, dtype=np.float64).reshape(3, 3)
    t = np.ascontiguousarray(t, dtype=np.float64).reshape(3)
    return R, t


def project(
    sensor: Sensor, R: np.ndarray, t: np.ndarray, points: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Project world points (N, 3) to pixels.

    Returns ``(uv, depth)``: pixel coordinates (N, 2), NaN for points at or behind the camera
    plane, and the camera-frame depth z (N,). Points outside the image are projected too.
    """
    from .. import _fusion

    R, t = _pose(R, t)
    return _fusion.project(sensor_array(sensor), R, t, _points(points, 3, "points"))


def undistort(sensor: Sensor, uv: np.ndarray) -> np.ndarray:
    """Pixels (N, 2) to normalised undistorted image coordinates (x/z, y/z), by Newton iteration."""
    from .. import _fusion

    return _fusion.undistort(sensor_array(sensor), _points(uv, 2, "uv"))


def unproject(
    sensor: Sensor, R: np.ndarray, t: np.ndarray, uv: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Pixels (N, 2) to world rays: ``(origin (3,), unit directions (N, 3))``."""
    R, t = _pose(R, t)
    xy = undistort(sensor, uv)
    d_cam = np.column_stack([xy, np.ones(len(xy))])
    d = d_cam @ R  # Rᵀ · d_cam for each row
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return -R.T @ t, d


def apply_rig(
    R_from: np.ndarray, t_from: np.ndarray, rig: RigEntry
) -> tuple[np.ndarray, np.ndarray]:
    """Pose of the rig's sensor from the pose of the sensor it is mounted to.

    ``x_from = R_from·x + t_from`` and ``x_sensor = R_rig·x_from + t_rig`` give
    ``x_sensor = (R_rig R_from)·x + (R_rig t_from + t_rig)``.
    """
    return rig.R @ R_from, rig.R @ t_from + rig.t


def image_pose(image: ImageEntry) -> tuple[np.ndarray, np.ndarray]:
    """``(R, t)`` of a posed image."""
    return image.R, image.t
