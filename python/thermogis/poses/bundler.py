"""Bundler ``bundle.out`` (v0.3) with its image list, importer and writer.

Format: Snavely, "Bundler v0.4 User's Manual" (bundle file v0.3): ``# Bundle file v0.3``,
``num_cameras num_points``, per camera ``f k1 k2`` / 3 rows of R / t, per point position, colour
and view list ``n (camera key x y)*`` with x, y from the image centre, y up. A camera with f = 0
was not registered and is skipped. Conversions: :func:`thermogis.camera.conventions.bundler_camera`.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..atomic import atomic_path, output_run
from ..camera import conventions as cv
from ..cameras import CameraSet, ImageEntry, Sensor
from ..errors import FormatError, InputError
from .exif import read_exif
from .model import PoseModel, image_path_for


def read_list(path: str | os.PathLike[str]) -> list[str]:
    """Image paths of a Bundler list file (first field of each line)."""
    p = Path(path)
    try:
        lines = p.read_text(encoding="utf-8").splitlines()
    except FileNotFoundError:
        raise InputError("no such file", path=p,
                         fix="give the Bundler image list (--list)") from None
    return [ln.split()[0] for ln in lines if ln.strip()]


def import_bundler(path: str | os.PathLike[str], list_file: str | os.PathLike[str] | None = None,
                   images: str | os.PathLike[str] | None = None,
                   sizes: dict[str, tuple[int, int]] | None = None) -> PoseModel:
    """Read ``bundle.out``; image sizes come from ``sizes`` or from the image files.

    ``list_file`` defaults to ``list.txt`` beside the bundle file. Images are looked up in
    ``images`` (by file name) or relative to the list file.
    """
    p = Path(path)
    try:
        tokens_lines = p.read_text(encoding="utf-8").splitlines()
    except FileNotFoundError:
        raise InputError("no such file", path=p, fix="give bundle.out") from None
    if not tokens_lines or not tokens_lines[0].startswith("# Bundle file v0.3"):
        raise FormatError("not a Bundler v0.3 file (first line '# Bundle file v0.3')", path=p,
                          fix="give bundle.out written by Bundler or OpenMVG/ODM")
    tok = " ".join(tokens_lines[1:]).split()
    lst = Path(list_file) if list_file is not None else p.parent / "list.txt"
    names = read_list(lst)
    try:
        it = iter(tok)
        nc, npts = int(next(it)), int(next(it))
        raw_cams = []
        for _ in range(nc):
            f, k1, k2 = (float(next(it)) for _ in range(3))
            R = np.array([float(next(it)) for _ in range(9)]).reshape(3, 3)
            t = np.array([float(next(it)) for _ in range(3)])
            raw_cams.append((f, k1, k2, R, t))
        pts, cols, views = [], [], []
        for _ in range(npts):
            pts.append([float(next(it)) for _ in range(3)])
            cols.append([int(float(next(it))) for _ in range(3)])
            n = int(next(it))
            views.append([(int(next(it)), int(next(it)), float(next(it)), float(next(it)))
                          for _ in range(n)])
    except (StopIteration, ValueError):
        raise FormatError("truncated or malformed bundle file", path=p,
                          fix="re-export it") from None
    if len(names) != nc:
        raise FormatError(f"the list names {len(names)} images but the bundle has {nc} cameras",
                          path=lst, fix="give the list file that belongs to this bundle")
    sensors: dict[str, Sensor] = {}
    entries: list[ImageEntry] = []
    index: dict[int, int] = {}
    skipped: list[str] = []
    for k, (f, k1, k2, R, t) in enumerate(raw_cams):
        name = Path(names[k]).name
        if f == 0:
            skipped.append(name)
            continue
        if sizes is not None and name in sizes:
            w, h = sizes[name]
        else:
            img = Path(images) / name if images is not None else lst.parent / names[k]
            if not img.exists():
                raise InputError(f"image {name!r} not found (Bundler files hold no image size)",
                                 path=img, fix="give the image folder with --images")
            e = read_exif(img)
            w, h = e.width, e.height
        s, Rc, tc = cv.bundler_camera(f, k1, k2, R, t, w, h)
        sensors[name] = s  # Bundler estimates intrinsics per image
        index[k] = len(entries)
        entries.append(ImageEntry(id=name, sensor=name, path=image_path_for(
            name if images is not None else names[k], images), R=Rc, t=tc))
    obs, uv = [], []
    for j, vs in enumerate(views):
        for cam, _key, x, y in vs:
            if cam in index:
                s = sensors[entries[index[cam]].sensor]
                obs.append((j, index[cam]))
                uv.append(cv.bundler_to_pixel(np.array([[x, y]]), s.width, s.height)[0])
    return PoseModel(CameraSet(sensors=sensors, images=entries),
                     points=np.array(pts, dtype=np.float64).reshape(-1, 3),
                     colors=np.clip(np.array(cols), 0, 255).astype(np.uint8).reshape(-1, 3),
                     observations=np.array(obs, dtype=np.int64).reshape(-1, 2),
                     uv=np.array(uv, dtype=np.float64).reshape(-1, 2), skipped=skipped)


def write_bundler(path: str | os.PathLike[str], list_path: str | os.PathLike[str],
                  model: PoseModel) -> None:
    """Write ``bundle.out`` and its list (sensors must be Bundler-representable)."""
    cams = model.cameras
    lines = ["# Bundle file v0.3", f"{len(cams.images)} {len(model.points)}"]
    for im in cams.images:
        f, k1, k2, R, t = cv.camera_to_bundler(cams.sensors[im.sensor], im.R, im.t)
        lines.append(f"{float(f)!r} {float(k1)!r} {float(k2)!r}")
        lines += [" ".join(repr(float(v)) for v in row) for row in R]
        lines.append(" ".join(repr(float(v)) for v in t))
    for j, X in enumerate(model.points):
        lines.append(" ".join(repr(float(v)) for v in X))
        c = model.colors[j] if len(model.colors) == len(model.points) else (128, 128, 128)
        lines.append(" ".join(str(int(v)) for v in c))
        rows = np.nonzero(model.observations[:, 0] == j)[0]
        vs = []
        for r in rows:
            i = int(model.observations[r, 1])
            s = cams.sensors[cams.images[i].sensor]
            u, v = model.uv[r]
            x, y = float(u - (s.width - 1) / 2.0), float((s.height - 1) / 2.0 - v)
            vs.append(f"{i} {r} {x!r} {y!r}")
        lines.append(" ".join([str(len(vs))] + vs))
    with output_run():  # both files or neither
        with atomic_path(path) as tmp:
            tmp.write_text("\n".join(lines) + "\n", encoding="utf-8")
        with atomic_path(list_path) as tmp:
            tmp.write_text("\n".join(im.path for im in cams.images) + "\n", encoding="utf-8")
