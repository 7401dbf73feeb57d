"""COLMAP sparse models: text and binary readers (cameras, images, points3D) and a text writer.

Formats as documented at colmap.github.io/format.html; binary layouts as in COLMAP's
``src/colmap/scene/reconstruction_io.cc``. Conventions are converted in
:mod:`thermogis.camera.conventions` (COLMAP keeps world→camera poses as ours, and puts pixel
centres at +0.5).
"""

from __future__ import annotations

import os
import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import BinaryIO

import numpy as np

from ..atomic import atomic_path, check_folder, ensure_folder, output_run
from ..camera import conventions as cv
from ..cameras import CameraSet, ImageEntry, Sensor
from ..errors import FormatError, InputError
from .model import PoseModel, image_path_for

INVALID_POINT = -1
_INVALID_U64 = 2**64 - 1


@dataclass
class ColmapCamera:
    """A COLMAP camera as stored."""

    id: int
    model: str
    width: int
    height: int
    params: list[float]


@dataclass
class ColmapImage:
    """A COLMAP image as stored (keypoints in COLMAP pixel coordinates)."""

    id: int
    qvec: np.ndarray
    tvec: np.ndarray
    camera_id: int
    name: str
    xys: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    point3d_ids: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))


@dataclass
class ColmapPoints:
    """COLMAP 3D points with their tracks ``(image id, keypoint index)``."""

    ids: np.ndarray
    xyz: np.ndarray
    rgb: np.ndarray
    error: np.ndarray
    tracks: list[np.ndarray]


@dataclass
class ColmapModel:
    """A whole COLMAP sparse model."""

    cameras: dict[int, ColmapCamera]
    images: dict[int, ColmapImage]
    points: ColmapPoints


def _empty_points() -> ColmapPoints:
    return ColmapPoints(np.zeros(0, np.int64), np.zeros((0, 3)), np.zeros((0, 3), np.uint8),
                        np.zeros(0), [])


# --- text ------------------------------------------------------------------------------------

def _lines(path: Path) -> list[str]:
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError("no such file", path=path,
                         fix="give a COLMAP sparse model folder") from None
    return [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]


def read_cameras_text(path: Path) -> dict[int, ColmapCamera]:
    """Parse ``cameras.txt``."""
    cams = {}
    for n, ln in enumerate(_lines(path)):
        f = ln.split()
        try:
            cams[int(f[0])] = ColmapCamera(int(f[0]), f[1], int(f[2]), int(f[3]),
                                           [float(v) for v in f[4:]])
        except (IndexError, ValueError):
            raise FormatError(f"bad camera line {n + 1}", path=path,
                              fix="CAMERA_ID MODEL WIDTH HEIGHT PARAMS[]") from None
    return cams


def read_images_text(path: Path) -> dict[int, ColmapImage]:
    """Parse ``images.txt`` (two lines per image)."""
    lines = []
    for ln in path.read_text(encoding="utf-8").splitlines() if path.exists() else []:
        if not ln.lstrip().startswith("#"):
            lines.append(ln)
    if not path.exists():
        raise InputError("no such file", path=path, fix="give a COLMAP sparse model folder")
    # drop trailing blank lines but keep empty POINTS2D lines (an image may have no keypoints)
    while lines and not lines[-1].strip():
        lines.pop()
    images = {}
    i = 0
    while i < len(lines):
        if not lines[i].strip():
            i += 1
            continue
        f = lines[i].split()
        try:
            im = ColmapImage(int(f[0]), np.array([float(v) for v in f[1:5]]),
                             np.array([float(v) for v in f[5:8]]), int(f[8]), " ".join(f[9:]))
            pts = lines[i + 1].split() if i + 1 < len(lines) else []
            a = np.array(pts, dtype=np.float64).reshape(-1, 3)
        except (IndexError, ValueError):
            raise FormatError(f"bad image record near line {i + 1}", path=path,
                              fix="IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME, then POINTS2D"
                              ) from None
        im.xys = a[:, :2].copy()
        im.point3d_ids = a[:, 2].astype(np.int64)
        images[im.id] = im
        i += 2
    return images


def read_points_text(path: Path) -> ColmapPoints:
    """Parse ``points3D.txt``."""
    ids, xyz, rgb, err, tracks = [], [], [], [], []
    for n, ln in enumerate(_lines(path)):
        f = ln.split()
        try:
            ids.append(int(f[0]))
            xyz.append([float(v) for v in f[1:4]])
            rgb.append([int(v) for v in f[4:7]])
            err.append(float(f[7]))
            tracks.append(np.array([int(v) for v in f[8:]], dtype=np.int64).reshape(-1, 2))
        except (IndexError, ValueError):
            raise FormatError(f"bad point line {n + 1}", path=path,
                              fix="POINT3D_ID X Y Z R G B ERROR TRACK[]") from None
    if not ids:
        return _empty_points()
    return ColmapPoints(np.array(ids, np.int64), np.array(xyz), np.array(rgb, np.uint8),
                        np.array(err), tracks)


# --- binary ----------------------------------------------------------------------------------

def _read(f: BinaryIO, fmt: str, path: Path) -> tuple:
    size = struct.calcsize(fmt)
    b = f.read(size)
    if len(b) != size:
        raise FormatError("truncated COLMAP binary file", path=path, fix="re-export the model")
    return struct.unpack(fmt, b)


def read_cameras_binary(path: Path) -> dict[int, ColmapCamera]:
    """Parse ``cameras.bin``."""
    cams = {}
    with open(path, "rb") as f:
        (n,) = _read(f, "<Q", path)
        for _ in range(n):
            cid, mid, w, h = _read(f, "<IiQQ", path)
            if mid not in cv.COLMAP_MODEL_NAMES:
                raise FormatError(f"unknown COLMAP camera model id {mid}", path=path,
                                  fix=f"use one of {', '.join(cv.COLMAP_SUPPORTED)}")
            model = cv.COLMAP_MODEL_NAMES[mid]
            k = cv.COLMAP_MODELS[model][1]
            cams[cid] = ColmapCamera(cid, model, w, h, list(_read(f, f"<{k}d", path)))
    return cams


def read_images_binary(path: Path) -> dict[int, ColmapImage]:
    """Parse ``images.bin``."""
    images = {}
    with open(path, "rb") as f:
        (n,) = _read(f, "<Q", path)
        for _ in range(n):
            v = _read(f, "<I7dI", path)
            name = bytearray()
            while True:
                c = f.read(1)
                if not c:
                    raise FormatError("truncated COLMAP binary file", path=path,
                                      fix="re-export the model")
                if c == b"\0":
                    break
                name += c
            (k,) = _read(f, "<Q", path)
            raw = np.frombuffer(f.read(24 * k), dtype=[("x", "<f8"), ("y", "<f8"), ("p", "<u8")])
            if len(raw) != k:
                raise FormatError("truncated COLMAP binary file", path=path,
                                  fix="re-export the model")
            pid = raw["p"].astype(np.int64)  # 2⁶⁴−1 (invalid) wraps to −1
            images[v[0]] = ColmapImage(v[0], np.array(v[1:5]), np.array(v[5:8]), v[8],
                                       name.decode("utf-8"),
                                       np.column_stack([raw["x"], raw["y"]]), pid)
    return images


def read_points_binary(path: Path) -> ColmapPoints:
    """Parse ``points3D.bin``."""
    ids, xyz, rgb, err, tracks = [], [], [], [], []
    with open(path, "rb") as f:
        (n,) = _read(f, "<Q", path)
        for _ in range(n):
            v = _read(f, "<Q3d3BdQ", path)
            ids.append(v[0])
            xyz.append(v[1:4])
            rgb.append(v[4:7])
            err.append(v[7])
            tr = np.frombuffer(f.read(8 * v[8]), dtype="<u4").astype(np.int64).reshape(-1, 2)
            tracks.append(tr)
    if not ids:
        return _empty_points()
    return ColmapPoints(np.array(ids, np.int64), np.array(xyz, float), np.array(rgb, np.uint8),
                        np.array(err), tracks)


# --- model -----------------------------------------------------------------------------------

def find_model_dir(path: str | os.PathLike[str]) -> Path:
    """The folder holding ``cameras.{txt,bin}``: ``path`` itself, ``sparse/``, or ``sparse/0``."""
    p = Path(path)
    for cand in (p, p / "sparse", p / "sparse" / "0", p / "0"):
        if (cand / "cameras.txt").exists() or (cand / "cameras.bin").exists():
            return cand
    raise InputError("no COLMAP model (cameras.txt or cameras.bin) found", path=p,
                     fix="point to the sparse model folder (e.g. sparse/0)")


def read_model(path: str | os.PathLike[str]) -> ColmapModel:
    """Read a COLMAP model folder, text or binary (text wins when both exist)."""
    d = find_model_dir(path)
    if (d / "cameras.txt").exists():
        cams = read_cameras_text(d / "cameras.txt")
        images = read_images_text(d / "images.txt")
        pts = (read_points_text(d / "points3D.txt") if (d / "points3D.txt").exists()
               else _empty_points())
    else:
        cams = read_cameras_binary(d / "cameras.bin")
        if not (d / "images.bin").exists():
            raise InputError("no images.bin beside cameras.bin", path=d,
                             fix="export the complete model")
        images = read_images_binary(d / "images.bin")
        pts = (read_points_binary(d / "points3D.bin") if (d / "points3D.bin").exists()
               else _empty_points())
    return ColmapModel(cams, images, pts)


def to_pose_model(model: ColmapModel, images: str | os.PathLike[str] | None = None,
                  sensor_prefix: str = "camera") -> PoseModel:
    """Our cameras (one sensor per COLMAP camera) with points and observations."""
    sensors: dict[str, Sensor] = {}
    used = {im.camera_id for im in model.images.values()}
    for cid, c in sorted(model.cameras.items()):
        if cid in used:
            try:
                sensors[f"{sensor_prefix}{cid}"] = cv.colmap_sensor(c.model, c.width, c.height,
                                                                    c.params)
            except FormatError as e:
                raise FormatError(f"camera {cid}: {e.what}", fix=e.fix) from None
    entries: list[ImageEntry] = []
    index: dict[int, int] = {}
    for iid, im in sorted(model.images.items(), key=lambda kv: kv[1].name):
        if im.camera_id not in model.cameras:
            raise FormatError(f"image {im.name!r} names unknown camera {im.camera_id}",
                              fix="export the complete model")
        R, t = cv.colmap_pose(im.qvec, im.tvec)
        name = Path(im.name).name
        index[iid] = len(entries)
        entries.append(ImageEntry(id=name, sensor=f"{sensor_prefix}{im.camera_id}",
                                  path=image_path_for(im.name, images), R=R, t=t))
    cams = CameraSet(sensors=sensors, images=entries)
    pts = model.points
    obs, uv = [], []
    pindex = {int(pid): k for k, pid in enumerate(pts.ids)}
    for iid, im in model.images.items():
        ok = im.point3d_ids >= 0
        for j in np.nonzero(ok)[0]:
            k = pindex.get(int(im.point3d_ids[j]))
            if k is not None:
                obs.append((k, index[iid]))
                uv.append(im.xys[j])
    return PoseModel(
        cameras=cams, points=pts.xyz.reshape(-1, 3), colors=pts.rgb.reshape(-1, 3),
        observations=np.array(obs, dtype=np.int64).reshape(-1, 2),
        uv=cv.colmap_to_pixel(np.array(uv, dtype=np.float64).reshape(-1, 2)),
    )


def import_colmap(path: str | os.PathLike[str], images: str | os.PathLike[str] | None = None
                  ) -> PoseModel:
    """Read a COLMAP sparse model (text or binary) into our conventions."""
    return to_pose_model(read_model(path), images)


def write_text(folder: str | os.PathLike[str], model: PoseModel) -> None:
    """Write ``cameras.txt``, ``images.txt`` and ``points3D.txt`` for a :class:`PoseModel`.

    Sensors become cameras 1…n (the simplest exact COLMAP model each), images 1…m in order;
    observations become POINTS2D with their point ids, so COLMAP reads the tracks back.
    """
    with output_run():
        folder = ensure_folder(check_folder(folder, names=TEXT_FILES))
        _write_text(folder, model)


TEXT_FILES = ("cameras.txt", "images.txt", "points3D.txt")
"""The files :func:`write_text` adds to its folder."""


def _write_text(folder: Path, model: PoseModel) -> None:
    cams = model.cameras
    cam_ids = {name: k + 1 for k, name in enumerate(cams.sensors)}
    lines = ["# Camera list with one line of data per camera:",
             "#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]",
             f"# Number of cameras: {len(cam_ids)}"]
    for name, s in cams.sensors.items():
        m, p = cv.sensor_to_colmap(s)
        lines.append(" ".join([str(cam_ids[name]), m, str(s.width), str(s.height)]
                              + [repr(float(v)) for v in p]))
    _write(folder / "cameras.txt", lines)

    obs = np.asarray(model.observations, dtype=np.int64).reshape(-1, 2)
    uv = cv.pixel_to_colmap(np.asarray(model.uv, dtype=np.float64).reshape(-1, 2))
    per_image: dict[int, list[int]] = {}
    for r, (_, img) in enumerate(obs):
        per_image.setdefault(int(img), []).append(r)
    point_tracks: dict[int, list[tuple[int, int]]] = {}
    lines = ["# Image list with two lines of data per image:",
             "#   IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME",
             "#   POINTS2D[] as (X, Y, POINT3D_ID)",
             f"# Number of images: {len(cams.images)}"]
    for i, im in enumerate(cams.images):
        q = cv.rotation_to_quaternion(im.R)
        lines.append(" ".join([str(i + 1)] + [repr(float(v)) for v in q]
                              + [repr(float(v)) for v in im.t]
                              + [str(cam_ids[im.sensor]), Path(im.path).name or im.id]))
        rows = per_image.get(i, [])
        pts2d = []
        for j, r in enumerate(rows):
            pid = int(obs[r, 0]) + 1
            pts2d.append(f"{float(uv[r, 0])!r} {float(uv[r, 1])!r} {pid}")
            point_tracks.setdefault(pid, []).append((i + 1, j))
        lines.append(" ".join(pts2d))
    _write(folder / "images.txt", lines)

    lines = ["# 3D point list with one line of data per point:",
             "#   POINT3D_ID, X, Y, Z, R, G, B, ERROR, TRACK[] as (IMAGE_ID, POINT2D_IDX)",
             f"# Number of points: {len(model.points)}"]
    colors = (np.asarray(model.colors).reshape(-1, 3) if len(model.colors) == len(model.points)
              else np.full((len(model.points), 3), 128, np.uint8))
    for k, (x, y, z) in enumerate(np.asarray(model.points).reshape(-1, 3)):
        tr = point_tracks.get(k + 1, [])
        r, g, b = (int(v) for v in colors[k])
        lines.append(" ".join([str(k + 1), repr(float(x)), repr(float(y)), repr(float(z)),
                               str(r), str(g), str(b), "0"]
                              + [f"{a} {j}" for a, j in tr]))
    _write(folder / "points3D.txt", lines)


def _write(path: Path, lines: list[str]) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text("\n".join(lines) + "\n", encoding="utf-8")
