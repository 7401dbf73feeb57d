"""`poses thermal` (and its deprecated alias `rig-poses`): one command, one pairing rule.

The real pairs are the 40 Workswell WIRIS Pro captures in the shared sample data
(``VisJPG/<time>-visible.jpg`` ↔ ``RadJPG/<time>-radiometric.jpg``, same camera head).
"""

from __future__ import annotations

import hashlib

import cv2
import numpy as np
from click.testing import CliRunner

from thermogis.cameras import CameraSet, ImageEntry, RigEntry, Sensor, read_cameras, write_cameras
from thermogis.cli import main

VIS = Sensor(1920, 1080, 1500.0, 1500.0, 959.5, 539.5)
TH = Sensor(640, 512, 750.0, 750.0, 319.5, 255.5)
RIG = RigEntry("thermal", "rgb", cv2.Rodrigues(np.array([0.004, -0.01, 0.002]))[0],
               np.array([0.03, -0.005, 0.0]))


def wiris_cameras(shared_data, tmp_path, drop=()):
    """cameras.json (in tmp_path) posing every WIRIS visible image, the thermal sensor and rig."""
    folder = shared_data / "real" / "thermitage-arco-wirispro"
    images = []
    for k, p in enumerate(sorted((folder / "VisJPG").glob("*-visible.jpg"))):
        if p.name in drop:
            continue
        R = cv2.Rodrigues(np.array([0.0, 0.05 * k, 0.0]))[0]
        images.append(ImageEntry(p.name, "rgb", str(p), R, np.array([0.1 * k, 0.0, 4.0])))
    cams = CameraSet(sensors={"rgb": VIS, "thermal": TH}, images=images, rig={"thermal": RIG},
                     root=tmp_path)
    write_cameras(tmp_path / "cameras.json", cams)
    return folder, read_cameras(tmp_path / "cameras.json")


def test_poses_thermal_pairs_wiris_visible_and_radiometric_by_name(shared_data, tmp_path):
    folder, cams = wiris_cameras(shared_data, tmp_path)
    assert len(cams.images) == 40
    before = hashlib.sha256((tmp_path / "cameras.json").read_bytes()).hexdigest()
    (tmp_path / "out").mkdir()
    r = CliRunner().invoke(main, ["poses", "thermal", "--cameras", str(tmp_path / "cameras.json"),
                                  "--thermal-images", str(folder / "RadJPG"),
                                  "--out", str(tmp_path / "out" / "cameras.json")])
    assert r.exit_code == 0, r.output
    assert "40 thermal image(s) posed through the rig" in r.output and "warning" not in r.output
    out = read_cameras(tmp_path / "out" / "cameras.json")
    rgb = {im.id: im for im in out.images if im.sensor == "rgb"}
    th = [im for im in out.images if im.sensor == "thermal"]
    assert len(th) == 40
    for im in th:
        path = out.image_path(im)
        assert path.is_file() and path.parent.name == "RadJPG"
        partner = rgb[im.extra["paired_rgb"]]
        # same capture: the time stamp that names both files
        assert path.name.replace("-radiometric.jpg", "") == partner.id.replace("-visible.jpg", "")
        X = np.array([0.5, -0.2, 6.0])
        assert np.allclose(im.R @ X + im.t, RIG.R @ (partner.R @ X + partner.t) + RIG.t)
        assert out.image_path(partner).is_file()  # the RGB paths moved with the new file
    assert hashlib.sha256((tmp_path / "cameras.json").read_bytes()).hexdigest() == before


def test_poses_thermal_with_one_rgb_missing_pairs_the_rest_by_name(shared_data, tmp_path):
    """The old rule (sorted order, equal counts) refused or shifted every pair after a gap."""
    gone = "11-05-23-675-visible.jpg"
    folder, cams = wiris_cameras(shared_data, tmp_path, drop=(gone,))
    r = CliRunner().invoke(main, ["poses", "thermal", "--cameras", str(tmp_path / "cameras.json"),
                                  "--thermal-images", str(folder / "RadJPG"),
                                  "--out", str(tmp_path / "out.json")])
    assert r.exit_code == 0, r.output
    assert "39 thermal image(s) posed" in r.output and "1 without" in r.output
    assert "warning: 11-05-23-675-radiometric.jpg: no rgb partner" in r.stderr
    out = read_cameras(tmp_path / "out.json")
    th = {out.image_path(im).name: im.extra["paired_rgb"] for im in out.images
          if im.sensor == "thermal"}
    assert th["11-05-55-392-radiometric.jpg"] == "11-05-55-392-visible.jpg"
    assert "11-05-23-675-radiometric.jpg" not in th


def test_rig_poses_is_a_deprecated_alias_of_poses_thermal(shared_data, tmp_path):
    folder, cams = wiris_cameras(shared_data, tmp_path)
    # the rig comes from a rig.json here (as calibrate-rig writes it), not from cameras.json
    bare = CameraSet(sensors={"rgb": VIS}, images=cams.images, root=tmp_path)
    write_cameras(tmp_path / "bare.json", bare)
    write_cameras(tmp_path / "rig.json", CameraSet(sensors={"rgb": VIS, "thermal": TH},
                                                   images=[], rig={"thermal": RIG}))
    common = ["--cameras", str(tmp_path / "bare.json"), "--rig", str(tmp_path / "rig.json")]
    run = CliRunner().invoke
    a = run(main, ["poses", "thermal", *common, "--thermal-images", str(folder / "RadJPG"),
                   "--out", str(tmp_path / "a.json")])
    b = run(main, ["rig-poses", *common, "--thermal", str(folder / "RadJPG"),
                   "--out", str(tmp_path / "b.json")])
    assert a.exit_code == 0 and b.exit_code == 0, a.output + b.output
    assert "deprecated" not in a.stderr
    notice = [ln for ln in b.stderr.splitlines() if "deprecated" in ln]
    assert notice == ["note: `thermogis rig-poses` is deprecated; use `thermogis poses thermal` "
                      "(same options, --thermal is --thermal-images)"]
    assert (tmp_path / "a.json").read_text() == (tmp_path / "b.json").read_text()
    assert "thermal" in read_cameras(tmp_path / "a.json").rig


def test_poses_thermal_without_any_partner_is_one_line_and_writes_nothing(tmp_path):
    (tmp_path / "th").mkdir()
    cv2.imwrite(str(tmp_path / "th" / "IR_0001.png"), np.zeros((8, 8), np.uint8))
    R = np.eye(3)
    cams = CameraSet(sensors={"rgb": VIS, "thermal": TH}, rig={"thermal": RIG}, root=tmp_path,
                     images=[ImageEntry("a", "rgb", "DSC_0001.JPG", R, np.zeros(3))])
    write_cameras(tmp_path / "c.json", cams)
    r = CliRunner().invoke(main, ["poses", "thermal", "--cameras", str(tmp_path / "c.json"),
                                  "--thermal-images", str(tmp_path / "th"),
                                  "--out", str(tmp_path / "out.json")])
    assert r.exit_code == 2
    assert r.stderr.strip().splitlines() == [
        f"error: {tmp_path / 'th'}: none of the 1 thermal image(s) found an RGB partner — name "
        "pairs alike (e.g. DJI_0001_W.JPG / DJI_0001_T.JPG) or give --pairs"]
    assert not (tmp_path / "out.json").exists()
