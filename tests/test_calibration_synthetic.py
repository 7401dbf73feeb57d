"""Calibration, rig and registration on boards rendered with known cameras.

The dual camera is FLIR Duo-like: RGB 960×768 and a thermal 640×512 camera with a similar field
of view, 35 mm apart with a small rotation. Thermal boards are foil boards: low resolution,
blurred, noisy and with the contrast inverted (printed-black squares hot, foil cold).
"""

from __future__ import annotations

import copy
import json
from pathlib import Path

import cv2
import numpy as np
import pytest
import tifffile
from click.testing import CliRunner

from thermogis import camera
from thermogis.calibration.boards import Board, detect
from thermogis.calibration.intrinsics import View, calibrate_views, detect_views
from thermogis.calibration.posing import derive_rig_poses, read_rig_file, the_rig
from thermogis.calibration.register import register_pairs, registration_maps, warp_thermal
from thermogis.calibration.render import (
    BoardRenderer,
    board_views,
    rgb_look,
    thermal_look,
)
from thermogis.calibration.rig import (
    Pair,
    align_order,
    calibrate_rig,
    calibrate_rig_views,
    pair_images,
    pair_key,
    rgb_board_pose,
)
from thermogis.cameras import (
    CameraSet,
    ImageEntry,
    RigEntry,
    Sensor,
    read_cameras,
    rotation_angle_deg,
    write_cameras,
)
from thermogis.errors import InputError

BOARD = Board("chessboard", 9, 6, 0.04)
RGB = Sensor(960, 768, 1150.0, 1152.0, 484.0, 380.0, -0.12, 0.08, 0.0005, -0.0003, 0.0)
THERMAL = Sensor(640, 512, 770.0, 771.0, 322.0, 254.0, -0.05, 0.02, 0.0, 0.0, 0.0)
RIG = RigEntry("thermal", "rgb", cv2.Rodrigues(np.radians([0.4, -0.3, 0.2]))[0],
               np.array([0.035, 0.004, -0.002]))


def rgb_pose(rvec_t, tvec_t):
    """RGB pose of a board seen by the thermal camera at (rvec_t, tvec_t): the rig inverted."""
    Rt, _ = cv2.Rodrigues(rvec_t)
    return RIG.R.T @ Rt, RIG.R.T @ (tvec_t - RIG.t)


@pytest.fixture(scope="module")
def renderers():
    return BoardRenderer(RGB, BOARD), BoardRenderer(THERMAL, BOARD)


@pytest.fixture(scope="module")
def scene(tmp_path_factory, renderers):
    """28 synchronized pairs written as RGB PNGs (``NNNN_W.png``) and °C TIFFs (``NNNN_T.tif``)."""
    root = tmp_path_factory.mktemp("rig")
    (root / "rgb").mkdir()
    (root / "thermal").mkdir()
    rng = np.random.default_rng(1)
    rr, rt = renderers
    poses = board_views(BOARD, THERMAL, 28, rng, distance=(0.45, 0.9), tilt_deg=40, reach=0.7)
    truth = {}
    for i, (rvec, tvec) in enumerate(poses):
        Rg, tg = rgb_pose(rvec, tvec)
        rgb = rgb_look(rr.render(cv2.Rodrigues(Rg)[0].ravel(), tg), rng)
        th = thermal_look(rt.render(rvec, tvec), rng)
        cv2.imwrite(str(root / "rgb" / f"{i:04d}_W.png"), rgb)
        tifffile.imwrite(root / "thermal" / f"{i:04d}_T.tif", th)
        truth[f"{i:04d}"] = (Rg, tg, rvec, tvec)
    return root, truth


@pytest.fixture(scope="module")
def detected(scene):
    root, _ = scene
    rgb = detect_views(sorted((root / "rgb").iterdir()), BOARD, thermal=False)
    th = detect_views(sorted((root / "thermal").iterdir()), BOARD, thermal=True)
    return rgb, th


@pytest.fixture(scope="module")
def intrinsics(detected):
    rgb, th = copy.deepcopy(detected)
    return calibrate_views(rgb, BOARD), calibrate_views(th, BOARD)


@pytest.fixture(scope="module")
def rig_result(detected, intrinsics):
    rgb, th = copy.deepcopy(detected)
    pairs = [Pair(a.name[:4], a, b) for a, b in zip(rgb, th, strict=True)]
    return calibrate_rig_views(pairs, BOARD, intrinsics[0].sensor, intrinsics[1].sensor)


def true_points(sensor, R, t, board=BOARD):
    rvec = cv2.Rodrigues(np.asarray(R))[0] if np.shape(R) == (3, 3) else R
    proj, _ = cv2.projectPoints(board.object_points(), rvec, t, sensor.K, sensor.dist)
    return proj.reshape(-1, 2)


def test_thermal_boards_need_and_get_preprocessing(scene, detected):
    _, truth = scene
    rgb, th = detected
    assert sum(v.detection is not None for v in th) >= 26
    methods = {v.detection.method for v in th if v.detection is not None}
    assert any("inverted" in m for m in methods)
    for a, b in zip(rgb, th, strict=True):
        Rg, tg, rvec, tvec = truth[a.name[:4]]
        if b.detection is not None:
            pts = b.detection.points
            ref = true_points(THERMAL, rvec, tvec)
            if a.detection is not None:
                pts = align_order(a.detection.points, pts, BOARD)
            else:  # no RGB partner to orient by: compare either order
                if np.abs(pts[::-1] - ref).max() < np.abs(pts - ref).max():
                    pts = pts[::-1]
            assert np.abs(pts - ref).max() < 0.6, b.name
        if a.detection is not None:
            assert np.abs(a.detection.points - true_points(RGB, Rg, tg)).max() < 0.6, a.name


def test_plain_8bit_detection_fails_on_thermal(scene):
    root, _ = scene
    th = tifffile.imread(root / "thermal" / "0000_T.tif")
    assert detect(th, BOARD, thermal=True) is not None
    from thermogis.calibration.boards import to_8bit

    g = to_8bit(th)
    assert g.dtype == np.uint8 and g.min() == 0 and g.max() == 255
    # a naive linear scaling of the float image to 8 bits (°C as grey levels) loses the board
    naive = np.clip(th, 0, 255).astype(np.uint8)
    assert detect(naive, BOARD, thermal=False) is None


@pytest.mark.parametrize("which", [0, 1])
def test_intrinsics_recovered(intrinsics, which):
    res = intrinsics[which]
    true = (RGB, THERMAL)[which]
    for k in ("fx", "fy", "cx", "cy"):
        assert getattr(res.sensor, k) == pytest.approx(getattr(true, k), rel=0.005), k
    assert res.sensor.k1 == pytest.approx(true.k1, abs=0.02)
    assert res.rms < 0.2


def test_rig_pose_recovered(rig_result):
    res = rig_result
    assert np.abs(res.rig.t - RIG.t).max() < 1e-3
    assert rotation_angle_deg(res.rig.R, RIG.R) < 0.05
    assert res.rig.sensor == "thermal" and res.rig.from_sensor == "rgb"
    assert res.rig_rms < 0.3
    # one homography cannot hold for boards 0.45 … 0.9 m away with a 35 mm baseline
    assert res.homography_rms > 3 * res.rig_rms
    # the far-field homography is the true rotation's: K_t R K_rgb⁻¹
    Hf = THERMAL.K @ RIG.R @ np.linalg.inv(RGB.K)
    probe = np.array([[100.0, 80.0], [480.0, 384.0], [900.0, 700.0]])
    from thermogis.calibration.rig import apply_homography

    assert np.abs(apply_homography(res.far_homography(), probe)
                  - apply_homography(Hf / Hf[2, 2], probe)).max() < 1.0
    used = res.used
    assert len(used) >= 22
    assert all(p.rig_rms is not None and p.homography_rms is not None for p in used)
    assert any("not found" in w for w in res.warnings)  # boards outside one camera's frame


def rgb_image_poses(detected, intrinsics):
    """The RGB images' poses in the board frame, as the RGB images alone give them (PnP)."""
    return {v.name[:4]: rgb_board_pose(BOARD.object_points(), v.detection.points,
                                       intrinsics[0].sensor)
            for v in detected[0] if v.detection is not None}


def test_derived_thermal_poses_reproject_board_corners(scene, detected, rig_result, intrinsics):
    root, truth = scene
    cams = CameraSet(sensors={"rgb": intrinsics[0].sensor, "thermal": intrinsics[1].sensor},
                     images=[], rig={}, root=root)
    poses = rgb_image_poses(detected, intrinsics)
    for key, (R, t) in poses.items():
        cams.images.append(ImageEntry(id=key, sensor="rgb", path=f"rgb/{key}_W.png", R=R, t=t))
    new, unmatched = derive_rig_poses(cams, rig_result.rig,
                                      sorted((root / "thermal").iterdir()))
    assert sorted(unmatched) == sorted(f"{k}_T.tif" for k in truth if k not in poses)
    th = [im for im in new.images if im.sensor == "thermal"]
    assert len(th) == len(poses) >= 22
    worst = 0.0
    for im in th:
        key = im.path.split("/")[1][:4]
        _, _, rvec, tvec = truth[key]
        assert im.path == f"thermal/{key}_T.tif"
        # projected by the project's own camera model (the Rust core), as fusion will
        got, depth = camera.project(new.sensors["thermal"], im.R, im.t, BOARD.object_points())
        assert np.all(depth > 0.3)
        ref = true_points(THERMAL, rvec, tvec)
        worst = max(worst, float(np.sqrt(np.mean(np.sum((got - ref) ** 2, axis=1)))))
    assert worst < 0.5


def test_unsynchronized_pairs_rejected(detected, intrinsics):
    rgb, th = copy.deepcopy(detected)
    pairs = [Pair(a.name[:4], a, b) for a, b in zip(rgb, th, strict=True)]
    ok = [p for p in pairs if p.rgb.detection is not None and p.thermal.detection is not None]
    # the thermal camera fired while the board moved: swap two pairs' thermal frames
    ok[0].thermal, ok[1].thermal = ok[1].thermal, ok[0].thermal
    res = calibrate_rig_views(pairs, BOARD, intrinsics[0].sensor, intrinsics[1].sensor)
    assert ok[0].status == "outlier" and ok[1].status == "outlier"
    assert any(ok[0].key in w and "rejected" in w for w in res.warnings)
    assert np.abs(res.rig.t - RIG.t).max() < 1e-3


def test_rig_bad_input(detected, intrinsics):
    rgb, th = copy.deepcopy(detected)
    pairs = [Pair(a.name[:4], a, b) for a, b in zip(rgb, th, strict=True)]
    pairs[2].thermal.size = (320, 256)
    res = calibrate_rig_views(pairs, BOARD, intrinsics[0].sensor, intrinsics[1].sensor)
    assert pairs[2].status == "wrong size"
    assert any("320" not in w and "sizes differ" in w and pairs[2].key in w
               for w in res.warnings)
    with pytest.raises(InputError, match="turned by 90°"):
        calibrate_rig_views(pairs, Board("chessboard", 7, 7, 0.04), intrinsics[0].sensor,
                            intrinsics[1].sensor)
    with pytest.raises(InputError, match="at least 40 are needed"):
        calibrate_rig_views(pairs, BOARD, intrinsics[0].sensor, intrinsics[1].sensor,
                            min_pairs=40)


def test_pairing_by_name():
    assert pair_key("DJI_0001_T.JPG") == pair_key("DJI_0001_W.JPG") == "dji_0001"
    assert pair_key("board-12-thermal.tif") == pair_key("board-12-rgb.png") == "board-12"
    assert pair_key("calibration") == "calibration"
    rgb = [Path(f"r/{n}") for n in ("a_W.jpg", "b_W.jpg", "c_W.jpg")]
    th = [Path(f"t/{n}") for n in ("a_T.tif", "c_T.tif", "d_T.tif")]
    pairs, lone_rgb, lone_th = pair_images(rgb, th)
    assert [k for k, _, _ in pairs] == ["a", "c"]
    assert lone_rgb == [Path("r/b_W.jpg")] and lone_th == [Path("t/d_T.tif")]
    with pytest.raises(InputError, match="same name"):
        pair_images([Path("x_W.jpg"), Path("x_V.jpg")], th)


def test_calibrate_rig_from_folders_lists_unmatched(scene, intrinsics, tmp_path):
    root, _ = scene
    # a partial copy: six RGB and five thermal frames, one of these without an RGB partner
    rgb, th = tmp_path / "rgb", tmp_path / "thermal"
    rgb.mkdir()
    th.mkdir()
    for p in sorted((root / "rgb").iterdir())[:6]:
        (rgb / p.name).symlink_to(p)
    for p in sorted((root / "thermal").iterdir())[:5]:
        (th / p.name).symlink_to(p)
    (th / "9999_T.tif").symlink_to(root / "thermal" / "0000_T.tif")
    res = calibrate_rig(rgb, th, BOARD, rgb_sensor=intrinsics[0].sensor,
                        thermal_sensor=intrinsics[1].sensor)
    assert any("RGB image(s) without a thermal partner: 0005_W.png" in w for w in res.warnings)
    assert any("without an RGB partner: 9999_T.tif" in w for w in res.warnings)
    assert len(res.pairs) == 5
    other = tmp_path / "other"
    other.mkdir()
    (other / "zzz_T.tif").symlink_to(root / "thermal" / "0000_T.tif")
    with pytest.raises(InputError, match="none of the 28 RGB images has a thermal partner"):
        calibrate_rig(root / "rgb", other, BOARD)


def test_register_fronto_parallel_board(tmp_path, renderers):
    """Warping through the rig at the right distance puts the thermal board on the RGB board."""
    rng = np.random.default_rng(7)
    d = 0.8
    centre = BOARD.object_points().mean(axis=0)
    Rg = np.eye(3)
    tg = np.array([0.0, 0.0, d]) - centre  # board facing the RGB camera at depth d
    Rt, tt = RIG.R @ Rg, RIG.R @ tg + RIG.t
    rgb = rgb_look(renderers[0].render(np.zeros(3), tg), rng)
    th = thermal_look(renderers[1].render(cv2.Rodrigues(Rt)[0].ravel(), tt), rng)
    ref = detect(rgb, BOARD).points
    warped = warp_thermal(th, registration_maps(RGB, THERMAL, rig=RIG, distance=d))
    assert np.isnan(warped).any() and np.isfinite(warped).mean() > 0.5
    got = detect(np.nan_to_num(warped, nan=float(np.nanmean(warped))), BOARD, thermal=True)
    pts = align_order(ref, got.points, BOARD)
    err = np.linalg.norm(pts - ref, axis=1)  # RGB pixels (1.5 × finer than thermal ones)
    assert np.sqrt(np.mean(err ** 2)) < 0.5 and err.max() < 1.0
    # far-field registration ignores the 35 mm baseline: off by about f·b/d
    far = warp_thermal(th, registration_maps(RGB, THERMAL, rig=RIG, distance=None))
    gf = detect(np.nan_to_num(far, nan=float(np.nanmean(far))), BOARD, thermal=True)
    shift = np.median(align_order(ref, gf.points, BOARD) - ref, axis=0)
    assert abs(shift[0]) == pytest.approx(RGB.fx * 0.035 / d, rel=0.15)
    # the 4-band RGB+T file
    (tmp_path / "r").mkdir()
    (tmp_path / "t").mkdir()
    cv2.imwrite(str(tmp_path / "r" / "p_W.png"), cv2.cvtColor(rgb, cv2.COLOR_GRAY2BGR))
    tifffile.imwrite(tmp_path / "t" / "p_T.tif", th)
    written, warnings = register_pairs(tmp_path / "r", tmp_path / "t", tmp_path / "out", RGB,
                                       THERMAL, rig=RIG, distance=d)
    assert warnings == []
    assert [p.name for p in written] == ["p_W.rgbt.tif", "p_W.overlay.png"]
    stack = tifffile.imread(written[0])
    assert stack.shape == (768, 960, 4) and stack.dtype == np.float32
    assert np.array_equal(stack[:, :, 0], rgb.astype(np.float32))
    np.testing.assert_array_equal(stack[:, :, 3], warped)


def test_circle_grid(tmp_path):
    board = Board("circles", 4, 11, 0.02)
    rng = np.random.default_rng(3)
    poses = board_views(board, RGB, 2, rng, distance=(0.5, 0.6), tilt_deg=20, reach=0.3)
    r = BoardRenderer(RGB, board, supersample=2)
    for rvec, tvec in poses:
        img = rgb_look(r.render(rvec, tvec), rng)
        det = detect(img, board)
        assert det is not None
        assert np.abs(det.points - true_points(RGB, rvec, tvec, board)).max() < 0.5
        # inverted (thermal-like) circles are found through the pre-processing
        th = thermal_look(r.render(rvec, tvec), rng)
        dt = detect(th, board, thermal=True)
        assert dt is not None
        assert np.abs(dt.points - true_points(RGB, rvec, tvec, board)).max() < 0.5


def test_cli_rig_poses_and_register(scene, detected, intrinsics, tmp_path):
    from thermogis.calibration.posing import sensor_doc, write_json
    from thermogis.cli import main

    root, truth = scene
    write_json(tmp_path / "rgb.json", sensor_doc("rgb", intrinsics[0].sensor))
    write_json(tmp_path / "th.json", sensor_doc("thermal", intrinsics[1].sensor))
    write_cameras(tmp_path / "c.json", CameraSet(sensors={"other": RGB}, images=[]))
    run = CliRunner().invoke
    # ten of the pairs keep the run short
    for band in ("rgb", "thermal"):
        (tmp_path / band).mkdir()
        for p in sorted((root / band).iterdir())[:10]:
            (tmp_path / band / p.name).symlink_to(p)
    r = run(main, ["calibrate-rig", "--rgb", str(tmp_path / "rgb"), "--thermal",
                   str(tmp_path / "thermal"),
                   "--cols", "9", "--rows", "6", "--square", "0.04", "--rgb-sensor",
                   str(tmp_path / "rgb.json"), "--thermal-sensor", str(tmp_path / "th.json"),
                   "--out", str(tmp_path / "rig.json"), "--cameras", str(tmp_path / "c.json"),
                   "--quiet"])
    assert r.exit_code == 0, r.output
    # --cameras wrote both sensors and the rig into the existing cameras.json
    written = read_cameras(tmp_path / "c.json")
    assert set(written.sensors) == {"rgb", "thermal", "other"}
    assert written.sensors["thermal"] == intrinsics[1].sensor
    assert written.rig["thermal"].from_sensor == "rgb"
    cams, reg = read_rig_file(tmp_path / "rig.json")
    assert np.allclose(cams.rig["thermal"].t, written.rig["thermal"].t)
    rig = the_rig(cams)
    assert np.abs(rig.t - RIG.t).max() < 2e-3 and rotation_angle_deg(rig.R, RIG.R) < 0.1
    assert reg["rig_rms_px"] < reg["homography_rms_px"]
    report = json.loads((tmp_path / "rig.report" / "report.json").read_text())
    assert report["pairs_used"] >= 8
    assert (tmp_path / "rig.report" / "corners.png").is_file()
    # cameras.json with the RGB poses → thermal poses through the rig
    cset = CameraSet(sensors={"rgb": intrinsics[0].sensor}, images=[], root=root)
    for key, (R, t) in rgb_image_poses(detected, intrinsics).items():
        cset.images.append(ImageEntry(id=key, sensor="rgb", path=f"rgb/{key}_W.png", R=R, t=t))
    write_cameras(root / "cameras.json", cset)
    r = run(main, ["rig-poses", "--cameras", str(root / "cameras.json"), "--rig",
                   str(tmp_path / "rig.json"), "--thermal", str(root / "thermal"), "--out",
                   str(root / "cameras_thermal.json")])
    assert r.exit_code == 0, r.output
    new = read_cameras(root / "cameras_thermal.json")
    assert set(new.sensors) == {"rgb", "thermal"} and "thermal" in new.rig
    th = {im.id: im for im in new.images if im.sensor == "thermal"}
    _, _, rvec, tvec = truth["0003"]
    got = true_points(new.sensors["thermal"], th["0003_thermal"].R, th["0003_thermal"].t)
    assert np.abs(got - true_points(THERMAL, rvec, tvec)).max() < 0.5
    r = run(main, ["register-images", "--rig", str(tmp_path / "rig.json"), "--rgb",
                   str(root / "rgb" / "0003_W.png"), "--thermal",
                   str(root / "thermal" / "0003_T.tif"), "--out", str(tmp_path / "reg"),
                   "--method", "homography", "--quiet"])
    assert r.exit_code == 0, r.output
    assert tifffile.imread(tmp_path / "reg" / "0003_W.rgbt.tif").shape == (768, 960, 4)


def test_small_low_contrast_board_found_by_upscaling():
    """5–6 px squares, 3 K contrast: plain detection fails, the ×2 upscaled stage finds it."""
    from thermogis.calibration.boards import to_8bit
    from thermogis.calibration.render import look_at_pose

    small = Sensor(320, 256, 385.0, 385.0, 160.0, 128.0)
    r = BoardRenderer(small, BOARD)
    centre = BOARD.object_points().mean(axis=0)
    rvec, tvec = look_at_pose(centre + np.array([0.05, 0.03, -2.6]), centre, 5.0)
    th = thermal_look(r.render(rvec, tvec), np.random.default_rng(0), hot=24.0, cold=21.0,
                      blur=1.0, noise=0.1)
    g = to_8bit(th)
    assert detect(g, BOARD, thermal=False) is None and detect(255 - g, BOARD,
                                                               thermal=False) is None
    det = detect(th, BOARD, thermal=True)
    assert det is not None and det.method.startswith("upscaled")
    ref = true_points(small, rvec, tvec)
    pts = det.points if np.abs(det.points - ref).max() < np.abs(det.points[::-1] - ref).max() \
        else det.points[::-1]
    assert np.abs(pts - ref).max() < 0.6  # refined on the original pixels


def test_hot_spot_does_not_hide_the_board(scene):
    """Robust percentiles: a 300 °C lamp in view must not flatten the board's contrast."""
    root, _ = scene
    th = tifffile.imread(root / "thermal" / "0001_T.tif")
    th[5:25, 5:25] = 300.0
    th[-6:-1, -6:-1] = -40.0
    th[30:34, 30:34] = np.nan
    from thermogis.calibration.boards import to_8bit

    g = to_8bit(th)
    # hot (31 °C) and foil (19 °C) squares keep nearly the full 8-bit range; min-max scaling
    # would squeeze them into (31 − 19) / 340 of it, about 9 grey levels
    board = (th > 18.0) & (th < 32.0)
    assert np.percentile(g[board & (th > 28.0)], 50) > 230
    assert np.percentile(g[board & (th < 22.0)], 50) < 25
    assert g[7, 7] == 255 and g[-3, -3] == 0 and g[31, 31] == 0
    assert detect(th, BOARD, thermal=True) is not None


def test_registration_drops_rays_outside_the_thermal_view():
    """A wide RGB lens and a strongly distorted thermal one: no ghosts from polynomial fold-back."""
    wide = Sensor(800, 600, 300.0, 300.0, 399.5, 299.5)  # ≈ 106° wide
    barrel = Sensor(160, 120, 200.0, 200.0, 79.5, 59.5, k1=-0.4)
    rig = RigEntry("thermal", "rgb", np.eye(3), np.zeros(3))
    mu, mv = registration_maps(wide, barrel, rig=rig)
    inside = (mu >= -0.5) & (mu <= 159.5) & (mv >= -0.5) & (mv <= 119.5)
    # pixels mapping into the thermal frame lie within its field of view around the centre
    x = (np.arange(800) - 399.5) / 300.0
    y = (np.arange(600) - 299.5) / 300.0
    r = np.hypot(*np.meshgrid(x, y))
    assert inside.any() and r[inside].max() < 1.1 * np.hypot(80, 60) / 200.0 * 1.3
    # with the same lens and no offset the map is the identity on the thermal frame
    same = registration_maps(barrel, barrel, rig=rig)
    uu, vv = np.meshgrid(np.arange(160.0), np.arange(120.0))
    assert np.abs(same[0] - uu).max() < 1e-3 and np.abs(same[1] - vv).max() < 1e-3


def test_circle_grid_calibration():
    board = Board("circles", 4, 11, 0.02)
    cam = Sensor(640, 480, 620.0, 622.0, 318.0, 243.0, k1=-0.15, k2=0.05)
    rng = np.random.default_rng(11)
    r = BoardRenderer(cam, board, supersample=2)
    views = []
    for i, (rvec, tvec) in enumerate(board_views(board, cam, 12, rng, distance=(0.45, 0.7),
                                                 tilt_deg=40, reach=0.6)):
        det = detect(rgb_look(r.render(rvec, tvec), rng), board)
        views.append(View(f"c{i}", (640, 480), det))
    res = calibrate_views(views, board)
    assert len(res.used) >= 10
    for k in ("fx", "fy", "cx", "cy"):
        assert getattr(res.sensor, k) == pytest.approx(getattr(cam, k), rel=0.005), k
    assert res.sensor.k1 == pytest.approx(-0.15, abs=0.03)
