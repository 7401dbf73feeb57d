"""The Rust survey renderer against analytic cases: a plane and a box (to a tenth of a pixel)."""

from __future__ import annotations

import cv2
import numpy as np

from thermogis import _fusion
from thermogis.camera import sensor_array
from thermogis.cameras import Sensor
from thermogis.simulate.flight import camera_rotation
from thermogis.simulate.sensor import thermal_sensor

GROUND = np.array([[-500.0, -500.0, 0.0], [500.0, -500.0, 0.0], [500.0, 500.0, 0.0],
                   [-500.0, 500.0, 0.0]])
BOX_LO, BOX_HI = np.array([-6.0, -4.0, 0.0]), np.array([6.0, 4.0, 9.0])


def _box_mesh() -> tuple[np.ndarray, np.ndarray]:
    (x0, y0, z0), (x1, y1, z1) = BOX_LO, BOX_HI
    quads = [
        [[x0, y0, z1], [x1, y0, z1], [x1, y1, z1], [x0, y1, z1]],
        [[x0, y0, z0], [x1, y0, z0], [x1, y0, z1], [x0, y0, z1]],
        [[x1, y0, z0], [x1, y1, z0], [x1, y1, z1], [x1, y0, z1]],
        [[x1, y1, z0], [x0, y1, z0], [x0, y1, z1], [x1, y1, z1]],
        [[x0, y1, z0], [x0, y0, z0], [x0, y0, z1], [x0, y1, z1]],
        GROUND.tolist(),
    ]
    v = np.array(quads, float).reshape(-1, 3)
    t = np.array([[4 * q, 4 * q + 1, 4 * q + 2] for q in range(6)]
                 + [[4 * q, 4 * q + 2, 4 * q + 3] for q in range(6)], dtype=np.uint32)
    return v, t


def _pose(heading: float, tilt: float, centre) -> tuple[np.ndarray, np.ndarray]:
    R = camera_rotation(heading, tilt)
    return R, -R @ np.asarray(centre, float)


def test_plane_hits_reproject_onto_their_pixels_with_distortion():
    s = thermal_sensor()  # has radial distortion
    v = GROUND
    scene = _fusion.RenderScene(v, np.array([[0, 1, 2], [0, 2, 3]], dtype=np.uint32))
    R, t = _pose(30.0, 35.0, [3.0, -7.0, 60.0])
    p, face, cos, depth = scene.render(sensor_array(s), R, t)
    assert p.shape == (512, 640, 3) and face.shape == (512, 640)
    assert (face >= 0).all()
    assert np.abs(p[..., 2]).max() < 1e-9
    # An independent projection (OpenCV) puts every hit back on its pixel centre.
    uv, _ = cv2.projectPoints(p.reshape(-1, 3), cv2.Rodrigues(R)[0], t, s.K, s.dist)
    vv, uu = np.mgrid[0:512, 0:640]
    err = np.hypot(uv[:, 0, 0] - uu.ravel(), uv[:, 0, 1] - vv.ravel())
    assert err.max() < 0.1
    # Depth is the camera-frame z; the incidence cosine is n·(−ray) with n = +z.
    cam = p.reshape(-1, 3) @ R.T + t
    assert np.allclose(depth.ravel(), cam[:, 2], rtol=1e-5)
    ray = p.reshape(-1, 3) - (-R.T @ t)
    ray /= np.linalg.norm(ray, axis=1, keepdims=True)
    assert np.allclose(cos.ravel(), -ray[:, 2], atol=1e-6)


def _ray_box(o: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Slab-method distance to the box (inf when missed), per ray."""
    with np.errstate(divide="ignore", invalid="ignore"):
        t0 = (BOX_LO - o) / d
        t1 = (BOX_HI - o) / d
    tmin = np.nanmax(np.minimum(t0, t1), axis=1)
    tmax = np.nanmin(np.maximum(t0, t1), axis=1)
    return np.where((tmax >= tmin) & (tmax > 0), tmin, np.inf)


def test_box_occlusion_and_outline_match_the_analytic_scene():
    s = Sensor(width=640, height=512, fx=764.7, fy=764.7, cx=319.5, cy=255.5)
    v, tri = _box_mesh()
    scene = _fusion.RenderScene(v, tri)
    R, t = _pose(20.0, 40.0, [-15.0, -30.0, 35.0])
    p, face, _, _ = scene.render(sensor_array(s), R, t)
    c = -R.T @ t
    vv, uu = np.mgrid[0:512, 0:640]
    d_cam = np.column_stack([(uu.ravel() - s.cx) / s.fx, (vv.ravel() - s.cy) / s.fy,
                             np.ones(uu.size)])
    d = d_cam @ R
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    tb = _ray_box(c, d)
    tg = np.where(d[:, 2] < 0, -c[2] / d[:, 2], np.inf)
    on_box = tb <= tg
    f = face.ravel()
    rendered_box = (f >= 0) & (f % 6 != 5)  # faces 5 and 11 are the ground, the rest the box
    agree = on_box == rendered_box
    assert agree.mean() > 0.999  # only pixels whose centre grazes an edge may differ
    hit = np.where(on_box, tb, tg)[:, None] * d + c
    ok = agree & np.isfinite(hit).all(axis=1)
    assert np.abs(p.reshape(-1, 3)[ok] - hit[ok]).max() < 1e-6
    # The box's outline: its pixel count matches the projected silhouette area to 0.1 px of
    # edge position (area difference / perimeter).
    corners = np.array([[x, y, z] for x in (BOX_LO[0], BOX_HI[0]) for y in (BOX_LO[1], BOX_HI[1])
                        for z in (BOX_LO[2], BOX_HI[2])])
    uv, _ = cv2.projectPoints(corners, cv2.Rodrigues(R)[0], t, s.K, np.zeros(5))
    hull = cv2.convexHull(uv.reshape(-1, 2).astype(np.float32))
    area = cv2.contourArea(hull.astype(np.float32))
    perimeter = cv2.arcLength(hull.astype(np.float32), True)
    n = int(rendered_box.sum())
    assert abs(n - area) / perimeter < 0.1


def test_rays_that_miss_report_nothing():
    s = Sensor(width=32, height=24, fx=30.0, fy=30.0, cx=15.5, cy=11.5)
    scene = _fusion.RenderScene(GROUND, np.array([[0, 1, 2], [0, 2, 3]], dtype=np.uint32))
    R = camera_rotation(0.0, 180.0)  # looking straight up
    p, face, cos, depth = scene.render(sensor_array(s), R, -R @ np.array([0.0, 0.0, 10.0]))
    assert (face == -1).all() and np.isnan(p).all() and np.isnan(depth).all()
    R = camera_rotation(0.0, 0.0)
    _, face, _, _ = scene.render(sensor_array(s), R, -R @ np.array([0.0, 0.0, 10.0]),
                                 max_range=5.0)
    assert (face == -1).all()
