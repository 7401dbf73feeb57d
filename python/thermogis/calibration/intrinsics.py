"""Intrinsic calibration of one camera from a folder of board images (OpenCV, Zhang's method).

The distortion model is the project's (DESIGN.md §3): Brown–Conrady ``k1 k2 p1 p2 k3`` as in
``cv2.projectPoints``. Views whose board is not found are listed and skipped, images whose size
differs from the others' are left out with a message naming them, views with an outlying
reprojection error are rejected one at a time, and a coverage check warns when the corners do
not reach the image edges (where the distortion would otherwise be extrapolated).
"""

from __future__ import annotations

import os
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from ..cameras import Sensor
from ..errors import InputError
from ..progress import ProgressCallback, report, scaled
from .boards import Board, Detection, detect, image_size, list_images, read_board_image

NOT_FOUND = "board not found"
WRONG_SIZE = "wrong size"
OUTLIER = "outlier"
USED = "used"


@dataclass
class View:
    """One board image: where it is, its size, what was detected and how it was used."""

    name: str
    size: tuple[int, int]
    detection: Detection | None
    path: Path | None = None
    status: str = ""
    rms: float | None = None
    rvec: np.ndarray | None = None
    tvec: np.ndarray | None = None

    def to_dict(self) -> dict[str, Any]:
        """The view as a report entry."""
        return {"name": self.name, "size": list(self.size), "status": self.status,
                "method": None if self.detection is None else self.detection.method,
                "rms_px": None if self.rms is None else round(float(self.rms), 4)}


@dataclass
class IntrinsicsResult:
    """A calibrated sensor with its errors, per-view details and warnings."""

    sensor: Sensor
    rms: float
    views: list[View]
    board: Board
    warnings: list[str] = field(default_factory=list)
    coverage: dict[str, Any] = field(default_factory=dict)

    @property
    def used(self) -> list[View]:
        """The views the calibration rests on."""
        return [v for v in self.views if v.status == USED]

    def to_dict(self) -> dict[str, Any]:
        """Everything as a JSON-ready report."""
        return {"board": {"pattern": self.board.pattern, "cols": self.board.cols,
                          "rows": self.board.rows, "square": self.board.square},
                "sensor": self.sensor.to_dict(), "rms_px": round(float(self.rms), 4),
                "views_used": len(self.used), "views_total": len(self.views),
                "coverage": self.coverage, "warnings": list(self.warnings),
                "views": [v.to_dict() for v in self.views]}


def detect_views(
    paths: Sequence[str | os.PathLike[str]], board: Board, *, thermal: bool | None = None,
    progress: ProgressCallback | None = None,
) -> list[View]:
    """Read each image and detect the board in it (``detection`` is ``None`` when not found)."""
    views = []
    for i, p in enumerate(paths):
        p = Path(p)
        report(progress, i / max(len(paths), 1), f"detecting the board in {p.name}")
        img = read_board_image(p, thermal=bool(thermal))
        views.append(View(name=p.name, size=image_size(img), path=p,
                          detection=detect(img, board, thermal=thermal)))
    report(progress, 1.0, "detection done")
    return views


def _check_sizes(views: list[View], size: tuple[int, int] | None) -> tuple[tuple[int, int],
                                                                             list[str]]:
    """Mark views of an unexpected size; return the size kept and the warnings."""
    counts = Counter(v.size for v in views)
    if size is None:
        size = max(counts, key=lambda s: (counts[s], s))
    odd = [v for v in views if v.size != size]
    warnings = []
    if odd:
        by_size: dict[tuple[int, int], list[str]] = {}
        for v in odd:
            v.status = WRONG_SIZE
            by_size.setdefault(v.size, []).append(v.name)
        for s, names in sorted(by_size.items()):
            warnings.append(
                f"{', '.join(names)} {'is' if len(names) == 1 else 'are'} {s[0]}×{s[1]}, not "
                f"{size[0]}×{size[1]} like the other {len(views) - len(odd)} image(s): left out "
                f"(a calibration holds for one image size; resize or crop them only if they are "
                f"the same camera's full frames)")
    return size, warnings


def coverage(points: np.ndarray, size: tuple[int, int], edge_margin: float = 0.1,
             cells: int = 5) -> tuple[dict[str, Any], list[str]]:
    """How far the corners reach towards each image edge, and a cells × cells occupancy.

    Returns the figures and warnings for each edge the corners stay further than
    ``edge_margin`` (fraction of the width or height) from.
    """
    w, h = size
    u, v = points[:, 0], points[:, 1]
    gaps = {"left": float((u.min() + 0.5) / w), "right": float((w - 0.5 - u.max()) / w),
            "top": float((v.min() + 0.5) / h), "bottom": float((h - 0.5 - v.max()) / h)}
    cu = np.clip(((u + 0.5) / w * cells).astype(int), 0, cells - 1)
    cv = np.clip(((v + 0.5) / h * cells).astype(int), 0, cells - 1)
    occupied = len(set(zip(cu.tolist(), cv.tolist(), strict=True)))
    info = {"edge_gap_fraction": {k: round(g, 4) for k, g in gaps.items()},
            "cells_occupied": f"{occupied}/{cells * cells}"}
    warnings = []
    far = [k for k, g in gaps.items() if g > edge_margin]
    if far:
        detail = ", ".join(f"{k} {100 * gaps[k]:.0f} %" for k in far)
        warnings.append(f"the board corners do not reach the image edges ({detail} of the image "
                        f"left uncovered): the distortion there is extrapolated — add views with "
                        f"the board near the {', '.join(far)} edge(s)")
    if occupied < cells * cells * 0.6:
        warnings.append(f"the corners fill only {occupied} of {cells * cells} image cells: move "
                        f"the board over the whole field of view")
    return info, warnings


def view_errors(obj: np.ndarray, pts: np.ndarray, rvec: np.ndarray, tvec: np.ndarray,
                sensor: Sensor) -> np.ndarray:
    """Per-point reprojection error (px) of a board view."""
    proj, _ = cv2.projectPoints(obj, rvec, tvec, sensor.K, sensor.dist)
    return np.linalg.norm(proj.reshape(-1, 2) - pts, axis=1)


def _calibrate(obj: np.ndarray, pts: list[np.ndarray], size: tuple[int, int],
               flags: int) -> tuple[float, Sensor, list[np.ndarray], list[np.ndarray]]:
    crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 200, 1e-12)
    rms, K, dist, rvecs, tvecs = cv2.calibrateCamera(
        [obj.astype(np.float32)] * len(pts), [p.astype(np.float32).reshape(-1, 1, 2) for p in pts],
        size, None, None, flags=flags, criteria=crit)
    d = np.zeros(5)
    d[: min(5, dist.size)] = dist.ravel()[:5]
    sensor = Sensor(width=size[0], height=size[1], fx=float(K[0, 0]), fy=float(K[1, 1]),
                    cx=float(K[0, 2]), cy=float(K[1, 2]), k1=float(d[0]), k2=float(d[1]),
                    p1=float(d[2]), p2=float(d[3]), k3=float(d[4]))
    return float(rms), sensor, [r.ravel() for r in rvecs], [t.ravel() for t in tvecs]


def calibrate_views(
    views: list[View], board: Board, *, size: tuple[int, int] | None = None, min_views: int = 5,
    outlier_factor: float = 2.5, outlier_floor_px: float = 0.3, fix_k3: bool = False,
    edge_margin: float = 0.1, where: str | os.PathLike[str] | None = None,
    progress: ProgressCallback | None = None,
) -> IntrinsicsResult:
    """Calibrate from detected views (see :func:`detect_views`).

    Parameters
    ----------
    size
        The image size ``(width, height)`` to calibrate for; default the most common one.
        Views of another size are left out with a warning naming them.
    min_views
        Fewest usable views accepted; fewer raise :class:`InputError` saying how many are needed.
    outlier_factor, outlier_floor_px
        The worst view is rejected (and the calibration repeated) while its RMS exceeds both
        ``outlier_factor`` × the median view RMS and ``outlier_floor_px``, and more than
        ``min_views`` views remain.
    fix_k3
        Hold k3 at 0 (for few views or narrow lenses).
    """
    if not views:
        raise InputError("no board images given", path=where, fix="give a folder of board images")
    for v in views:
        v.status, v.rms = "", None
    size, warnings = _check_sizes(views, size)
    missing = [v.name for v in views if v.detection is None and v.status != WRONG_SIZE]
    for v in views:
        if v.detection is None and v.status != WRONG_SIZE:
            v.status = NOT_FOUND
    if missing:
        warnings.append(f"the {board.describe()} was not found (or not whole) in "
                        f"{len(missing)} image(s), skipped: {', '.join(missing)}")
    good = [v for v in views if v.status == ""]
    if len(good) < min_views:
        raise InputError(
            f"only {len(good)} of {len(views)} images show a usable {board.describe()} at "
            f"{size[0]}×{size[1]}; at least {min_views} are needed", path=where,
            fix="take more views of the whole board (check --cols/--rows count inner corners)")
    obj = board.object_points()
    flags = cv2.CALIB_FIX_K3 if fix_k3 else 0
    rejected: list[View] = []
    while True:
        report(progress, 0.1 + 0.8 * len(rejected) / max(len(views), 1),
               f"calibrating from {len(good)} views")
        rms, sensor, rvecs, tvecs = _calibrate(obj, [v.detection.points for v in good],  # type: ignore[union-attr]
                                               size, flags)
        for v, r, t in zip(good, rvecs, tvecs, strict=True):
            e = view_errors(obj, v.detection.points, r, t, sensor)  # type: ignore[union-attr]
            v.rms, v.rvec, v.tvec = float(np.sqrt(np.mean(e ** 2))), r, t
        med = float(np.median([v.rms for v in good]))
        worst = max(good, key=lambda v: v.rms or 0.0)
        if (len(good) > min_views and worst.rms is not None
                and worst.rms > max(outlier_factor * med, outlier_floor_px)):
            worst.status = OUTLIER
            rejected.append(worst)
            good = [v for v in good if v is not worst]
            continue
        break
    for v in good:
        v.status = USED
    if rejected:
        warnings.append("outlier view(s) rejected (reprojection RMS far above the median "
                        f"{med:.2f} px): " + ", ".join(f"{v.name} ({v.rms:.2f} px)"
                                                       for v in rejected))
    allpts = np.concatenate([v.detection.points for v in good])  # type: ignore[union-attr]
    cov, cov_warn = coverage(allpts, size, edge_margin)
    warnings.extend(cov_warn)
    report(progress, 1.0, f"calibrated: RMS {rms:.3f} px")
    return IntrinsicsResult(sensor=sensor, rms=rms, views=views, board=board,
                            warnings=warnings, coverage=cov)


def calibrate_folder(
    folder: str | os.PathLike[str], board: Board, *, thermal: bool | None = None,
    progress: ProgressCallback | None = None, **options: Any,
) -> IntrinsicsResult:
    """Detect the board in every image of ``folder`` and calibrate.

    Options are those of :func:`calibrate_views`.

    ``thermal=True`` reads radiometric images as temperatures and tries the thermal
    pre-processings; ``None`` decides per image (non-8-bit images count as thermal).
    """
    paths = list_images(folder)
    views = detect_views(paths, board, thermal=thermal, progress=scaled(progress, 0.0, 0.7))
    return calibrate_views(views, board, where=folder, progress=scaled(progress, 0.7, 1.0),
                           **options)
