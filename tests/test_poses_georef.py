"""Georeferencing: a known similarity recovered through outliers; GPS → UTM; applied to poses."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from pyproj import Transformer

from thermogis.camera import conventions as cv
from thermogis.cameras import CameraSet, ImageEntry, Sensor, rotation_angle_deg
from thermogis.errors import InputError
from thermogis.poses import georef

RNG = np.random.default_rng(11)


def known_similarity():
    return georef.Similarity(3.7, cv.quaternion_to_rotation([0.8, 0.2, -0.4, 0.3]),
                             np.array([500123.0, 6170456.0, 42.0]))


def test_umeyama_exact():
    T = known_similarity()
    x = RNG.normal(size=(10, 3)) * 20
    S = georef.umeyama(x, T.apply(x))
    assert S.scale == pytest.approx(3.7, rel=1e-12)
    assert np.allclose(S.R, T.R, atol=1e-12) and np.allclose(S.t, T.t, atol=1e-6)
    assert np.allclose(S.inverse().apply(S.apply(x)), x, atol=1e-9)


def test_robust_similarity_ignores_outliers():
    T = known_similarity()
    x = RNG.uniform(-50, 50, (40, 3))
    y = T.apply(x) + RNG.normal(scale=0.05, size=(40, 3))
    bad = [3, 7, 19, 25, 31, 38]  # 15 % gross GPS errors
    y[bad] += RNG.normal(scale=30.0, size=(len(bad), 3))
    plain = georef.umeyama(x, y)
    S, inl = georef.robust_similarity(x, y)
    assert sorted(np.nonzero(~inl)[0].tolist()) == bad
    assert S.scale == pytest.approx(3.7, rel=1e-3)
    assert rotation_angle_deg(S.R, T.R) < 0.01
    assert np.abs(S.apply(x) - T.apply(x)).max() < 0.2
    assert np.abs(plain.apply(x) - T.apply(x)).max() > 1.0  # the non-robust fit is pulled off


def test_utm_zone_and_crs_parsing():
    assert georef.utm_crs(13.19, 55.70).to_epsg() == 32633
    assert georef.utm_crs(-79.76, 40.56).to_epsg() == 32617
    assert georef.utm_crs(-43.49, -20.23).to_epsg() == 32723
    assert georef.parse_crs("EPSG:25832").to_epsg() == 25832
    with pytest.raises(InputError, match="not projected"):
        georef.parse_crs("EPSG:4326")
    with pytest.raises(InputError, match="unknown CRS"):
        georef.parse_crs("EPSG:99999999")


def test_georef_from_gps_recovers_poses_and_keeps_projections():
    """An SfM-like model (arbitrary frame, scale 1/8) vs GPS at Lund, 2 GPS outliers."""
    crs = georef.utm_crs(13.195, 55.698)
    truth = []  # camera centres in UTM, nadir-ish cameras over a 100 m block
    for i in range(12):
        truth.append([373500.0 + 30 * (i % 4), 6174800.0 + 40 * (i // 4), 120.0 + i % 2])
    truth = np.array(truth)
    T = georef.Similarity(8.0, cv.quaternion_to_rotation([0.6, -0.3, 0.5, 0.2]),
                          np.array([373400.0, 6174700.0, 10.0]))  # model → UTM
    model_centres = T.inverse().apply(truth)
    s = Sensor(1000, 750, 900.0, 900.0, 499.5, 374.5)
    images = []
    R_true = []
    for k, C in enumerate(model_centres):
        Rw = np.diag([1.0, -1.0, -1.0]) @ cv.rotvec_to_rotation([0.05 * k, -0.03, 0.1])
        R_true.append(Rw)
        R_model = Rw @ T.R  # world→camera in the model frame
        images.append(ImageEntry(f"{k:02d}.jpg", "rgb", f"{k:02d}.jpg", R_model, -R_model @ C))
    cams = CameraSet(sensors={"rgb": s}, images=images)
    to_lla = Transformer.from_crs(crs, "EPSG:4979", always_xy=True)
    gps = {}
    for k, C in enumerate(truth):
        C = C + (np.array([25.0, -18.0, 6.0]) if k in (2, 9) else RNG.normal(scale=0.02, size=3))
        lon, lat, h = to_lla.transform(*C)
        gps[f"{k:02d}.jpg"] = (lat, lon, h)
    g = georef.georef_from_gps(cams, gps)
    assert g.crs.to_epsg() == 32633
    assert [r["name"] for r in g.table() if not r["inlier"]] == ["02.jpg", "09.jpg"]
    assert g.rms < 0.1
    out = georef.apply_to_cameras(cams, g)
    assert out.crs == "EPSG:32633" and np.allclose(out.offset, [373500.0, 6174800.0, 0.0])
    for im, C, Rw in zip(out.images, truth, R_true, strict=True):
        assert np.linalg.norm(im.center + out.offset - C) < 0.1
        assert rotation_angle_deg(im.R, Rw) < 0.05
    # a model point projects to the same pixel before and after (poses and points move together)
    X_model = T.inverse().apply(truth[:1] + [5.0, 3.0, -100.0])
    X_local = georef.apply_to_points(X_model, g) - g.offset
    a, _ = cv2.projectPoints(X_model, cv2.Rodrigues(cams.images[0].R)[0], cams.images[0].t, s.K,
                             s.dist)
    b, _ = cv2.projectPoints(X_local, cv2.Rodrigues(out.images[0].R)[0], out.images[0].t, s.K,
                             s.dist)
    assert np.allclose(a, b, atol=1e-6)


def test_georef_from_gcp_csv(tmp_path):
    T = known_similarity()
    x = RNG.uniform(-10, 10, (6, 3))
    X = T.apply(x)
    X[4] += [0.0, 40.0, 0.0]  # a mis-measured control point
    rows = ["name,X,Y,Z,x,y,z"] + [
        f"gcp{k}," + ",".join(repr(float(v)) for v in np.r_[X[k], x[k]]) for k in range(6)]
    p = tmp_path / "gcp.csv"
    p.write_text("\n".join(rows) + "\n")
    g = georef.georef_from_gcps(p, "EPSG:32632")
    assert g.inliers.tolist() == [True, True, True, True, False, True]
    assert g.transform.scale == pytest.approx(3.7, rel=1e-9)
    assert np.linalg.norm(g.residuals[4]) == pytest.approx(40.0, abs=1e-6)
    (tmp_path / "bad.csv").write_text("a,b\n1,2\n")
    with pytest.raises(InputError, match="name,X,Y,Z,x,y,z"):
        georef.georef_from_gcps(tmp_path / "bad.csv", "EPSG:32632")


def test_georef_from_gcp_pixel_observations(tmp_path):
    """Control points clicked in images: triangulated from the poses, then fitted."""
    T = known_similarity()
    s = Sensor(1000, 750, 900.0, 900.0, 499.5, 374.5, k1=-0.05)
    images = []
    for k, C in enumerate([(0.0, 0.0, 20.0), (8.0, 0.0, 20.0), (0.0, 8.0, 21.0)]):
        R = np.diag([1.0, -1.0, -1.0]) @ cv.rotvec_to_rotation([0.02 * k, -0.01, 0.0])
        images.append(ImageEntry(f"{k}.jpg", "s", f"{k}.jpg", R, -R @ np.array(C)))
    cams = CameraSet(sensors={"s": s}, images=images)
    gcps = RNG.uniform([-5, -5, 0], [12, 12, 3], (5, 3))  # model coordinates
    rows = ["name,X,Y,Z,image,u,v"]
    for k, x in enumerate(gcps):
        X = T.apply(x[None])[0]
        for im in images:
            uv, _ = cv2.projectPoints(x[None], cv2.Rodrigues(im.R)[0], im.t, s.K, s.dist)
            u, v = (float(a) for a in uv.ravel())
            rows.append(f"g{k},{float(X[0])!r},{float(X[1])!r},{float(X[2])!r},{im.id},{u!r},{v!r}")
    rows.append("lonely,1,2,3,0.jpg,10,10")  # seen once: cannot be triangulated
    p = tmp_path / "gcp_obs.csv"
    p.write_text("\n".join(rows) + "\n")
    names, local, world = georef.read_gcps(p, cams)
    assert names == [f"g{k}" for k in range(5)]
    assert np.abs(local - gcps).max() < 1e-6
    g = georef.georef_from_gcps(p, "EPSG:32632", cameras=cams)
    assert g.transform.scale == pytest.approx(3.7, rel=1e-6) and g.rms < 1e-4
    with pytest.raises(InputError, match="posed cameras"):
        georef.read_gcps(p)
