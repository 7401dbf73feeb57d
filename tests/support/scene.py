"""A small analytic test scene: a box-shaped building on a ground plane, seen by a ring of
oblique thermal cameras, with known surface temperatures.

Images are rendered exactly (ray–plane/box intersection in NumPy, no fusion code involved), so
the scene is an independent check of the fusion and the input of ``make demo`` and ``make bench``
until the full survey simulator is used. Coordinates: a local frame with ``OFFSET`` added to
give EPSG:25832 (ETRS89 / UTM 32N) coordinates near Karlsruhe.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from thermogis.cameras import CameraSet, ImageEntry, Sensor, write_cameras
from thermogis.cloud import Cloud, write_cloud

CRS = "EPSG:25832"
OFFSET = np.array([456000.0, 5428000.0, 110.0])
GROUND_HALF = 20.0
BOX_LO = np.array([-4.0, -3.0, 0.0])
BOX_HI = np.array([4.0, 3.0, 6.0])
ROOF, WALL, GROUND = 64, 65, 2


def temperature(p: np.ndarray, part: np.ndarray) -> np.ndarray:
    """True surface temperature (°C) at local points ``p`` (N, 3) of the given class codes."""
    x, y, z = p[:, 0], p[:, 1], p[:, 2]
    t = np.where(part == GROUND, 1.0 + 0.08 * x + 0.03 * y, 0.0)
    t = np.where(part == ROOF, -2.0 + 0.25 * y + 0.1 * x, t)
    t = np.where(part == WALL, 9.0 + 0.5 * z + 0.05 * (x + y), t)
    return t.astype(np.float32)


def sample_cloud(spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """Points on the ground (outside the box) and the box's roof and walls, on grids."""
    g = np.arange(-GROUND_HALF, GROUND_HALF + 1e-9, spacing)
    gx, gy = np.meshgrid(g, g)
    ground = np.column_stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)])
    inside = ((ground[:, 0] > BOX_LO[0]) & (ground[:, 0] < BOX_HI[0])
              & (ground[:, 1] > BOX_LO[1]) & (ground[:, 1] < BOX_HI[1]))
    ground = ground[~inside]
    parts = [ground]
    codes = [np.full(len(ground), GROUND, np.uint8)]
    xs = np.arange(BOX_LO[0], BOX_HI[0] + 1e-9, spacing)
    ys = np.arange(BOX_LO[1], BOX_HI[1] + 1e-9, spacing)
    zs = np.arange(spacing, BOX_HI[2] - 1e-9, spacing)
    rx, ry = np.meshgrid(xs, ys)
    parts.append(np.column_stack([rx.ravel(), ry.ravel(), np.full(rx.size, BOX_HI[2])]))
    codes.append(np.full(rx.size, ROOF, np.uint8))
    for fixed_axis, value, a, b in ((1, BOX_LO[1], xs, zs), (1, BOX_HI[1], xs, zs),
                                    (0, BOX_LO[0], ys, zs), (0, BOX_HI[0], ys, zs)):
        u, w = np.meshgrid(a, b)
        pts = np.zeros((u.size, 3))
        free = 1 - fixed_axis
        pts[:, free] = u.ravel()
        pts[:, fixed_axis] = value
        pts[:, 2] = w.ravel()
        parts.append(pts)
        codes.append(np.full(u.size, WALL, np.uint8))
    return np.concatenate(parts), np.concatenate(codes)


def box_mesh() -> tuple[np.ndarray, np.ndarray]:
    """The scene as a triangle mesh (local coordinates): ground square, box roof and walls."""
    g = GROUND_HALF
    v = [[-g, -g, 0], [g, -g, 0], [g, g, 0], [-g, g, 0]]
    (x0, y0, _), (x1, y1, z1) = BOX_LO, BOX_HI
    v += [[x0, y0, 0], [x1, y0, 0], [x1, y1, 0], [x0, y1, 0],
          [x0, y0, z1], [x1, y0, z1], [x1, y1, z1], [x0, y1, z1]]
    f = [[0, 1, 2], [0, 2, 3], [8, 9, 10], [8, 10, 11]]
    for a, b in ((4, 5), (5, 6), (6, 7), (7, 4)):
        f += [[a, b, b + 4], [a, b + 4, a + 4]]
    return np.array(v, dtype=np.float64), np.array(f, dtype=np.uint32)


def look_at(center: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World→camera pose of a camera at ``center`` looking at ``target`` (image up ≈ world +z)."""
    fwd = target - center
    fwd /= np.linalg.norm(fwd)
    up = np.array([0.0, 0.0, 1.0])
    right = np.cross(fwd, up)
    if np.linalg.norm(right) < 1e-9:
        right = np.array([1.0, 0.0, 0.0])
    right /= np.linalg.norm(right)
    down = np.cross(fwd, right)
    R = np.vstack([right, down, fwd])
    return R, -R @ center


def ring_poses(n: int, radius: float, height: float) -> list[tuple[np.ndarray, np.ndarray]]:
    """``n`` cameras on a circle, looking at the box's centre; one more straight above."""
    poses = []
    for k in range(n):
        a = 2 * math.pi * k / n
        c = np.array([radius * math.cos(a), radius * math.sin(a), height])
        poses.append(look_at(c, np.array([0.0, 0.0, 2.0])))
    return poses


def render(sensor: Sensor, R: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Temperature image (f32 °C, NaN = sky) and hit points of an undistorted sensor."""
    h, w = sensor.height, sensor.width
    u, v = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
    d_cam = np.stack([(u - sensor.cx) / sensor.fx, (v - sensor.cy) / sensor.fy,
                      np.ones_like(u)], axis=-1).reshape(-1, 3)
    d = d_cam @ R
    o = -R.T @ t
    best = np.full(len(d), np.inf)
    code = np.zeros(len(d), np.uint8)
    with np.errstate(divide="ignore", invalid="ignore"):
        # ground plane z = 0
        s = -o[2] / d[:, 2]
        hit = o + s[:, None] * d
        ok = (s > 0) & (np.abs(hit[:, 0]) <= GROUND_HALF) & (np.abs(hit[:, 1]) <= GROUND_HALF)
        best = np.where(ok, s, best)
        code = np.where(ok, GROUND, code)
        # box faces
        for axis in range(3):
            for value in (BOX_LO[axis], BOX_HI[axis]):
                if axis == 2 and value == 0.0:
                    continue
                s = (value - o[axis]) / d[:, axis]
                hit = o + s[:, None] * d
                others = [k for k in range(3) if k != axis]
                ok = s > 0
                for k in others:
                    ok &= (hit[:, k] >= BOX_LO[k] - 1e-9) & (hit[:, k] <= BOX_HI[k] + 1e-9)
                closer = ok & (s < best)
                best = np.where(closer, s, best)
                code = np.where(closer, ROOF if axis == 2 else WALL, code)
    p = o + np.where(np.isfinite(best), best, 0.0)[:, None] * d
    img = temperature(p, code)
    img[code == 0] = np.nan
    return img.reshape(h, w), p.reshape(h, w, 3)


@dataclass
class BoxScene:
    """The scene's cloud (CRS coordinates), cameras (images on disk) and truth per point."""

    cloud: Cloud
    cameras: CameraSet
    truth: np.ndarray
    part: np.ndarray
    local: np.ndarray


def thermal_sensor(width: int = 640, height: int = 512, f: float = 1090.0) -> Sensor:
    """A FLIR-Duo-Pro-R-like thermal sensor (640×512, f ≈ 1090 px), undistorted."""
    return Sensor(width, height, f, f, (width - 1) / 2, (height - 1) / 2)


def make_box_scene(
    out_dir: str | Path,
    *,
    spacing: float = 0.25,
    n_cameras: int = 12,
    radius: float = 25.0,
    height: float = 22.0,
    sensor: Sensor | None = None,
    write_files: bool = True,
) -> BoxScene:
    """Build the scene; with ``write_files`` write ``thermal/*.tiff``, ``cameras.json`` and
    ``cloud.laz`` under ``out_dir``."""
    import tifffile

    from thermogis.atomic import atomic_path, ensure_folder

    out = Path(out_dir)
    sensor = sensor or thermal_sensor()
    local, part = sample_cloud(spacing)
    truth = temperature(local, part)
    images = []
    if write_files:
        ensure_folder(ensure_folder(out) / "thermal")
    for k, (R, t) in enumerate(ring_poses(n_cameras, radius, height)):
        img, _ = render(sensor, R, t)
        name = f"thermal/{k:04d}.tiff"
        if write_files:
            with atomic_path(out / name) as tmp:
                tifffile.imwrite(tmp, img)
        images.append(ImageEntry(id=f"{k:04d}", sensor="thermal", path=name, R=R, t=t))
    cameras = CameraSet(sensors={"thermal": sensor}, images=images, crs=CRS, offset=OFFSET.copy(),
                        root=out.resolve())
    import pyproj

    cloud = Cloud(xyz=local + OFFSET, crs=pyproj.CRS.from_user_input(CRS), classification=part)
    if write_files:
        write_cameras(out / "cameras.json", cameras)
        write_cloud(out / "cloud.laz", cloud)
        cloud.path = out / "cloud.laz"
    return BoxScene(cloud=cloud, cameras=cameras, truth=truth, part=part, local=local)


def random_box_scene(folder: Path, seed: int, *, ground: int, face: int, sensor: Sensor,
                     cameras: int, nodata: float = 0.0) -> tuple[np.ndarray, CameraSet]:
    """Random points (no grid ties) on the ground, the roof and one wall of the box scene, and
    ``cameras`` images rendered analytically from random oblique views into ``folder/t``
    (a share ``nodata`` of their pixels NaN)."""
    import tifffile

    rng = np.random.default_rng(seed)
    g = np.column_stack([rng.uniform(-12, 12, ground), rng.uniform(-12, 12, ground),
                         np.zeros(ground)])
    g = g[~((np.abs(g[:, 0]) < 4) & (np.abs(g[:, 1]) < 3))]
    roof = np.column_stack([rng.uniform(-4, 4, face), rng.uniform(-3, 3, face), np.full(face, 6.0)])
    wall = np.column_stack([rng.uniform(-4, 4, face), np.full(face, -3.0), rng.uniform(0, 6, face)])
    pts = np.concatenate([g, roof, wall])
    images = []
    (folder / "t").mkdir()
    for k in range(cameras):
        a = rng.uniform(0, 2 * np.pi)
        c = np.array([18 * np.cos(a), 18 * np.sin(a), rng.uniform(12, 20)])
        R, t = look_at(c, rng.normal(0, 1, 3) + [0, 0, 2])
        img, _ = render(sensor, R, t)
        if nodata:
            img[rng.uniform(size=img.shape) < nodata] = np.nan
        tifffile.imwrite(folder / f"t/{k}.tiff", img)
        images.append(ImageEntry(str(k), "thermal", f"t/{k}.tiff", R, t))
    return pts, CameraSet({"thermal": sensor}, images, root=folder)
