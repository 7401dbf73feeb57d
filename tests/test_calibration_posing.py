"""Calibration results in cameras.json and thermal poses derived through the rig."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

from thermogis.calibration.posing import (
    derive_rig_poses,
    read_sensor_file,
    sensor_doc,
    update_cameras,
    write_json,
)
from thermogis.cameras import CameraSet, ImageEntry, RigEntry, Sensor, read_cameras, write_cameras
from thermogis.errors import FormatError, InputError

RGB = Sensor(4000, 3000, 3000.0, 3000.0, 1999.5, 1499.5)
TH = Sensor(640, 512, 1090.0, 1090.0, 319.5, 255.5, k1=-0.1)
RIG = RigEntry("thermal", "rgb", cv2.Rodrigues(np.array([0.01, -0.02, 0.005]))[0],
               np.array([0.02, 0.0, 0.001]))


def posed(i):
    R = cv2.Rodrigues(np.array([np.pi, 0.1 * i, 0.0]))[0]
    return R, np.array([1.0 * i, 2.0, 50.0])


def test_sensor_file_round_trip(tmp_path):
    write_json(tmp_path / "s.json", sensor_doc("thermal", TH))
    name, s = read_sensor_file(tmp_path / "s.json")
    assert name == "thermal" and s == TH
    # the file is a cameras.json document
    assert read_cameras(tmp_path / "s.json").sensors == {"thermal": TH}
    (tmp_path / "bare.json").write_text(json.dumps(TH.to_dict()))
    assert read_sensor_file(tmp_path / "bare.json") == ("bare", TH)
    doc = sensor_doc("rgb", RGB)
    doc["sensors"]["thermal"] = TH.to_dict()
    write_json(tmp_path / "two.json", doc)
    with pytest.raises(InputError, match="holds 2 sensors"):
        read_sensor_file(tmp_path / "two.json")
    assert read_sensor_file(tmp_path / "two.json", "thermal")[1] == TH
    (tmp_path / "bad.json").write_text('{"fx": 1}')
    with pytest.raises(FormatError, match="lacks the field"):
        read_sensor_file(tmp_path / "bad.json")


def test_update_cameras(tmp_path):
    cams = CameraSet(sensors={"rgb": RGB}, images=[
        ImageEntry("a", "rgb", "a_W.jpg", *posed(1))], root=tmp_path)
    new = update_cameras(cams, sensors={"thermal": TH}, rig=[RIG])
    assert set(new.sensors) == {"rgb", "thermal"} and new.rig["thermal"] is RIG
    assert "thermal" not in cams.sensors  # the input is left alone
    write_cameras(tmp_path / "c.json", new)
    back = read_cameras(tmp_path / "c.json")
    assert np.allclose(back.rig["thermal"].R, RIG.R) and back.rig["thermal"].from_sensor == "rgb"
    small = Sensor(2000, 1500, 1500.0, 1500.0, 999.5, 749.5)
    with pytest.raises(InputError, match="calibrated at 2000×1500"):
        update_cameras(cams, sensors={"rgb": small})


def test_derive_rig_poses(tmp_path):
    images = [ImageEntry(f"{i}", "rgb", f"rgb/DJI_{i:04d}_W.JPG", *posed(i)) for i in range(3)]
    images.append(ImageEntry("t1", "thermal", "thermal/DJI_0001_T.JPG", np.eye(3), np.zeros(3)))
    images.append(ImageEntry("t9", "thermal", "thermal/DJI_0009_T.JPG", np.eye(3), np.zeros(3)))
    cams = CameraSet(sensors={"rgb": RGB, "thermal": TH}, images=images, rig={"thermal": RIG},
                     root=tmp_path)
    (tmp_path / "thermal").mkdir()
    new_files = [tmp_path / "thermal" / n for n in ("DJI_0000_T.JPG", "DJI_0001_T.JPG",
                                                    "DJI_0005_T.JPG")]
    new, unmatched = derive_rig_poses(cams, RIG, new_files)
    assert sorted(unmatched) == ["DJI_0005_T.JPG", "DJI_0009_T.JPG"]
    th = {im.path: im for im in new.images if im.sensor == "thermal"}
    assert set(th) == {"thermal/DJI_0001_T.JPG", "thermal/DJI_0009_T.JPG",
                       "thermal/DJI_0000_T.JPG"}
    for key, i in (("thermal/DJI_0001_T.JPG", 1), ("thermal/DJI_0000_T.JPG", 0)):
        R, t = posed(i)
        # a world point maps to the same thermal-camera point both ways
        X = np.array([3.0, -1.0, 7.0])
        assert np.allclose(th[key].R @ X + th[key].t, RIG.R @ (R @ X + t) + RIG.t)
    assert np.array_equal(th["thermal/DJI_0009_T.JPG"].R, np.eye(3))  # no partner: unchanged
    assert th["thermal/DJI_0000_T.JPG"].id == "0_thermal"
    # the thermal camera centre sits the baseline away from the RGB one
    rgb0 = next(im for im in new.images if im.id == "0")
    assert np.linalg.norm(th["thermal/DJI_0000_T.JPG"].center - rgb0.center) == pytest.approx(
        np.linalg.norm(RIG.t))
    with pytest.raises(InputError, match="needs sensors"):
        derive_rig_poses(CameraSet(sensors={"rgb": RGB}, images=[]), RIG)
