"""Calibration boards: pattern geometry, image loading and corner detection.

A :class:`Board` describes a chessboard (``cols × rows`` *inner* corners, as OpenCV counts them)
or an asymmetric circle grid (``cols`` circles per row, ``rows`` rows). Detection returns
sub-pixel image points in the project's pixel convention (pixel (0, 0) is the centre of the
top-left pixel, as in OpenCV).

Thermal boards (a heated board, or a board with a tin-foil sheet so that solid and foil squares
emit differently) rarely look like a printed board: the contrast is low, inverted, blurred and
the image is small. :func:`detect` therefore tries a sequence of pre-processings when plain
detection fails: robust-percentile 8-bit conversion, inversion, CLAHE and upscaling
(:data:`STAGES`).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from ..errors import FormatError, InputError

PATTERNS = ("chessboard", "circles")
MAX_DETECT_SIZE = 1600  # visible images larger than this are searched downscaled
WINDOW_FRACTION = 0.6  # cornerSubPix half-window ÷ smallest corner spacing (tuned on renders)
IMAGE_SUFFIXES = (".jpg", ".jpeg", ".png", ".tif", ".tiff", ".bmp", ".pgm")

# Pre-processing stages tried in turn for thermal images: (name, CLAHE, upscale factor). Each
# stage is tried with both polarities (a foil board may look hot or cold); when both find the
# board the better-fitting detection wins (see :func:`plane_residual`).
STAGES: tuple[tuple[str, bool, int], ...] = (
    ("plain", False, 1),
    ("clahe", True, 1),
    ("upscaled x2", True, 2),
)


@dataclass(frozen=True)
class Board:
    """A calibration pattern.

    Parameters
    ----------
    pattern
        ``"chessboard"`` or ``"circles"`` (asymmetric circle grid).
    cols, rows
        Chessboard: inner corners per row and per column. Circles: circles per row, rows.
    square
        Chessboard: side of a square in metres. Circles: the row spacing; circles in a row are
        ``2 · square`` apart and every other row is shifted by ``square`` (OpenCV's layout).
    """

    pattern: str
    cols: int
    rows: int
    square: float

    def __post_init__(self) -> None:
        if self.pattern not in PATTERNS:
            raise InputError(f"unknown pattern {self.pattern!r}",
                             fix=f"use one of {', '.join(PATTERNS)}")
        if self.cols < 2 or self.rows < 2:
            raise InputError(f"a {self.cols}×{self.rows} pattern is too small",
                             fix="give --cols and --rows of at least 2 (inner corners)")
        if not self.square > 0:
            raise InputError("the square size must be positive", fix="give --square in metres")

    @property
    def size(self) -> tuple[int, int]:
        """OpenCV's pattern size ``(cols, rows)``."""
        return (self.cols, self.rows)

    @property
    def count(self) -> int:
        """Number of points on the board."""
        return self.cols * self.rows

    def describe(self) -> str:
        """E.g. ``9×6 chessboard``."""
        return f"{self.cols}×{self.rows} {self.pattern}"

    def object_points(self) -> np.ndarray:
        """Board points (N, 3) in metres on the plane z = 0, in OpenCV's detection order."""
        jj, ii = np.meshgrid(np.arange(self.cols), np.arange(self.rows))
        i = ii.ravel().astype(np.float64)
        j = jj.ravel().astype(np.float64)
        if self.pattern == "chessboard":
            x, y = j * self.square, i * self.square
        else:
            x, y = (2.0 * j + i % 2) * self.square, i * self.square
        return np.column_stack([x, y, np.zeros_like(x)])


@dataclass
class Detection:
    """Board points found in one image.

    ``points`` are (N, 2) float64 pixels in :meth:`Board.object_points` order; ``method`` names
    the pre-processing that found them (see :data:`STAGES`).
    """

    points: np.ndarray
    method: str


def list_images(folder: str | os.PathLike[str]) -> list[Path]:
    """Image files of a folder, in natural order (``img2`` before ``img10``)."""
    import re

    folder = Path(folder)
    if not folder.is_dir():
        raise InputError("not a folder", path=folder, fix="give the folder of board images")
    files = [p for p in folder.iterdir()
             if p.is_file() and p.suffix.lower() in IMAGE_SUFFIXES and not p.name.startswith(".")]
    if not files:
        raise InputError("no images in the folder", path=folder,
                         fix=f"put {', '.join(IMAGE_SUFFIXES)} board images there")

    def key(p: Path) -> list[object]:
        return [int(s) if s.isdigit() else s.lower() for s in re.split(r"(\d+)", p.name)]

    return sorted(files, key=key)


def read_board_image(path: str | os.PathLike[str], *, thermal: bool = False) -> np.ndarray:
    """Read a board image as one band: 8-bit grey, 16-bit counts or float temperatures.

    With ``thermal=True`` the project's temperature readers (:mod:`thermogis.images`) are tried
    first, so that radiometric images give temperatures rather than a palette rendering.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError("image file not found", path=path, fix="check the folder")
    if thermal:
        from ..images import read_temperature

        try:
            return read_temperature(path)
        except FormatError:
            pass
    from ..images import require_complete_jpeg

    require_complete_jpeg(path, fix="copy the image again, or remove it from the folder")
    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if img is None:
        if path.suffix.lower() in (".tif", ".tiff"):
            import tifffile

            try:
                img = np.squeeze(tifffile.imread(path))
            except (ValueError, OSError, KeyError, IndexError):
                img = None
        if img is None:
            raise FormatError("not a readable image", path=path,
                              fix="give JPEG, PNG or TIFF board images")
    if img.ndim == 3:
        if img.shape[2] == 4:
            img = img[:, :, :3]
        img = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY) if img.shape[2] == 3 else img[:, :, 0]
    return img


def to_8bit(img: np.ndarray, low: float = 0.5, high: float = 99.5) -> np.ndarray:
    """Scale an image to 8 bits between robust percentiles (NaN → the low value).

    8-bit images are returned unchanged; 16-bit counts and float temperatures are stretched
    so that the ``low``…``high`` percentile range fills 0…255 (outliers such as a hot lamp do
    not flatten the board's contrast).
    """
    if img.dtype == np.uint8:
        return img
    a = img.astype(np.float64)
    finite = np.isfinite(a)
    if not finite.any():
        return np.zeros(a.shape, np.uint8)
    lo, hi = np.percentile(a[finite], [low, high])
    if not hi > lo:
        hi = lo + 1.0
    a = np.where(finite, a, lo)
    return np.clip((a - lo) * (255.0 / (hi - lo)), 0, 255).round().astype(np.uint8)


def _corner_window(points: np.ndarray, board: Board) -> int:
    """Half-size of the cornerSubPix window: a fraction of the smallest corner spacing, 2…11."""
    grid = points.reshape(board.rows, board.cols, 2)
    d = np.concatenate([np.linalg.norm(np.diff(grid, axis=0), axis=2).ravel(),
                        np.linalg.norm(np.diff(grid, axis=1), axis=2).ravel()])
    return int(np.clip(np.round(d.min() * WINDOW_FRACTION), 2, 11))


def refine_corners(gray: np.ndarray, points: np.ndarray, board: Board) -> np.ndarray:
    """Sub-pixel chessboard corners (``cv2.cornerSubPix``) with a window fitted to the spacing."""
    win = _corner_window(points, board)
    crit = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 50, 1e-4)
    pts = cv2.cornerSubPix(gray, points.astype(np.float32).reshape(-1, 1, 2), (win, win),
                           (-1, -1), crit)
    return pts.reshape(-1, 2).astype(np.float64)


def _find(gray: np.ndarray, board: Board, *, refine: bool = True) -> np.ndarray | None:
    if board.pattern == "chessboard":
        flags = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE
        ok, pts = cv2.findChessboardCorners(gray, board.size, flags=flags)
        if not ok:
            return None
        pts = pts.reshape(-1, 2).astype(np.float64)
        return refine_corners(gray, pts, board) if refine else pts
    ok, pts = cv2.findCirclesGrid(gray, board.size, flags=cv2.CALIB_CB_ASYMMETRIC_GRID)
    if not ok:
        return None
    return pts.reshape(-1, 2).astype(np.float64)


def plane_residual(points: np.ndarray, board: Board) -> float:
    """RMS distance (px) of detected points from the best homography of the board plane.

    A correct detection fits a homography to within lens distortion and noise; a grid shifted
    onto the board's border (a wrong polarity guess) fits much worse.
    """
    H, _ = cv2.findHomography(board.object_points()[:, :2], points, 0)
    if H is None:
        return float("inf")
    fit = cv2.perspectiveTransform(board.object_points()[None, :, :2], H)[0]
    return float(np.sqrt(np.mean(np.sum((fit - points) ** 2, axis=1))))


def detect(img: np.ndarray, board: Board, *, thermal: bool | None = None) -> Detection | None:
    """Find the board in an image; ``None`` when it is not (fully) visible.

    Visible images get plain detection. Thermal images (``thermal=True``, or ``None`` and a
    non-8-bit image) go through the :data:`STAGES` until one finds the board, each with both
    polarities; upscaled detections are mapped back to the original pixel grid.
    """
    gray8 = to_8bit(img)
    if thermal is None:
        thermal = img.dtype != np.uint8
    if not thermal:
        big = max(gray8.shape)
        if board.pattern == "chessboard" and big > MAX_DETECT_SIZE:
            pts = _find_scaled(gray8, board, MAX_DETECT_SIZE / big)
            method = "downscaled"
        else:
            pts, method = _find(gray8, board), "plain"
        return None if pts is None else Detection(points=pts, method=method)
    clahe = cv2.createCLAHE(clipLimit=3.0, tileGridSize=(8, 8))
    for name, use_clahe, scale in STAGES:
        g = clahe.apply(gray8) if use_clahe else gray8
        found = []
        for invert in (False, True):
            gi = 255 - g if invert else g
            pts = _find(gi, board) if scale == 1 else _find_scaled(gi, board, scale)
            if pts is not None:
                found.append((plane_residual(pts, board), invert, pts))
        if found:
            _, invert, pts = min(found, key=lambda f: f[0])
            return Detection(points=pts, method=name + ("+inverted" if invert else ""))
    return None


def _find_scaled(gray: np.ndarray, board: Board, scale: float) -> np.ndarray | None:
    """Find the board in a resized copy; map the points back and refine them on ``gray``.

    Large visible images are searched at a reduced size (findChessboardCorners' time grows
    with the pixel count, most of all when the board is absent), tiny thermal boards at an
    enlarged one; the sub-pixel refinement always runs on the original pixels.
    """
    interp = cv2.INTER_AREA if scale < 1 else cv2.INTER_CUBIC
    g = cv2.resize(gray, None, fx=scale, fy=scale, interpolation=interp)
    pts = _find(g, board, refine=board.pattern != "chessboard")
    if pts is None:
        return None
    # cv2.resize aligns pixel centres: u_scaled + 0.5 = s · (u + 0.5)
    pts = (pts + 0.5) / scale - 0.5
    return refine_corners(gray, pts, board) if board.pattern == "chessboard" else pts


def image_size(img: np.ndarray) -> tuple[int, int]:
    """``(width, height)`` of an image array."""
    return int(img.shape[1]), int(img.shape[0])
