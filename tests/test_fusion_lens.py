"""Lens distortion in the fusion: the Brown–Conrady model's fold (issue 12, item 2).

The radial model d(r) = r (1 + k1 r² + k2 r⁴ + k3 r⁶) rises to a maximum and falls back: a
strong barrel lens maps ground points 55–66° off its axis back into the frame by the polynomial.
Every projection must reject undistorted radii at or beyond the first maximum, as ``undistort``
does.
"""

import numpy as np
import pytest
import tifffile

import thermogis
from support.reference import distort, fold_r2, fuse_reference, undistort
from thermogis import _fusion
from thermogis.cameras import CameraSet, ImageEntry
from thermogis.cloud import Cloud

W, H, F = 160, 128, 100.0
HEIGHT = 5.0


def image_value(u, v):
    """The analytic temperature image: linear in the pixel coordinates."""
    return 10.0 + 0.05 * u + 0.02 * v


def wide_scene(tmp_path, lens: dict, hole: float):
    """Random points on a ±30 m ground plane (none within ``hole`` m of the nadir) and one
    camera 5 m up looking straight down through ``lens``."""
    rng = np.random.default_rng(7)
    xy = rng.uniform(-30, 30, (40000, 2))
    xy = xy[np.hypot(xy[:, 0], xy[:, 1]) > hole]
    pts = np.column_stack([xy, np.zeros(len(xy))])
    sensor = thermogis.Sensor(W, H, F, F, (W - 1) / 2 + 0.3, (H - 1) / 2 - 0.2, **lens)
    u, v = np.meshgrid(np.arange(W, dtype=np.float64), np.arange(H, dtype=np.float64))
    (tmp_path / "t").mkdir()
    tifffile.imwrite(tmp_path / "t/0.tiff", image_value(u, v).astype(np.float32))
    R = np.diag([1.0, -1.0, -1.0])  # looking down, image x = world x
    image = ImageEntry("0", "thermal", "t/0.tiff", R, -R @ np.array([0.3, 0.0, HEIGHT]))
    return pts, sensor, CameraSet({"thermal": sensor}, [image], root=tmp_path)


# barrel folds at r = 1.155 (49°), the pincushion at r = 2 (63°); pure pincushion never folds
LENSES = {"barrel": {"k1": -0.25}, "pincushion": {"k1": 0.25, "k2": -0.05},
          "no fold": {"k1": 0.25}}


def test_reference_fold_is_where_the_radial_model_stops_rising():
    barrel = thermogis.Sensor(W, H, F, F, 80, 64, k1=-0.25)
    assert fold_r2(barrel) == pytest.approx(4 / 3, rel=1e-14)
    assert fold_r2(thermogis.Sensor(W, H, F, F, 80, 64, k1=0.25, k2=-0.05)) == pytest.approx(4.0)
    assert fold_r2(thermogis.Sensor(W, H, F, F, 80, 64, k1=0.25)) == np.inf
    # d(r) = r (1 − r²/4) peaks at r = 2/√3 with d = 0.7698: beyond it nothing undistorts.
    x, _ = undistort(barrel, np.array([0.5, 0.7698, 0.7699]), np.zeros(3))
    assert x[0] * (1 - 0.25 * x[0] ** 2) == pytest.approx(0.5, abs=1e-12)
    assert np.isfinite(x[1]) and np.isnan(x[2])
    # ... and the core agrees
    core = _fusion.undistort(np.array([W, H, F, F, 80, 64, -0.25, 0, 0, 0, 0.0]),
                                       np.array([[130.0, 64], [156.98, 64], [156.99, 64]]))
    assert np.isfinite(core[:2, 0]).all() and np.isnan(core[2, 0])
    assert core[0, 0] == pytest.approx(x[0], abs=1e-12)


@pytest.mark.parametrize("method", ["zbuffer", "ray"])
@pytest.mark.parametrize("lens", LENSES)
def test_points_beyond_the_lens_fold_get_no_observation(tmp_path, method, lens):
    pts, sensor, cameras = wide_scene(tmp_path, LENSES[lens], hole=1.5)
    r = thermogis.fuse(Cloud(xyz=pts), cameras, method=method, max_distance=None,
                       max_incidence=None)
    c = pts @ cameras.images[0].R.T + cameras.images[0].t
    x, y = c[:, 0] / c[:, 2], c[:, 1] / c[:, 2]
    beyond = x * x + y * y >= fold_r2(sensor)
    xd, yd = distort(sensor, x, y)
    u, v = F * xd + sensor.cx, F * yd + sensor.cy
    on_image = (u >= -0.5) & (u < W - 0.5) & (v >= -0.5) & (v < H - 0.5)
    if lens != "no fold":
        # the polynomial puts many of them on the image ...
        assert (beyond & on_image).sum() > 200, (beyond & on_image).sum()
    # ... but none is observed
    assert (r.count[beyond] == 0).all(), (r.count[beyond] > 0).sum()
    # Every point inside the fold on the image is observed, up to the frame's edges, with the
    # image's value where it lies (bilinear for zbuffer; for ray the mean of the pixels it
    # takes, a few pixels around it).
    visible = on_image & ~beyond
    seen = r.count > 0
    err = np.abs(r.mean[seen] - image_value(u, v)[seen])
    if method == "zbuffer":
        np.testing.assert_array_equal(seen, visible)
        # (within half a pixel of the frame's edges bilinear sampling clamps: 0.05 °C/px)
        assert np.median(err) < 1e-5 and err.max() < 0.5 * 0.05 + 1e-4
    else:
        assert seen[visible].mean() > 0.95 and not seen[~on_image].any()
        assert np.median(err) < 0.05 and np.percentile(err, 99) < 0.3, (np.median(err), err.max())
    far = visible & (x * x + y * y > 0.6 * (x * x + y * y)[visible].max())
    assert far.sum() > 20 and seen[far].mean() > 0.9
    # The NumPy oracle applies the same rejection and agrees.
    ref = fuse_reference(pts, cameras, method, None)
    same = r.count == ref["count"]
    assert same.mean() > 0.999
    np.testing.assert_allclose(r.mean[same & seen], ref["mean"][same & seen], atol=1e-4)
