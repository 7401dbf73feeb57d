"""Other suites' camera models and pose conventions, converted into ours exactly once.

Ours (DESIGN.md §3, :mod:`thermogis.cameras`): world→camera ``x_cam = R·X + t``, camera frame x
right, y down, looking along +z; pixel (0, 0) is the *centre* of the top-left pixel; Brown–Conrady
``k1 k2 p1 p2 k3`` as in ``cv2.projectPoints``::

    x, y = X_c/Z_c, Y_c/Z_c;  r² = x² + y²;  c = 1 + k1 r² + k2 r⁴ + k3 r⁶
    x' = x c + 2 p1 x y + p2 (r² + 2x²);   y' = y c + p1 (r² + 2y²) + 2 p2 x y
    u = fx x' + cx;   v = fy y' + cy

Every function here states the other suite's convention and where it is documented. A model that
cannot be represented exactly raises :class:`~thermogis.errors.FormatError` naming the model.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ..cameras import Sensor
from ..errors import FormatError

Vector = Sequence[float] | np.ndarray

# Where a suite puts the centre of the top-left pixel, relative to ours (0, 0).
# COLMAP: "the upper left image corner has the coordinate (0, 0) and the center of the upper left
# most pixel has the coordinate (0.5, 0.5)" (colmap.github.io, Output format / Cameras).
COLMAP_PIXEL_SHIFT = 0.5
# Metashape: u = w/2 + cx + …, with the image corner at (0, 0) (Agisoft Metashape User Manual,
# Appendix C "Camera models"): the same half-pixel shift as COLMAP.
METASHAPE_PIXEL_SHIFT = 0.5
# ContextCapture / iTwin Capture BlocksExchange: principal point in pixels from the image's
# top-left corner (assumed: not stated in the public format description; a half pixel at most).
CONTEXTCAPTURE_PIXEL_SHIFT = 0.5


# --- rotations --------------------------------------------------------------------------------

def quaternion_to_rotation(q: Vector) -> np.ndarray:
    """Rotation matrix of a Hamilton unit quaternion ``(w, x, y, z)`` (normalised first)."""
    w, x, y, z = (float(v) for v in q)
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if not n > 0:
        raise FormatError("zero quaternion", fix="check the rotation in the file")
    w, x, y, z = w / n, x / n, y / n, z / n
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def rotation_to_quaternion(R: np.ndarray) -> np.ndarray:
    """Hamilton quaternion ``(w, x, y, z)`` with ``w ≥ 0`` of a rotation matrix (Shepperd)."""
    R = np.asarray(R, dtype=np.float64)
    tr = np.trace(R)
    if tr > 0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q = [0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s]
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        q = [(R[2, 1] - R[1, 2]) / s, 0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s]
    elif R[1, 1] > R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
        q = [(R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s]
    else:
        s = 2.0 * math.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
        q = [(R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s]
    qa = np.array(q)
    qa /= np.linalg.norm(qa)
    return -qa if qa[0] < 0 else qa


def rotvec_to_rotation(v: Vector) -> np.ndarray:
    """Rotation matrix of an axis-angle vector (Rodrigues; angle = norm, radians)."""
    r = np.asarray(v, dtype=np.float64).reshape(3)
    th = float(np.linalg.norm(r))
    if th < 1e-15:
        return np.eye(3)
    k = r / th
    Kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(th) * Kx + (1 - math.cos(th)) * (Kx @ Kx)


def rotation_to_rotvec(R: np.ndarray) -> np.ndarray:
    """Axis-angle vector of a rotation matrix (through its quaternion; stable near 0 and π)."""
    w, x, y, z = rotation_to_quaternion(R)
    s = math.sqrt(x * x + y * y + z * z)
    if s < 1e-15:
        return np.zeros(3)
    angle = 2.0 * math.atan2(s, w)
    return np.array([x, y, z]) / s * angle


def orthonormalize(R: np.ndarray) -> np.ndarray:
    """The nearest rotation matrix (polar decomposition by SVD, det +1)."""
    U, _, Vt = np.linalg.svd(np.asarray(R, dtype=np.float64))
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt))])
    return U @ D @ Vt


# --- COLMAP ----------------------------------------------------------------------------------
# Models and parameter order from colmap/src/colmap/sensor/models.h; ids as in its binary files.
COLMAP_MODELS: dict[str, tuple[int, int]] = {
    "SIMPLE_PINHOLE": (0, 3), "PINHOLE": (1, 4), "SIMPLE_RADIAL": (2, 4), "RADIAL": (3, 5),
    "OPENCV": (4, 8), "OPENCV_FISHEYE": (5, 8), "FULL_OPENCV": (6, 12), "FOV": (7, 5),
    "SIMPLE_RADIAL_FISHEYE": (8, 4), "RADIAL_FISHEYE": (9, 5), "THIN_PRISM_FISHEYE": (10, 12),
    "RAD_TAN_THIN_PRISM_FISHEYE": (11, 16),
}
COLMAP_MODEL_NAMES = {mid: name for name, (mid, _) in COLMAP_MODELS.items()}
COLMAP_SUPPORTED = ("SIMPLE_PINHOLE", "PINHOLE", "SIMPLE_RADIAL", "RADIAL", "OPENCV",
                    "FULL_OPENCV")


def colmap_sensor(model: str, width: int, height: int, params: Sequence[float]) -> Sensor:
    """Our sensor from a COLMAP camera (model name, size, parameters in COLMAP order).

    COLMAP's OPENCV distortion is OpenCV's (same ``p1``/``p2`` roles); FULL_OPENCV is OpenCV's
    rational model and is exact here only with ``k4 = k5 = k6 = 0``. Principal points move by
    :data:`COLMAP_PIXEL_SHIFT`.
    """
    if model not in COLMAP_MODELS:
        raise FormatError(f"unknown COLMAP camera model {model!r}",
                          fix=f"use one of {', '.join(COLMAP_SUPPORTED)}")
    n = COLMAP_MODELS[model][1]
    p = [float(v) for v in params]
    if len(p) != n:
        raise FormatError(f"COLMAP model {model} needs {n} parameters, got {len(p)}",
                          fix="check cameras.txt")
    s = COLMAP_PIXEL_SHIFT
    d: dict[str, float] = {}
    if model == "SIMPLE_PINHOLE":
        fx = fy = p[0]
        cx, cy = p[1], p[2]
    elif model == "PINHOLE":
        fx, fy, cx, cy = p
    elif model == "SIMPLE_RADIAL":
        fx = fy = p[0]
        cx, cy = p[1], p[2]
        d = {"k1": p[3]}
    elif model == "RADIAL":
        fx = fy = p[0]
        cx, cy = p[1], p[2]
        d = {"k1": p[3], "k2": p[4]}
    elif model in ("OPENCV", "FULL_OPENCV"):
        fx, fy, cx, cy = p[:4]
        d = {"k1": p[4], "k2": p[5], "p1": p[6], "p2": p[7]}
        if model == "FULL_OPENCV":
            if any(abs(v) > 0 for v in p[9:12]):
                raise FormatError(
                    "COLMAP camera model FULL_OPENCV with rational terms k4..k6 ≠ 0 cannot be "
                    "represented by the Brown–Conrady model", fix="re-run with model OPENCV")
            d["k3"] = p[8]
    else:
        raise FormatError(f"COLMAP camera model {model} is not supported (fisheye/FOV models "
                          "cannot be written as Brown–Conrady)",
                          fix=f"undistort the images or use one of {', '.join(COLMAP_SUPPORTED)}")
    return Sensor(width=int(width), height=int(height), fx=fx, fy=fy, cx=cx - s, cy=cy - s, **d)


def sensor_to_colmap(sensor: Sensor) -> tuple[str, list[float]]:
    """The simplest COLMAP model holding a sensor exactly, and its parameters."""
    s = COLMAP_PIXEL_SHIFT
    cx, cy = sensor.cx + s, sensor.cy + s
    if sensor.k3 != 0:
        return "FULL_OPENCV", [sensor.fx, sensor.fy, cx, cy, sensor.k1, sensor.k2, sensor.p1,
                               sensor.p2, sensor.k3, 0.0, 0.0, 0.0]
    if sensor.p1 != 0 or sensor.p2 != 0 or sensor.fx != sensor.fy:
        if sensor.k1 == sensor.k2 == sensor.p1 == sensor.p2 == 0:
            return "PINHOLE", [sensor.fx, sensor.fy, cx, cy]
        return "OPENCV", [sensor.fx, sensor.fy, cx, cy, sensor.k1, sensor.k2, sensor.p1,
                          sensor.p2]
    if sensor.k2 != 0:
        return "RADIAL", [sensor.fx, cx, cy, sensor.k1, sensor.k2]
    if sensor.k1 != 0:
        return "SIMPLE_RADIAL", [sensor.fx, cx, cy, sensor.k1]
    return "SIMPLE_PINHOLE", [sensor.fx, cx, cy]


def colmap_pose(qvec: Vector, tvec: Vector) -> tuple[np.ndarray, np.ndarray]:
    """COLMAP's image pose (world→camera quaternion ``qw qx qy qz`` and ``t``): ours as is."""
    return quaternion_to_rotation(qvec), np.asarray(tvec, dtype=np.float64).reshape(3)


def colmap_to_pixel(uv: np.ndarray) -> np.ndarray:
    """COLMAP keypoint coordinates (N, 2) to our pixel convention."""
    return np.asarray(uv, dtype=np.float64) - COLMAP_PIXEL_SHIFT


def pixel_to_colmap(uv: np.ndarray) -> np.ndarray:
    """Our pixel coordinates (N, 2) to COLMAP's."""
    return np.asarray(uv, dtype=np.float64) + COLMAP_PIXEL_SHIFT


# --- Bundler ---------------------------------------------------------------------------------
# Bundler v0.3 (Snavely, "Bundler User's Manual"): P = R·X + t; p = −P / P.z; p' = f·r(p)·p,
# r = 1 + k1|p|² + k2|p|⁴; image origin at the image centre, x right, y UP; camera looks down −z.
_FLIP_YZ = np.diag([1.0, -1.0, -1.0])


def bundler_camera(f: float, k1: float, k2: float, R: np.ndarray, t: np.ndarray,
                   width: int, height: int) -> tuple[Sensor, np.ndarray, np.ndarray]:
    """Our sensor and pose of a Bundler camera: flip y and z of its camera frame.

    With ``x_cv = diag(1, −1, −1)·P``: ``x_cv/z_cv = p.x`` and ``y_cv/z_cv = −p.y``, and
    ``|p|`` is unchanged, so k1, k2 carry over and the principal point is the image centre.
    """
    if not f > 0:
        raise FormatError("Bundler camera with focal length 0 (unregistered)",
                          fix="skip unregistered cameras")
    sensor = Sensor(width=int(width), height=int(height), fx=float(f), fy=float(f),
                    cx=(width - 1) / 2.0, cy=(height - 1) / 2.0, k1=float(k1), k2=float(k2))
    Ra = np.asarray(R, dtype=np.float64).reshape(3, 3)
    ta = np.asarray(t, dtype=np.float64).reshape(3)
    return sensor, _FLIP_YZ @ Ra, _FLIP_YZ @ ta


def camera_to_bundler(sensor: Sensor, R: np.ndarray, t: np.ndarray
                      ) -> tuple[float, float, float, np.ndarray, np.ndarray]:
    """``(f, k1, k2, R, t)`` of a Bundler camera; only for square-pixel, centred, radial sensors."""
    c = ((sensor.width - 1) / 2.0, (sensor.height - 1) / 2.0)
    if (sensor.fx != sensor.fy or abs(sensor.cx - c[0]) > 1e-9 or abs(sensor.cy - c[1]) > 1e-9
            or sensor.p1 or sensor.p2 or sensor.k3):
        raise FormatError("Bundler holds only f, k1, k2 with a centred principal point",
                          fix="export this sensor to COLMAP instead")
    return sensor.fx, sensor.k1, sensor.k2, _FLIP_YZ @ R, _FLIP_YZ @ t


def bundler_to_pixel(xy: np.ndarray, width: int, height: int) -> np.ndarray:
    """Bundler key coordinates (centre origin, y up) (N, 2) to our pixels."""
    a = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    return np.column_stack([a[:, 0] + (width - 1) / 2.0, (height - 1) / 2.0 - a[:, 1]])


# --- OpenSfM / OpenDroneMap -------------------------------------------------------------------
# OpenSfM (opensfm/features.py normalized_image_coordinates; docs "Geometric models"): image
# coordinates are normalised, x_n = (u + 0.5 − w/2) / max(w, h) with u our pixel (centre of the
# top-left pixel at 0); poses are world→camera with an axis-angle rotation, camera frame as ours.
OPENSFM_SUPPORTED = ("perspective", "brown", "radial", "simple_radial")


def opensfm_sensor(camera: dict[str, object], name: str = "") -> Sensor:
    """Our sensor from an OpenSfM ``reconstruction.json`` camera.

    ``perspective``: focal, k1, k2 (radial on normalised coordinates, as ours); ``brown``:
    focal_x, focal_y, c_x, c_y, k1, k2, p1, p2, k3 — OpenSfM's tangential terms are OpenCV's,
    ``2·p1·x·y + p2·(r² + 2x²)`` (opensfm/src/geometry/camera_distortions_functions.h,
    ``Disto62``); ``radial`` and
    ``simple_radial`` are brown without the missing terms. Focal lengths and principal point
    offsets are in units of ``max(width, height)``.
    """
    proj = str(camera.get("projection_type", "perspective"))
    if proj not in OPENSFM_SUPPORTED:
        raise FormatError(f"OpenSfM camera {name!r}: projection type {proj!r} is not supported",
                          fix=f"use one of {', '.join(OPENSFM_SUPPORTED)}")

    def g(key: str, default: float | None = 0.0) -> float:
        v = camera.get(key, default)
        if v is None:
            raise FormatError(f"OpenSfM camera {name!r} lacks {key!r}", fix="check the file")
        return float(v)  # type: ignore[arg-type]

    w, h = int(g("width", None)), int(g("height", None))
    size = float(max(w, h))
    if proj == "perspective":
        fx = fy = g("focal", None)
        cxn = cyn = 0.0
    else:
        fx, fy = g("focal_x", None), g("focal_y", None)
        cxn, cyn = g("c_x"), g("c_y")
    d = {"k1": g("k1"), "k2": g("k2")}
    if proj == "simple_radial":
        d["k2"] = 0.0
    if proj == "brown":
        d.update(p1=g("p1"), p2=g("p2"), k3=g("k3"))
    return Sensor(width=w, height=h, fx=fx * size, fy=fy * size,
                  cx=cxn * size + w / 2.0 - 0.5, cy=cyn * size + h / 2.0 - 0.5, **d)


def opensfm_pose(rotation: Vector, translation: Vector
                 ) -> tuple[np.ndarray, np.ndarray]:
    """OpenSfM's shot pose (axis-angle, translation; world→camera): ours."""
    return rotvec_to_rotation(rotation), np.asarray(translation, dtype=np.float64).reshape(3)


def opensfm_to_pixel(xy: np.ndarray, width: int, height: int) -> np.ndarray:
    """OpenSfM normalised image coordinates (N, 2) to our pixels."""
    a = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    size = float(max(width, height))
    return np.column_stack([a[:, 0] * size + width / 2.0 - 0.5,
                            a[:, 1] * size + height / 2.0 - 0.5])


# --- ContextCapture / iTwin Capture BlocksExchange XML ---------------------------------------
# <Rotation> M_ij is the world→camera rotation for the camera axes named by <CameraOrientation>
# (default XRightYDown = ours); <Center> the camera position in the block's SRS. These matrices
# take the named camera axes to ours (x right, y down, z forward).
CONTEXTCAPTURE_ORIENTATIONS: dict[str, np.ndarray] = {
    "XRightYDown": np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1]], dtype=float),
    "XLeftYDown": np.array([[-1, 0, 0], [0, 1, 0], [0, 0, -1]], dtype=float),
    "XLeftYUp": np.array([[-1, 0, 0], [0, -1, 0], [0, 0, 1]], dtype=float),
    "XRightYUp": np.array([[1, 0, 0], [0, -1, 0], [0, 0, -1]], dtype=float),
    "XDownYRight": np.array([[0, 1, 0], [1, 0, 0], [0, 0, -1]], dtype=float),
    "XDownYLeft": np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1]], dtype=float),
    "XUpYLeft": np.array([[0, -1, 0], [-1, 0, 0], [0, 0, -1]], dtype=float),
    "XUpYRight": np.array([[0, 1, 0], [-1, 0, 0], [0, 0, 1]], dtype=float),
}


def contextcapture_sensor(width: int, height: int, focal_px: float, ppx: float, ppy: float,
                          k1: float = 0.0, k2: float = 0.0, k3: float = 0.0, p1: float = 0.0,
                          p2: float = 0.0, aspect_ratio: float = 1.0, skew: float = 0.0,
                          model_type: str = "Perspective") -> Sensor:
    """Our sensor from a BlocksExchange photogroup (focal and principal point in pixels).

    ContextCapture writes the photogrammetric tangential order, ``x' = … + P1(r² + 2x²) +
    2·P2·x·y`` (as Metashape), so OpenCV's ``p1 = P2`` and ``p2 = P1``. ``fy = f·AspectRatio``;
    a non-zero Skew or a non-perspective model cannot be represented.
    """
    if model_type not in ("Perspective", ""):
        raise FormatError(f"ContextCapture camera model {model_type!r} is not supported",
                          fix="use a Perspective photogroup")
    if abs(skew) > 1e-12:
        raise FormatError(f"ContextCapture photogroup with skew {skew} cannot be represented",
                          fix="re-run aerotriangulation with skew fixed to 0")
    s = CONTEXTCAPTURE_PIXEL_SHIFT
    return Sensor(width=int(width), height=int(height), fx=float(focal_px),
                  fy=float(focal_px) * float(aspect_ratio), cx=float(ppx) - s, cy=float(ppy) - s,
                  k1=float(k1), k2=float(k2), p1=float(p2), p2=float(p1), k3=float(k3))


def contextcapture_pose(M: np.ndarray, center: Vector, orientation: str = "XRightYDown"
                        ) -> tuple[np.ndarray, np.ndarray]:
    """Our pose from a BlocksExchange rotation matrix and camera centre."""
    if orientation not in CONTEXTCAPTURE_ORIENTATIONS:
        raise FormatError(f"unknown ContextCapture CameraOrientation {orientation!r}",
                          fix=f"use one of {', '.join(CONTEXTCAPTURE_ORIENTATIONS)}")
    R = CONTEXTCAPTURE_ORIENTATIONS[orientation] @ orthonormalize(M)
    C = np.asarray(center, dtype=np.float64).reshape(3)
    return R, -R @ C


def contextcapture_omega_phi_kappa(omega: float, phi: float, kappa: float) -> np.ndarray:
    """BlocksExchange ``Omega/Phi/Kappa`` (degrees) as its rotation matrix ``M``.

    Photogrammetric convention: ``M = R_x(ω)·R_y(φ)·R_z(κ)`` rotates world into the camera
    frame with y up and z backwards (the classic ω φ κ of aerial triangulation), so the result
    is for ``CameraOrientation`` XRightYUp.
    """
    o, p, k = (math.radians(float(a)) for a in (omega, phi, kappa))
    Rx = np.array([[1, 0, 0], [0, math.cos(o), -math.sin(o)], [0, math.sin(o), math.cos(o)]])
    Ry = np.array([[math.cos(p), 0, math.sin(p)], [0, 1, 0], [-math.sin(p), 0, math.cos(p)]])
    Rz = np.array([[math.cos(k), -math.sin(k), 0], [math.sin(k), math.cos(k), 0], [0, 0, 1]])
    return (Rx @ Ry @ Rz).T


# --- Agisoft Metashape camera XML -------------------------------------------------------------
# Metashape User Manual, Appendix C "Camera models", frame camera:
#   x = X/Z, y = Y/Z (camera frame x right, y down, z forward), r² = x² + y²
#   x' = x(1 + K1r² + K2r⁴ + K3r⁶ + K4r⁸) + (P1(r² + 2x²) + 2P2xy)(1 + P3r² + P4r⁴)
#   y' = y(1 + K1r² + K2r⁴ + K3r⁶ + K4r⁸) + (P2(r² + 2y²) + 2P1xy)(1 + P3r² + P4r⁴)
#   u = w/2 + cx + x'f + x'B1 + y'B2;  v = h/2 + cy + y'f
# The <transform> of a camera is camera→chunk (4×4, row-major); the chunk's <transform> maps chunk
# to world with rotation, translation and scale.


def metashape_sensor(width: int, height: int, f: float, cx: float = 0.0, cy: float = 0.0,
                     b1: float = 0.0, b2: float = 0.0, k1: float = 0.0, k2: float = 0.0,
                     k3: float = 0.0, k4: float = 0.0, p1: float = 0.0, p2: float = 0.0,
                     p3: float = 0.0, p4: float = 0.0, label: str = "") -> Sensor:
    """Our sensor from a Metashape frame calibration: ``fx = f + B1``, ``fy = f``, P1 ↔ p2.

    B2 (skew), K4, P3 and P4 have no counterpart and must be 0.
    """
    bad = {n: v for n, v in (("b2", b2), ("k4", k4), ("p3", p3), ("p4", p4)) if v}
    if bad:
        raise FormatError(f"Metashape sensor {label!r} uses {', '.join(bad)}, which the "
                          "Brown–Conrady model cannot represent",
                          fix="fix those coefficients to 0 in Metashape and re-optimise")
    s = METASHAPE_PIXEL_SHIFT
    return Sensor(width=int(width), height=int(height), fx=float(f) + float(b1), fy=float(f),
                  cx=width / 2.0 + float(cx) - s, cy=height / 2.0 + float(cy) - s,
                  k1=float(k1), k2=float(k2), p1=float(p2), p2=float(p1), k3=float(k3))


def metashape_pose(camera_to_chunk: np.ndarray, chunk_rotation: np.ndarray | None = None,
                   chunk_translation: np.ndarray | None = None, chunk_scale: float = 1.0
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Our world→camera pose from a Metashape camera transform and the chunk transform.

    ``X_world = s·R_c·(R_cam·x + C) + T`` with camera→chunk ``[R_cam | C]``; the camera
    centre is ``s·R_c·C + T`` and the world→camera rotation ``(R_c·R_cam)ᵀ``.
    """
    T = np.asarray(camera_to_chunk, dtype=np.float64).reshape(4, 4)
    Rcam = T[:3, :3]
    scale_cam = float(np.cbrt(np.linalg.det(Rcam)))  # camera transforms may carry a scale
    Rcam = orthonormalize(Rcam / scale_cam)
    C = T[:3, 3]
    Rc = np.eye(3) if chunk_rotation is None else orthonormalize(chunk_rotation)
    Tc = np.zeros(3) if chunk_translation is None else np.asarray(chunk_translation, float)
    Cw = chunk_scale * (Rc @ C) + Tc
    R = (Rc @ Rcam).T
    return R, -R @ Cw


def pose_center(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Camera centre ``−Rᵀ t`` of a world→camera pose."""
    return -np.asarray(R).T @ np.asarray(t)
