"""Camera-model and pose conversions of other suites, checked against their own formulas."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from thermogis.camera import conventions as cv
from thermogis.cameras import Sensor
from thermogis.errors import FormatError

RNG = np.random.default_rng(7)


def random_rotation(rng=RNG):
    q = rng.normal(size=4)
    return cv.quaternion_to_rotation(q / np.linalg.norm(q))


def project_ours(sensor: Sensor, R, t, X):
    uv, _ = cv2.projectPoints(np.asarray(X, float), cv2.Rodrigues(R)[0], np.asarray(t, float),
                              sensor.K, sensor.dist)
    return uv.reshape(-1, 2)


def scene(n=50, rng=RNG):
    """Points in front of a camera with a random pose, spread over the image."""
    R = random_rotation(rng)
    t = rng.normal(size=3)
    xc = np.column_stack([rng.uniform(-0.5, 0.5, n), rng.uniform(-0.4, 0.4, n),
                          rng.uniform(2, 10, n)])
    xc[:, :2] *= xc[:, 2:3]
    X = (xc - t) @ R  # Rᵀ(x_c − t)
    return R, t, X


def test_quaternion_and_rotvec_round_trip():
    for _ in range(20):
        R = random_rotation()
        assert np.allclose(cv.quaternion_to_rotation(cv.rotation_to_quaternion(R)), R, atol=1e-12)
        assert np.allclose(cv.rotvec_to_rotation(cv.rotation_to_rotvec(R)), R, atol=1e-12)
        assert np.allclose(cv.rotvec_to_rotation(cv.rotation_to_rotvec(R)),
                           cv2.Rodrigues(cv2.Rodrigues(R)[0])[0], atol=1e-9)
    # a 90° turn about z: x → y
    assert np.allclose(cv.quaternion_to_rotation([np.cos(np.pi / 4), 0, 0, np.sin(np.pi / 4)])
                       @ [1, 0, 0], [0, 1, 0])


def colmap_project(model, params, x, y):
    """COLMAP's own formulas (sensor/models.h), pixel corner at 0."""
    r2 = x * x + y * y
    if model == "SIMPLE_RADIAL":
        f, cx, cy, k = params
        d = 1 + k * r2
        return f * x * d + cx, f * y * d + cy
    if model == "RADIAL":
        f, cx, cy, k1, k2 = params
        d = 1 + k1 * r2 + k2 * r2 * r2
        return f * x * d + cx, f * y * d + cy
    if model == "OPENCV":
        fx, fy, cx, cy, k1, k2, p1, p2 = params
        d = 1 + k1 * r2 + k2 * r2 * r2
        xd = x * d + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
        yd = y * d + 2 * p2 * x * y + p1 * (r2 + 2 * y * y)
        return fx * xd + cx, fy * yd + cy
    if model == "PINHOLE":
        fx, fy, cx, cy = params
        return fx * x + cx, fy * y + cy
    raise AssertionError(model)


@pytest.mark.parametrize("model,params", [
    ("SIMPLE_RADIAL", [1200.0, 640.0, 480.0, -0.08]),
    ("RADIAL", [1100.0, 630.5, 470.2, -0.1, 0.03]),
    ("OPENCV", [1100.0, 1090.0, 630.5, 470.2, -0.1, 0.03, 0.001, -0.002]),
    ("PINHOLE", [1000.0, 1010.0, 640.0, 480.0]),
])
def test_colmap_models_match_colmap_formulas(model, params):
    s = cv.colmap_sensor(model, 1280, 960, params)
    R, t, X = scene()
    xc = X @ R.T + t
    u, v = colmap_project(model, params, xc[:, 0] / xc[:, 2], xc[:, 1] / xc[:, 2])
    ours = project_ours(s, R, t, X)
    assert np.abs(ours - (np.column_stack([u, v]) - 0.5)).max() < 1e-9
    # and back: the simplest exact model reproduces the same projection
    m2, p2 = cv.sensor_to_colmap(s)
    s2 = cv.colmap_sensor(m2, 1280, 960, p2)
    assert np.abs(project_ours(s2, R, t, X) - ours).max() < 1e-9


def test_colmap_unsupported_models_are_named():
    with pytest.raises(FormatError, match="OPENCV_FISHEYE"):
        cv.colmap_sensor("OPENCV_FISHEYE", 100, 100, [1, 1, 50, 50, 0, 0, 0, 0])
    with pytest.raises(FormatError, match="FULL_OPENCV"):
        cv.colmap_sensor("FULL_OPENCV", 100, 100, [1, 1, 50, 50, 0, 0, 0, 0, 0, 0.1, 0, 0])
    with pytest.raises(FormatError, match="WEIRD"):
        cv.colmap_sensor("WEIRD", 100, 100, [1])
    s = cv.colmap_sensor("FULL_OPENCV", 100, 80, [90, 91, 50, 40, 0.1, 0.01, 0, 0, 0.001, 0, 0,
                                                    0])
    assert (s.k3, s.cx, s.cy) == (0.001, 49.5, 39.5)


def test_bundler_camera_matches_bundler_formula():
    f, k1, k2, w, h = 900.0, -0.05, 0.01, 1024, 768
    Rb = random_rotation()
    tb = RNG.normal(size=3)
    # points in front of a Bundler camera (its z is backwards: P.z < 0)
    P = np.column_stack([RNG.uniform(-2, 2, 40), RNG.uniform(-1.5, 1.5, 40),
                         -RNG.uniform(3, 9, 40)])
    X = (P - tb) @ Rb
    Pc = X @ Rb.T + tb
    p = -Pc[:, :2] / Pc[:, 2:3]
    n2 = (p ** 2).sum(1)
    xy = f * (1 + k1 * n2 + k2 * n2 ** 2)[:, None] * p  # centre origin, y up
    s, R, t = cv.bundler_camera(f, k1, k2, Rb, tb, w, h)
    ours = project_ours(s, R, t, X)
    assert np.abs(ours - cv.bundler_to_pixel(xy, w, h)).max() < 1e-9
    # a point on the optical axis lands on the image centre
    assert np.allclose(cv.bundler_to_pixel([[0, 0]], w, h), [[511.5, 383.5]])
    with pytest.raises(FormatError):
        cv.bundler_camera(0.0, 0, 0, Rb, tb, w, h)


def test_opensfm_brown_and_pixel_convention():
    cam = {"projection_type": "brown", "width": 4000, "height": 3000, "focal_x": 0.85,
           "focal_y": 0.86, "c_x": 0.01, "c_y": -0.02, "k1": -0.1, "k2": 0.02, "p1": 0.001,
           "p2": -0.0005, "k3": 0.003}
    s = cv.opensfm_sensor(cam)
    assert s.fx == pytest.approx(3400) and s.fy == pytest.approx(3440)
    assert s.cx == pytest.approx(0.01 * 4000 + 1999.5) and s.cy == pytest.approx(-80 + 1499.5)
    # OpenSfM normalised (0, 0) is the image centre; pixel (0, 0) is x_n = (0.5 − 2000)/4000
    assert np.allclose(cv.opensfm_to_pixel([[0.0, 0.0]], 4000, 3000), [[1999.5, 1499.5]])
    assert np.allclose(cv.opensfm_to_pixel([[(0.5 - 2000) / 4000, (0.5 - 1500) / 4000]],
                                           4000, 3000), [[0, 0]])
    with pytest.raises(FormatError, match="fisheye"):
        cv.opensfm_sensor({"projection_type": "fisheye", "width": 10, "height": 10})


def metashape_project(X_cam, w, h, f, cx, cy, b1, k1, k2, k3, p1, p2):
    """Metashape manual, Appendix C, frame camera (corner origin)."""
    x, y = X_cam[:, 0] / X_cam[:, 2], X_cam[:, 1] / X_cam[:, 2]
    r2 = x * x + y * y
    rad = 1 + k1 * r2 + k2 * r2 ** 2 + k3 * r2 ** 3
    xd = x * rad + p1 * (r2 + 2 * x * x) + 2 * p2 * x * y
    yd = y * rad + p2 * (r2 + 2 * y * y) + 2 * p1 * x * y
    return np.column_stack([w * 0.5 + cx + xd * f + xd * b1, h * 0.5 + cy + yd * f])


def test_metashape_sensor_and_pose_match_metashape_formula():
    w, h = 5472, 3648
    cal = dict(f=3650.0, cx=12.5, cy=-8.25, b1=1.5, k1=-0.02, k2=0.01, k3=-0.001, p1=0.0004,
               p2=-0.0002)
    s = cv.metashape_sensor(w, h, **cal)
    Rcw = random_rotation()  # camera → chunk
    C = RNG.normal(size=3) * 10
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = Rcw, C
    Rc, tc, sc = random_rotation(), RNG.normal(size=3) * 100, 2.5  # chunk → world
    R, t = cv.metashape_pose(T, Rc, tc, sc)
    x_chunk = C + Rcw @ np.array([0.3, -0.2, 4.0])
    X_world = (sc * (Rc @ x_chunk) + tc)[None]
    xcam = (Rcw.T @ (x_chunk - C))[None]
    expect = metashape_project(xcam, w, h, **cal) - 0.5
    assert np.abs(project_ours(s, R, t, X_world) - expect).max() < 1e-7
    with pytest.raises(FormatError, match="b2"):
        cv.metashape_sensor(w, h, 3000.0, b2=0.1)


def test_contextcapture_orientations_are_rotations():
    for name, M in cv.CONTEXTCAPTURE_ORIENTATIONS.items():
        assert np.allclose(M @ M.T, np.eye(3)), name
        assert np.linalg.det(M) == pytest.approx(1.0), name
    R, t = cv.contextcapture_pose(np.eye(3), [1, 2, 3], "XRightYUp")
    assert np.allclose(-R.T @ t, [1, 2, 3])
    assert np.allclose(R, np.diag([1, -1, -1]))
    # ω = φ = κ = 0: the camera frame (y up, z backward) is the world frame; nadir view
    M = cv.contextcapture_omega_phi_kappa(0, 0, 0)
    R, _ = cv.contextcapture_pose(M, [0, 0, 100], "XRightYUp")
    assert np.allclose(R @ [0, 0, -1], [0, 0, 1])  # world down is the viewing direction
    with pytest.raises(FormatError, match="Skew|skew"):
        cv.contextcapture_sensor(100, 100, 90, 50, 50, skew=0.1)
