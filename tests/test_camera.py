"""The camera model against OpenCV on random cameras."""

import cv2
import numpy as np
import pytest

from thermogis import camera
from thermogis.cameras import RigEntry, Sensor


def undistort_cv2(uv, s, iterations):
    """cv2's iterative undistortion with an explicit stopping rule (OpenCV 4 and 5 names)."""
    crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, iterations, 1e-16)
    src = uv.reshape(-1, 1, 2)
    if hasattr(cv2, "undistortPointsIter"):
        out = cv2.undistortPointsIter(src, s.K, s.dist, None, None, crit)
    else:
        out = cv2.undistortPoints(src, s.K, s.dist, None, None, None, crit)
    return out.reshape(-1, 2)


def random_camera(rng):
    w = int(rng.integers(320, 1600))
    h = int(w * rng.uniform(0.6, 0.85))
    # Real lenses: the image corners stay inside the distortion model's monotonic range.
    f = rng.uniform(1.0, 1.6) * w
    s = Sensor(w, h, f, f * rng.uniform(0.98, 1.02), w / 2 + rng.normal(0, 10),
               h / 2 + rng.normal(0, 10), k1=rng.uniform(-0.3, 0.1), k2=rng.uniform(-0.05, 0.1),
               p1=rng.normal(0, 1e-3), p2=rng.normal(0, 1e-3), k3=rng.uniform(-0.02, 0.02))
    rvec = rng.normal(0, 1, 3)
    R = cv2.Rodrigues(rvec)[0]
    t = rng.normal(0, 5, 3)
    return s, R, t, rvec


def points_in_view(rng, s, R, t, n=500):
    """World points whose pixels lie inside the image (valid field of view)."""
    uv = np.column_stack([rng.uniform(0, s.width - 1, n), rng.uniform(0, s.height - 1, n)])
    xy = undistort_cv2(uv, s, 100)
    depth = rng.uniform(2, 80, n)
    cam = np.column_stack([xy * depth[:, None], depth])
    return (cam - t) @ R  # Rᵀ (x_cam − t)


@pytest.mark.parametrize("seed", range(20))
def test_project_matches_cv2_projectPoints(seed):
    rng = np.random.default_rng(seed)
    s, R, t, rvec = random_camera(rng)
    pts = points_in_view(rng, s, R, t)
    uv, depth = camera.project(s, R, t, pts)
    ref, _ = cv2.projectPoints(pts, rvec, t, s.K, s.dist)
    assert np.abs(uv - ref.reshape(-1, 2)).max() < 1e-6
    np.testing.assert_allclose(depth, (pts @ R.T + t)[:, 2], rtol=1e-12)


@pytest.mark.parametrize("seed", range(20))
def test_undistort_matches_cv2_undistortPointsIter(seed):
    rng = np.random.default_rng(100 + seed)
    s, *_ = random_camera(rng)
    uv = np.column_stack([rng.uniform(0, s.width - 1, 400), rng.uniform(0, s.height - 1, 400)])
    xy = camera.undistort(s, uv)
    ref = undistort_cv2(uv, s, 200)
    # compare in pixels: 1e-6 px
    assert np.abs((xy - ref) * [s.fx, s.fy]).max() < 1e-6


def test_undistort_refuses_pixels_beyond_the_models_fold():
    # r_d = r (1 + k1 r²) peaks at r² = 1 / (3|k1|); with k1 = −0.25 no r gives r_d > 0.77,
    # so such a pixel has no ray (cv2 returns an unconverged value there).
    s = Sensor(1000, 1000, 500, 500, 499.5, 499.5, k1=-0.25)
    xy = camera.undistort(s, np.array([[499.5 + 0.5 * 500, 499.5], [499.5 + 0.9 * 500, 499.5]]))
    r = 0.5
    assert xy[0, 0] * (1 - 0.25 * xy[0, 0] ** 2) == pytest.approx(r, abs=1e-12)
    assert np.isnan(xy[1]).all()


def test_unproject_rays_pass_through_the_points():
    rng = np.random.default_rng(5)
    s, R, t, _ = random_camera(rng)
    pts = points_in_view(rng, s, R, t, 200)
    uv, _ = camera.project(s, R, t, pts)
    origin, dirs = camera.unproject(s, R, t, uv)
    np.testing.assert_allclose(origin, -R.T @ t)
    v = pts - origin
    miss = np.linalg.norm(v - (v * dirs).sum(1)[:, None] * dirs, axis=1)
    assert miss.max() < 1e-6
    np.testing.assert_allclose(np.linalg.norm(dirs, axis=1), 1.0)


def test_points_behind_the_camera_have_no_pixel():
    s = Sensor(640, 512, 1000, 1000, 319.5, 255.5)
    uv, depth = camera.project(s, np.eye(3), np.zeros(3), np.array([[0, 0, -5.0], [1, 1, 10.0]]))
    assert np.isnan(uv[0]).all() and depth[0] == -5.0
    np.testing.assert_allclose(uv[1], [419.5, 355.5])


def test_apply_rig_composes_poses():
    rng = np.random.default_rng(9)
    R1 = cv2.Rodrigues(rng.normal(size=3))[0]
    t1 = rng.normal(size=3)
    rig = RigEntry("thermal", "rgb", cv2.Rodrigues(np.array([0.01, -0.02, 0.005]))[0],
                   np.array([0.02, 0.0, -0.01]))
    R2, t2 = camera.apply_rig(R1, t1, rig)
    x = rng.normal(size=3) * 10
    np.testing.assert_allclose(R2 @ x + t2, rig.R @ (R1 @ x + t1) + rig.t)
