"""Calibration of the real Udacity chessboard photos (../shared/data/calibration/udacity-9x6).

Figures from the data README (an OpenCV calibration of the 17 detected views): fx ≈ 1156.5,
fy ≈ 1151.3, cx ≈ 671.3, cy ≈ 389.2, k1 ≈ −0.247, RMS ≈ 1.0 px.
"""

from __future__ import annotations

import copy
import json

import cv2
import numpy as np
import pytest
from click.testing import CliRunner

from thermogis.calibration.boards import Board, list_images
from thermogis.calibration.intrinsics import (
    NOT_FOUND,
    USED,
    WRONG_SIZE,
    calibrate_views,
    detect_views,
)
from thermogis.calibration.posing import read_sensor_file
from thermogis.errors import InputError

BOARD = Board("chessboard", 9, 6, 0.04)
README = {"fx": 1156.5, "fy": 1151.3, "cx": 671.3, "cy": 389.2}


@pytest.fixture(scope="module")
def folder(shared_data):
    return shared_data / "calibration" / "udacity-9x6"


@pytest.fixture(scope="module")
def views(folder):
    return detect_views(list_images(folder), BOARD)


def fresh(views):
    return copy.deepcopy(views)


def test_intrinsics_match_readme(views):
    res = calibrate_views(fresh(views), BOARD)
    for k, ref in README.items():
        assert getattr(res.sensor, k) == pytest.approx(ref, rel=0.01), k
    assert res.sensor.k1 == pytest.approx(-0.247, abs=0.015)
    assert (res.sensor.width, res.sensor.height) == (1280, 720)
    assert 0.5 < res.rms < 1.2
    assert len(res.used) == 15  # 20 − 3 cut off − 2 of another size


def test_cut_off_views_reported_and_skipped(views):
    res = calibrate_views(fresh(views), BOARD)
    status = {v.name: v.status for v in res.views}
    assert [n for n, s in status.items() if s == NOT_FOUND] == [
        "calibration1.jpg", "calibration4.jpg", "calibration5.jpg"]
    msg = next(w for w in res.warnings if "not found" in w)
    assert "calibration1.jpg, calibration4.jpg, calibration5.jpg" in msg


def test_odd_sized_views_rejected_by_name(views):
    res = calibrate_views(fresh(views), BOARD)
    odd = [v.name for v in res.views if v.status == WRONG_SIZE]
    assert odd == ["calibration7.jpg", "calibration15.jpg"]
    msg = next(w for w in res.warnings if "1281×721" in w)
    assert "calibration7.jpg, calibration15.jpg" in msg and "1280×720" in msg
    # the board was found in them: they are left out for their size alone
    assert all(v.detection is not None for v in res.views if v.status == WRONG_SIZE)


def test_calibrating_for_the_odd_size_has_too_few_views(views):
    with pytest.raises(InputError, match=r"only 2 of 20 images .* 1281×721; at least 5 are needed"):
        calibrate_views(fresh(views), BOARD, size=(1281, 721))


def test_too_few_views_error_says_how_many(views):
    with pytest.raises(InputError, match="at least 16 are needed"):
        calibrate_views(fresh(views), BOARD, min_views=16)


def test_per_view_rms_and_outlier_rejection(views):
    vs = fresh(views)
    # corrupt one view: shift half its corners by 6 px
    bad = next(v for v in vs if v.name == "calibration10.jpg")
    bad.detection.points[::2] += 6.0
    res = calibrate_views(vs, BOARD)
    assert bad.status == "outlier"
    assert any("calibration10.jpg" in w and "outlier" in w for w in res.warnings)
    used = res.used
    assert len(used) == 14
    med = np.median([v.rms for v in used])
    assert all(v.rms < 2.5 * med for v in used)
    assert res.sensor.fx == pytest.approx(README["fx"], rel=0.01)


def test_coverage_warns_about_uncovered_edges(views):
    vs = fresh(views)
    res = calibrate_views(vs, BOARD)
    gaps = res.coverage["edge_gap_fraction"]
    assert set(gaps) == {"left", "right", "top", "bottom"}
    # the corners stay more than 10 % of the height away from the bottom edge in this set
    assert gaps["bottom"] > 0.1
    assert any("bottom" in w and "edges" in w for w in res.warnings)
    strict = calibrate_views(fresh(views), BOARD, edge_margin=0.2)
    assert not any("edges" in w for w in strict.warnings)


def test_detection_is_subpixel(views):
    # cornerSubPix moves corners off the integer grid, and the refined corners fit the
    # calibrated model to about a pixel
    v = next(v for v in views if v.name == "calibration2.jpg")
    frac = np.abs(v.detection.points - np.round(v.detection.points))
    assert frac.mean() > 0.1


def test_cli_calibrate(folder, tmp_path):
    from thermogis.cli import main

    out = tmp_path / "sensor.json"
    r = CliRunner().invoke(main, ["calibrate", "--images", str(folder), "--pattern", "chessboard",
                                  "--cols", "9", "--rows", "6", "--square", "0.04", "--out",
                                  str(out), "--quiet"])
    assert r.exit_code == 0, r.output
    name, s = read_sensor_file(out)
    assert name == "rgb"
    assert s.fx == pytest.approx(README["fx"], rel=0.01)
    doc = json.loads(out.read_text())
    assert set(doc["sensors"]["rgb"]) == {"width", "height", "fx", "fy", "cx", "cy", "k1", "k2",
                                          "p1", "p2", "k3"}
    rep = tmp_path / "sensor.report"
    report = json.loads((rep / "report.json").read_text())
    assert report["views_used"] == 15
    assert sum(v["status"] == USED for v in report["views"]) == 15
    assert "calibration7.jpg" in (rep / "report.md").read_text()
    png = cv2.imread(str(rep / "corners.png"))
    assert png is not None and png.shape[1] == 960
    assert "calibration1.jpg" in r.output  # the warning list


def test_cli_no_board_is_one_line_error(tmp_path):
    from thermogis.cli import main

    (tmp_path / "blank").mkdir()
    for i in range(3):
        cv2.imwrite(str(tmp_path / "blank" / f"blank{i}.png"), np.full((60, 80), 128, np.uint8))
    r = CliRunner().invoke(main, ["calibrate", "--images", str(tmp_path / "blank"), "--cols", "9",
                                  "--rows", "6", "--square", "0.04", "--out",
                                  str(tmp_path / "s.json"), "--quiet"])
    assert r.exit_code == 2
    line = r.output.strip().splitlines()[-1]
    assert line.startswith("error: ") and "only 0 of 3 images" in line
    assert "at least 5 are needed" in line
    assert not (tmp_path / "s.json").exists()


def test_large_images_are_searched_downscaled(folder, views):
    from thermogis.calibration.boards import detect, read_board_image

    img = read_board_image(folder / "calibration2.jpg")
    big = cv2.resize(img, None, fx=3, fy=3, interpolation=cv2.INTER_CUBIC)  # 3840×2160
    det = detect(big, BOARD)
    assert det is not None and det.method == "downscaled"
    native = next(v for v in views if v.name == "calibration2.jpg").detection.points
    # refined on the full-size pixels: the same corners, three times as far out
    assert np.abs((det.points + 0.5) / 3 - 0.5 - native).max() < 0.3


def test_cancel_through_progress(folder):
    from thermogis.calibration.intrinsics import calibrate_folder
    from thermogis.errors import Cancelled

    seen = []

    def stop_after_two(fraction, message):
        seen.append(fraction)
        return len(seen) < 3

    with pytest.raises(Cancelled):
        calibrate_folder(folder, BOARD, progress=stop_after_two)
    assert len(seen) == 3 and seen == sorted(seen)
