"""Reprojection statistics per image: are the imported or computed poses right?

Sparse points are projected through the Rust core (:func:`thermogis.camera.project`) and
compared with their recorded 2D observations; with a cloud and no observations, the share of
points that land in front of each camera and inside its frame is reported instead.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np

from ..camera import project
from ..cameras import CameraSet
from ..errors import InputError
from ..progress import ProgressCallback, report
from .model import PoseModel


@dataclass
class ImageCheck:
    """Reprojection errors (px) of one image's observations, or its view of a cloud."""

    id: str
    observations: int
    median_px: float = math.nan
    mean_px: float = math.nan
    rms_px: float = math.nan
    p90_px: float = math.nan
    max_px: float = math.nan
    behind: int = 0  # observed points behind the camera: a flipped pose
    in_frame: float = math.nan  # share of cloud points inside the frame (cloud mode)


def reprojection_errors(model: PoseModel) -> np.ndarray:
    """Pixel distance between each observation and its point's projection (NaN if behind)."""
    cams = model.cameras
    err = np.full(len(model.observations), np.nan)
    for i, im in enumerate(cams.images):
        sel = np.nonzero(model.observations[:, 1] == i)[0]
        if not len(sel):
            continue
        uv, depth = project(cams.sensor_of(im), im.R, im.t,
                            model.points[model.observations[sel, 0]])
        e = np.linalg.norm(uv - model.uv[sel], axis=1)
        e[~(depth > 0)] = np.nan
        err[sel] = e
    return err


def check_model(model: PoseModel, progress: ProgressCallback | None = None) -> list[ImageCheck]:
    """Per-image reprojection statistics of a model's observations."""
    err = reprojection_errors(model)
    out = []
    n = len(model.cameras.images)
    for i, im in enumerate(model.cameras.images):
        report(progress, i / max(n, 1), im.id)
        e = err[model.observations[:, 1] == i]
        ok = e[np.isfinite(e)]
        c = ImageCheck(im.id, int(len(e)), behind=int(np.sum(~np.isfinite(e))))
        if len(ok):
            c.median_px = float(np.median(ok))
            c.mean_px = float(ok.mean())
            c.rms_px = float(np.sqrt((ok ** 2).mean()))
            c.p90_px = float(np.percentile(ok, 90))
            c.max_px = float(ok.max())
        out.append(c)
    report(progress, 1.0, "checked")
    return out


def check_cloud(cameras: CameraSet, xyz_local: np.ndarray, sample: int = 200_000,
                progress: ProgressCallback | None = None) -> list[ImageCheck]:
    """Per image, the share of (a sample of) cloud points in front and inside the frame."""
    pts = np.asarray(xyz_local, dtype=np.float64).reshape(-1, 3)
    if len(pts) > sample:
        pts = pts[np.random.default_rng(0).choice(len(pts), sample, replace=False)]
    out = []
    for i, im in enumerate(cameras.images):
        report(progress, i / max(len(cameras.images), 1), im.id)
        s = cameras.sensor_of(im)
        uv, depth = project(s, im.R, im.t, pts)
        inside = ((depth > 0) & (uv[:, 0] >= -0.5) & (uv[:, 0] <= s.width - 0.5)
                  & (uv[:, 1] >= -0.5) & (uv[:, 1] <= s.height - 0.5))
        out.append(ImageCheck(im.id, 0, in_frame=float(inside.mean()) if len(pts) else math.nan))
    report(progress, 1.0, "checked")
    return out


def summary(checks: list[ImageCheck], errors: np.ndarray | None = None) -> dict[str, float]:
    """Overall figures: observations, median / mean / RMS error (px), images checked."""
    d: dict[str, float] = {"images": float(len(checks)),
                           "observations": float(sum(c.observations for c in checks))}
    if errors is not None:
        ok = errors[np.isfinite(errors)]
        if len(ok):
            d.update(median_px=float(np.median(ok)), mean_px=float(ok.mean()),
                     rms_px=float(np.sqrt((ok ** 2).mean())))
    return d


# ------------------------------------------------------------ the check step (CLI and QGIS)

FIELDS = ("id", "observations", "median_px", "mean_px", "rms_px", "p90_px", "max_px", "behind",
          "in_frame")
CLOUD_FIELDS = ("id", "in_frame")
"""The columns that hold numbers when a cloud is checked (it has no observations)."""


@dataclass
class PoseCheck:
    """The cameras checked, one row per image, and (suite models) every observation's error."""

    cameras: CameraSet
    rows: list[ImageCheck]
    errors: np.ndarray | None = None

    def summary(self) -> dict[str, float]:
        """:func:`summary` of the rows and errors."""
        return summary(self.rows, self.errors)

    @property
    def fields(self) -> tuple[str, ...]:
        """The columns with values: every field for a model, ``id, in_frame`` for a cloud."""
        return FIELDS if self.errors is not None else CLOUD_FIELDS


def check_poses(path: str | os.PathLike[str], format: str = "cameras",  # noqa: A002
                *, cloud: str | os.PathLike[str] | None = None,
                images: str | os.PathLike[str] | None = None,
                list_file: str | os.PathLike[str] | None = None,
                tracks: str | os.PathLike[str] | None = None,
                progress: ProgressCallback | None = None) -> PoseCheck:
    """Check a cameras.json against a cloud (``format="cameras"``) or a suite's model."""
    if format == "cameras":
        if cloud is None:
            raise InputError("cameras.json holds no observations", path=path,
                             fix="give a cloud, or check the suite's model with its format")
        from ..cameras import read_cameras
        from ..cloud import read_cloud

        cams = read_cameras(path)
        c = read_cloud(cloud)
        return PoseCheck(cams, check_cloud(cams, c.xyz - cams.offset, progress=progress))
    from .importers import import_poses

    model = import_poses(path, format, images, list_file, tracks, None)
    if len(model.observations) == 0:
        raise InputError(f"the {format} model holds no 2D observations to check", path=path,
                         fix="give its observations (OpenSfM: --tracks tracks.csv), or check "
                             "the cameras.json it imports to against a cloud (--cloud)")
    return PoseCheck(model.cameras, check_model(model, progress=progress),
                     reprojection_errors(model))


def write_table(path: str | os.PathLike[str], rows: list[ImageCheck],
                fields: tuple[str, ...] = FIELDS) -> None:
    """The rows as CSV (columns ``fields``, by default :data:`FIELDS`), atomically."""
    import csv

    from ..atomic import atomic_path

    with atomic_path(path) as tmp, open(tmp, "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(fields)
        for r in rows:
            w.writerow([getattr(r, k) for k in fields])
