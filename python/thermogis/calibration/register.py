"""Warp thermal images onto their RGB images, for inspection and 4-channel RGB+T datasets.

For every RGB pixel the thermal pixel seeing the same scene point is found either

* through the **rig** and an assumed scene plane facing the RGB camera at ``distance`` metres
  (``None`` = far away: only the rotation matters, the far-field limit), or
* through the calibrated **homography** (undistorted RGB → undistorted thermal pixels), exact
  for the calibration board's distance.

Lens distortion of both cameras is honoured. Temperatures are sampled bilinearly; RGB pixels
that the thermal camera does not see get NaN.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np

from ..atomic import atomic_path, ensure_folder, output_run
from ..cameras import RigEntry, Sensor
from ..errors import InputError
from ..images import require_complete_jpeg
from ..progress import ProgressCallback, report
from .boards import list_images, to_8bit
from .opencv import undistort_points
from .rig import apply_homography, pair_images

METHODS = ("rig", "homography")


def _rgb_rays(rgb: Sensor) -> np.ndarray:
    """Undistorted normalised coordinates (H·W, 2) of every RGB pixel centre."""
    uu, vv = np.meshgrid(np.arange(rgb.width, dtype=np.float64),
                         np.arange(rgb.height, dtype=np.float64))
    pts = np.column_stack([uu.ravel(), vv.ravel()]).reshape(-1, 1, 2)
    crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 30, 1e-10)
    return undistort_points(pts, rgb.K, rgb.dist, None, crit).reshape(-1, 2)


def _field_radius(sensor: Sensor) -> float:
    """Largest undistorted normalised radius of the sensor's image border."""
    w, h = sensor.width, sensor.height
    u = np.concatenate([np.linspace(-0.5, w - 0.5, 33), np.full(33, w - 0.5),
                        np.linspace(-0.5, w - 0.5, 33), np.full(33, -0.5)])
    v = np.concatenate([np.full(33, -0.5), np.linspace(-0.5, h - 0.5, 33),
                        np.full(33, h - 0.5), np.linspace(-0.5, h - 0.5, 33)])
    crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 40, 1e-12)
    xy = undistort_points(np.column_stack([u, v]).reshape(-1, 1, 2), sensor.K, sensor.dist,
                          None, crit).reshape(-1, 2)
    return float(np.sqrt((xy ** 2).sum(axis=1)).max())


def registration_maps(
    rgb: Sensor, thermal: Sensor, *, rig: RigEntry | None = None, distance: float | None = None,
    homography: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Thermal pixel coordinates ``(map_u, map_v)`` (float32, RGB image shape) of every RGB pixel.

    Give either ``rig`` (with ``distance`` in metres along the RGB optical axis, ``None`` for
    infinity) or ``homography``.
    """
    xy = _rgb_rays(rgb)
    if homography is not None:
        und = np.column_stack([xy, np.ones(len(xy))]) @ rgb.K.T
        tu = apply_homography(np.asarray(homography, np.float64), und[:, :2])
        pts = np.column_stack([tu, np.ones(len(tu))]) @ np.linalg.inv(thermal.K).T
    elif rig is not None:
        rays = np.column_stack([xy, np.ones(len(xy))])
        if distance is None:
            pts = rays @ rig.R.T  # direction only: parallax vanishes far away
        else:
            if not distance > 0:
                raise InputError("the scene distance must be positive",
                                 fix="give --distance in metres, or leave it out for far field")
            pts = (distance * rays) @ rig.R.T + rig.t
    else:
        raise ValueError("give rig or homography")
    # Rays far outside the thermal field of view are dropped before distorting: the
    # Brown–Conrady polynomial folds back there and would paint ghosts into the frame.
    th = np.full((len(pts), 2), np.nan)
    front = pts[:, 2] > 1e-9
    r2 = np.full(len(pts), np.inf)
    r2[front] = (pts[front, 0] ** 2 + pts[front, 1] ** 2) / pts[front, 2] ** 2
    keep = front & (r2 <= (1.1 * _field_radius(thermal)) ** 2)
    from ..camera import project  # the project's camera model (Rust core), as fusion uses it

    th[keep] = project(thermal, np.eye(3), np.zeros(3), pts[keep])[0]
    shape = (rgb.height, rgb.width)
    return (th[:, 0].reshape(shape).astype(np.float32),
            th[:, 1].reshape(shape).astype(np.float32))


def warp_thermal(thermal_img: np.ndarray, maps: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    """Sample a thermal image (°C) at the mapped positions: float32, NaN outside its frame."""
    src = np.ascontiguousarray(thermal_img, dtype=np.float32)
    mu, mv = maps
    out = cv2.remap(src, np.nan_to_num(mu, nan=-1e6), np.nan_to_num(mv, nan=-1e6),
                    interpolation=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT,
                    borderValue=float("nan"))
    h, w = src.shape[:2]
    outside = ~((mu >= -0.5) & (mu <= w - 0.5) & (mv >= -0.5) & (mv <= h - 0.5))
    out[outside] = np.nan
    return out


def overlay(rgb: np.ndarray, temp: np.ndarray, alpha: float = 0.5) -> np.ndarray:
    """An 8-bit BGR inspection image: the RGB image blended with the warped thermal colours."""
    base = rgb if rgb.ndim == 3 else cv2.cvtColor(rgb, cv2.COLOR_GRAY2BGR)
    base = to_8bit(base) if base.dtype != np.uint8 else base
    col = cv2.applyColorMap(to_8bit(temp, 1.0, 99.0), cv2.COLORMAP_INFERNO)
    seen = np.isfinite(temp)[:, :, None]
    mixed = cv2.addWeighted(base, 1.0 - alpha, col, alpha, 0.0)
    return np.where(seen, mixed, base)


def read_thermal(path: Path) -> np.ndarray:
    """A thermal image as float32: temperatures when a reader knows the file, else grey values."""
    from ..errors import FormatError
    from ..images import read_temperature

    try:
        return read_temperature(path)
    except FormatError:
        require_complete_jpeg(path, fix="copy the image again, or remove it from the folder")
        img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        if img is None:
            raise FormatError("not a readable thermal image", path=path,
                              fix="give radiometric JPEGs or float °C TIFFs") from None
        if img.ndim == 3:
            img = cv2.cvtColor(img[:, :, :3], cv2.COLOR_BGR2GRAY)
        return img.astype(np.float32)


def register_pairs(
    rgb: Sequence[Path] | str | os.PathLike[str], thermal: Sequence[Path] | str | os.PathLike[str],
    out_dir: str | os.PathLike[str], rgb_sensor: Sensor, thermal_sensor: Sensor, *,
    rig: RigEntry | None = None, distance: float | None = None,
    homography: np.ndarray | None = None, write_overlay: bool = True,
    progress: ProgressCallback | None = None,
) -> tuple[list[Path], list[str]]:
    """Warp every thermal image onto its RGB partner and write ``<name>.rgbt.tif``.

    The TIFF holds four float32 bands (R, G, B as read, temperature in °C with NaN where the
    thermal camera does not see); ``<name>.overlay.png`` is an inspection blend. ``rgb`` and
    ``thermal`` are folders or lists of files. Returns the files written and warnings (images
    without a partner, sizes that do not match the sensors).
    """
    rgb_paths = list_images(rgb) if isinstance(rgb, (str, os.PathLike)) else list(rgb)
    th_paths = list_images(thermal) if isinstance(thermal, (str, os.PathLike)) else list(thermal)
    pairs, lone_rgb, lone_th = pair_images(rgb_paths, th_paths)
    if not pairs:
        raise InputError("no RGB / thermal image pairs (they pair by name)", path=out_dir,
                         fix="name pairs alike (e.g. 0001_W.jpg / 0001_T.jpg)")
    warnings = [f"no partner, skipped: {p.name}" for p in lone_rgb + lone_th]
    with output_run():
        return _register(pairs, Path(out_dir), rgb_sensor, thermal_sensor, rig, distance,
                         homography, write_overlay, warnings, progress)


def _register(pairs: list[tuple[str, Path, Path]], out_dir: Path, rgb_sensor: Sensor,
              thermal_sensor: Sensor, rig: RigEntry | None, distance: float | None,
              homography: np.ndarray | None, write_overlay: bool, warnings: list[str],
              progress: ProgressCallback | None) -> tuple[list[Path], list[str]]:
    import tifffile

    ensure_folder(out_dir)
    maps = registration_maps(rgb_sensor, thermal_sensor, rig=rig, distance=distance,
                             homography=homography)
    written = []
    for i, (key, rp, tp) in enumerate(pairs):
        report(progress, i / len(pairs), f"registering {tp.name}")
        require_complete_jpeg(rp, fix="copy the image again, or remove it from the folder")
        img = cv2.imread(str(rp), cv2.IMREAD_UNCHANGED)
        if img is None:
            raise InputError("not a readable image", path=rp, fix="give JPEG/PNG/TIFF RGB images")
        temp = read_thermal(tp)
        if img.shape[:2] != (rgb_sensor.height, rgb_sensor.width) or temp.shape[:2] != (
                thermal_sensor.height, thermal_sensor.width):
            warnings.append(f"{key}: image sizes {img.shape[1]}×{img.shape[0]} / "
                            f"{temp.shape[1]}×{temp.shape[0]} do not match the sensors, skipped")
            continue
        warped = warp_thermal(temp, maps)
        colour = img if img.ndim == 3 else cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)
        rgbf = colour[:, :, 2::-1].astype(np.float32)
        stack = np.dstack([rgbf, warped]).astype(np.float32)
        target = out_dir / f"{rp.stem}.rgbt.tif"
        with atomic_path(target) as tmp:
            tifffile.imwrite(tmp, stack, photometric="rgb", extrasamples=["unspecified"],
                             metadata=None)
        written.append(target)
        if write_overlay:
            target = out_dir / f"{rp.stem}.overlay.png"
            with atomic_path(target) as tmp:
                cv2.imwrite(str(tmp), overlay(colour, warped))
            written.append(target)
    report(progress, 1.0, f"registered {len(pairs)} pairs")
    return written, warnings
