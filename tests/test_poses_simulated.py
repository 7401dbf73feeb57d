"""SfM on a simulated survey recovers the true camera poses (issue 6).

The simulator renders each RGB photo from the true pose and writes the *reported* camera centre
(2 cm noise per axis) as EXIF GPS, as a drone logs it. ``run_sfm`` reconstructs from the photos
alone, georeferences to that GPS (EPSG:25832, the survey's CRS), and the registered poses are
compared with ``truth/cameras.json``: centre within 0.1 m, orientation within 0.2°.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import pytest

import thermogis._fusion  # noqa: F401 - a broken build must fail here, not skip
from thermogis.cameras import CameraSet, read_cameras, rotation_angle_deg
from thermogis.poses.exif import read_exif
from thermogis.simulate import SurveyConfig, simulate_survey
from thermogis.simulate.photo import crs_to_gps
from thermogis.simulate.texture import brightness

pycolmap = pytest.importorskip("pycolmap")

from thermogis.poses.sfm import SfmOptions, run_sfm  # noqa: E402

CRS = "EPSG:25832"
MAX_POSITION_M = 0.1
MAX_ROTATION_DEG = 0.2


def pose_errors(sfm: CameraSet, truth: CameraSet) -> tuple[np.ndarray, np.ndarray]:
    """Centre distance (m) and rotation angle (°) of each registered image against the truth.

    SfM names images by file name; the truth's RGB entries by ``rgb_0001`` with path
    ``../rgb/0001.jpg``. Centres are compared in full CRS coordinates (each set has its own
    offset)."""
    true_by_file = {Path(im.path).name: im for im in truth.images if im.sensor == "rgb"}
    dp, da = [], []
    for im in sfm.images:
        t = true_by_file[im.id]
        dp.append(np.linalg.norm((im.center + sfm.offset) - (t.center + truth.offset)))
        da.append(rotation_angle_deg(im.R, t.R))
    return np.array(dp), np.array(da)


def check_survey_sfm(root: Path, out: Path, options: SfmOptions) -> dict[str, float]:
    """Run SfM on ``root/rgb`` with GPS georeferencing; assert the pose accuracy; the figures."""
    t0 = time.perf_counter()
    r = run_sfm(root / "rgb", out, options, crs=CRS)
    elapsed = time.perf_counter() - t0
    n = json.loads((root / "survey.json").read_text())["images"]
    assert r.total == n
    cams = read_cameras(r.cameras_json)
    truth = read_cameras(root / "truth" / "cameras.json")
    dp, da = pose_errors(cams, truth)
    g = json.loads((out / "georef.json").read_text())
    figures = {"images": n, "registered": r.registered, "sensors": len(cams.sensors),
               "pos_max_m": float(dp.max()), "pos_median_m": float(np.median(dp)),
               "rot_max_deg": float(da.max()), "rot_median_deg": float(np.median(da)),
               "georef_rms_m": g["rms_m"], "sfm_s": elapsed, **r.timings}
    print(json.dumps(figures))
    assert r.registered == n  # every photo of a textured, overlapping survey registers
    assert cams.crs == CRS
    assert len(dp) == n
    assert dp.max() <= MAX_POSITION_M, np.round(dp, 3)
    assert da.max() <= MAX_ROTATION_DEG, np.round(da, 3)
    # The fit's residuals are the GPS noise (2 cm per axis) plus the model's own error.
    assert 0.01 < g["rms_m"] < MAX_POSITION_M
    assert g["scale"] > 0
    # The self-calibrated camera is the simulated one (f = (w / 2) / tan 28°, 564.2 px at w = 600)
    # One camera for photos of one size (SfmOptions.single_camera), however many feature chunks.
    (sensor,) = cams.sensors.values()
    rgb = truth.sensors["rgb"]
    assert (sensor.width, sensor.height) == (rgb.width, rgb.height)
    assert sensor.fx == pytest.approx(rgb.fx, rel=2e-3)
    return figures


@pytest.fixture(scope="module")
def small_survey(tmp_path_factory):
    """24 photos (600 × 450) of the city district flown at 80 m, 50 % / 30 % overlap."""
    root = tmp_path_factory.mktemp("simsfm") / "survey"
    cfg = SurveyConfig(style="city", altitude=80.0, front_overlap=0.5, side_overlap=0.3,
                       rgb_scale=0.15, spacing=2.0)
    simulate_survey(root, cfg)
    return root


def test_photos_carry_the_reported_positions_as_exif_gps(small_survey):
    rep = read_cameras(small_survey / "cameras.json")
    rgb = [im for im in rep.images if im.sensor == "rgb"]
    lla = crs_to_gps(np.array([im.center for im in rgb]) + rep.offset, CRS)
    for im, want in zip(rgb, lla, strict=True):
        e = read_exif(rep.image_path(im))
        assert (e.width, e.height) == (600, 450)
        # 1e-8° is 1 mm; the height is the centre's (80 m above ground at 115 m)
        assert e.lat == pytest.approx(want[0], abs=1e-8)
        assert e.lon == pytest.approx(want[1], abs=1e-8)
        assert e.alt == pytest.approx(want[2], abs=1e-3)
    assert 48.9 < lla[:, 0].mean() < 49.1 and 8.3 < lla[:, 1].mean() < 8.5
    assert np.median(lla[:, 2]) == pytest.approx(195.0, abs=1.0)


def test_sfm_recovers_the_true_poses_small_survey(small_survey, tmp_path):
    check_survey_sfm(small_survey, tmp_path / "sfm", SfmOptions(max_features=2048))


@pytest.mark.slow
def test_sfm_recovers_the_true_poses_demo_district(tmp_path):
    """The demo's campus and flight (103 frames, 70 % / 60 % overlap) at 800 × 600 pixels."""
    root = tmp_path / "survey"
    simulate_survey(root, SurveyConfig(rgb_scale=0.2, spacing=1.0))
    check_survey_sfm(root, tmp_path / "sfm", SfmOptions())


def test_texture_is_a_function_of_position_and_material():
    rng = np.random.default_rng(1)
    xyz = rng.uniform(-50, 50, (20000, 3))
    mat = rng.integers(0, 17, len(xyz))
    b = brightness(xyz, mat)
    assert np.array_equal(b, brightness(xyz.copy(), mat.copy()))  # the same from every view
    assert np.array_equal(b[:100], brightness(xyz[:100], mat[:100]))  # per point, not per image
    assert b.mean() == pytest.approx(1.0, abs=0.01)
    assert 0.1 < b.std() < 0.3 and b.min() > 0.0
    # materials have their own pattern; nearby points are alike (smooth), far ones are not
    other = brightness(xyz, (mat + 1) % 17)
    assert abs(np.corrcoef(b, other)[0, 1]) < 0.1
    near = brightness(xyz + 0.01, mat)
    assert np.corrcoef(b, near)[0, 1] > 0.99
