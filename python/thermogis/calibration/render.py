"""Synthetic board images seen by a known camera, for tests and demonstrations.

Each output pixel is supersampled: its sub-pixel positions are undistorted with OpenCV
(``cv2.undistortPoints`` with tight criteria, the inverse of ``cv2.projectPoints``'
Brown–Conrady model), the rays are intersected with the board plane z = 0 and the pattern's
reflectance is averaged. Thermal
looks (low resolution, optics blur, noise, inverted contrast) are applied on top by
:func:`thermal_look`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from ..cameras import Sensor
from .boards import Board
from .opencv import undistort_points


@dataclass
class BoardRenderer:
    """Renders ``board`` through ``sensor``; the undistorted sample rays are computed once."""

    sensor: Sensor
    board: Board
    supersample: int = 2
    margin: float = 1.0  # white border around the outer corners, in squares
    _rays: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        s = self.supersample
        offs = (np.arange(s) + 0.5) / s - 0.5
        u = (np.arange(self.sensor.width)[:, None] + offs[None, :]).ravel()
        v = (np.arange(self.sensor.height)[:, None] + offs[None, :]).ravel()
        uu, vv = np.meshgrid(u, v)
        pts = np.column_stack([uu.ravel(), vv.ravel()]).reshape(-1, 1, 2)
        crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 40, 1e-10)
        xy = undistort_points(pts, self.sensor.K, self.sensor.dist, None, crit)
        self._rays = xy.reshape(-1, 2)

    def reflectance(self, X: np.ndarray, Y: np.ndarray) -> np.ndarray:
        """Pattern value at board coordinates (metres): 1 = white, 0 = black, NaN = off board."""
        b = self.board
        sq = b.square
        if b.pattern == "chessboard":
            w, h = (b.cols + 1) * sq, (b.rows + 1) * sq  # squares span −sq … cols·sq
            x0, y0 = -sq, -sq
            on = (X >= x0 - self.margin * sq) & (X < x0 + w + self.margin * sq) \
                & (Y >= y0 - self.margin * sq) & (Y < y0 + h + self.margin * sq)
            inside = (X >= x0) & (X < x0 + w) & (Y >= y0) & (Y < y0 + h)
            parity = (np.floor(X / sq) + np.floor(Y / sq)) % 2
            # OpenCV's first corner has a black square at its top-left
            val = np.where(inside, np.where(parity == 0, 0.0, 1.0), 1.0)
        else:
            pts = b.object_points()[:, :2]
            r = 0.5 * sq * 0.9
            pad = 2 * sq * (1 + self.margin)
            lo, hi = pts.min(0) - pad, pts.max(0) + pad
            on = (X >= lo[0]) & (X < hi[0]) & (Y >= lo[1]) & (Y < hi[1])
            # nearest circle: rows are sq apart and r < sq / 2, so only the nearest row counts
            i = np.clip(np.round(Y / sq), 0, b.rows - 1)
            j = np.clip(np.round((X - (i % 2) * sq) / (2 * sq)), 0, b.cols - 1)
            cx, cy = (2 * j + i % 2) * sq, i * sq
            val = np.where((X - cx) ** 2 + (Y - cy) ** 2 < r * r, 0.0, 1.0)
        return np.where(on, val, np.nan)

    def render(self, rvec: np.ndarray, tvec: np.ndarray, background: float = 0.45) -> np.ndarray:
        """Reflectance image (H, W) float32 in 0…1 of the board at world→camera pose."""
        R, _ = cv2.Rodrigues(np.asarray(rvec, np.float64).reshape(3, 1))
        H = np.column_stack([R[:, 0], R[:, 1], np.asarray(tvec, np.float64).ravel()])
        Hinv = np.linalg.inv(H)
        x, y = self._rays[:, 0], self._rays[:, 1]
        w = Hinv[2, 0] * x + Hinv[2, 1] * y + Hinv[2, 2]
        X = (Hinv[0, 0] * x + Hinv[0, 1] * y + Hinv[0, 2]) / w
        Y = (Hinv[1, 0] * x + Hinv[1, 1] * y + Hinv[1, 2]) / w
        val = self.reflectance(X, Y)
        val = np.where(np.isfinite(val) & (w > 0), val, background)
        s = self.supersample
        img = val.reshape(self.sensor.height, s, self.sensor.width, s).mean(axis=(1, 3))
        return img.astype(np.float32)


def rgb_look(reflectance: np.ndarray, rng: np.random.Generator, *, blur: float = 0.5,
             noise: float = 2.0) -> np.ndarray:
    """An 8-bit camera image: slight blur and sensor noise (in grey levels)."""
    img: np.ndarray = 20.0 + 215.0 * reflectance.astype(np.float64)
    if blur > 0:
        img = cv2.GaussianBlur(img, (0, 0), blur)
    img = img + rng.normal(0.0, noise, img.shape)
    return np.clip(img, 0, 255).round().astype(np.uint8)


def thermal_look(reflectance: np.ndarray, rng: np.random.Generator, *, hot: float = 31.0,
                 cold: float = 19.0, blur: float = 1.0, noise: float = 0.08) -> np.ndarray:
    """Temperatures (°C, float32) of a foil board: printed-black squares hot, foil cold.

    The contrast is inverted with respect to the visible image (white foil reflects the cold
    sky, the solid board emits), the optics blur the edges and the noise is NETD-like.
    """
    img: np.ndarray = cold + (hot - cold) * (1.0 - reflectance.astype(np.float64))
    if blur > 0:
        img = cv2.GaussianBlur(img, (0, 0), blur)
    img = img + rng.normal(0.0, noise, img.shape)
    return img.astype(np.float32)


def look_at_pose(center: np.ndarray, target: np.ndarray, roll_deg: float = 0.0,
                 up: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """World→camera ``(rvec, tvec)`` of a camera at ``center`` looking at ``target``.

    The world is the board frame (board on z = 0, the camera on the negative-z side, so that
    the board's x axis appears to the right and y downwards).
    """
    center = np.asarray(center, np.float64)
    z = np.asarray(target, np.float64) - center
    z /= np.linalg.norm(z)
    up = np.array([0.0, -1.0, 0.0]) if up is None else np.asarray(up, np.float64)
    x = np.cross(-up, z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    R = np.vstack([x, y, z])
    a = np.radians(roll_deg)
    Rz = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
    R = Rz @ R
    rvec, _ = cv2.Rodrigues(R)
    return rvec.ravel(), -R @ center


def board_views(board: Board, sensor: Sensor, count: int, rng: np.random.Generator, *,
                distance: tuple[float, float] = (0.6, 1.2), reach: float = 0.75,
                tilt_deg: float = 30.0) -> list[tuple[np.ndarray, np.ndarray]]:
    """Board poses ``(rvec, tvec)`` whose whole board stays in view, spread over the image.

    The board centre is aimed at points spread over ``reach`` of the half field of view, with
    random tilts up to ``tilt_deg`` and rolls up to 20°; poses whose corners leave the image
    (with a 3 % margin) are drawn again.
    """
    obj = board.object_points()
    centre = obj.mean(axis=0)
    w, h = sensor.width, sensor.height
    poses: list[tuple[np.ndarray, np.ndarray]] = []
    tries = 0
    while len(poses) < count and tries < 200 * count:
        tries += 1
        k = len(poses)
        # aim points on a spiral over the field of view
        a = 2.4 * k
        rad = reach * np.sqrt((k + 0.5) / count)
        su, sv = rad * np.cos(a), rad * np.sin(a)
        d = rng.uniform(*distance)
        tilt = np.radians(rng.uniform(-tilt_deg, tilt_deg, 2))
        # camera at distance d in front of the board centre, tilted, then panned
        R, _ = cv2.Rodrigues(np.array([tilt[0], tilt[1], np.radians(rng.uniform(-20, 20))]))
        t = np.array([su * d * (w / 2) / sensor.fx, sv * d * (h / 2) / sensor.fy, d])
        tvec = t - R @ centre
        rvec, _ = cv2.Rodrigues(R)
        proj, _ = cv2.projectPoints(obj, rvec, tvec, sensor.K, sensor.dist)
        p = proj.reshape(-1, 2)
        m = 0.03
        if (p[:, 0].min() > m * w and p[:, 0].max() < (1 - m) * w and p[:, 1].min() > m * h
                and p[:, 1].max() < (1 - m) * h):
            poses.append((rvec.ravel(), tvec))
    return poses
