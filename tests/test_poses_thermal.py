"""Thermal poses from the RGB partner through the rig, and the coarse GPS/gimbal fallback."""

from __future__ import annotations

import numpy as np
import pytest
from pyproj import Transformer

from thermogis.calibration.posing import derive_rig_poses
from thermogis.camera import conventions as cv
from thermogis.cameras import CameraSet, ImageEntry, RigEntry, Sensor
from thermogis.errors import InputError
from thermogis.poses import thermal


def test_explicit_pairs_override_the_name_rule_and_match_rig_definition():
    rgb = Sensor(4000, 3000, 3000.0, 3000.0, 1999.5, 1499.5)
    th = Sensor(640, 512, 1090.0, 1090.0, 319.5, 255.5)
    R_rig = cv.rotvec_to_rotation([0.01, -0.02, 0.005])
    rig = RigEntry("thermal", "rgb", R_rig, np.array([0.02, -0.01, 0.003]))
    R = cv.rotvec_to_rotation([2.9, 0.3, -0.1])
    im = ImageEntry("DJI_0001.JPG", "rgb", "rgb/DJI_0001.JPG", R, np.array([1.0, -2.0, 30.0]))
    cams = CameraSet(sensors={"rgb": rgb, "thermal": th}, images=[im], rig={"thermal": rig})
    # DJI_0002.JPG does not pair with DJI_0001.JPG by name; the explicit pair says it does
    out, unmatched = derive_rig_poses(cams, rig, ["thermal/DJI_0002.JPG", "thermal/x.jpg"],
                                      {"DJI_0002.JPG": "DJI_0001.JPG", "x.jpg": "missing"})
    assert unmatched == ["x.jpg"]
    assert [i.id for i in out.images] == ["DJI_0001.JPG", "DJI_0001.JPG_thermal"]
    t_im = out.images[1]
    assert t_im.extra == {"pose_from": "rig", "paired_rgb": "DJI_0001.JPG"}
    X = np.array([3.0, 4.0, -20.0])
    x_rgb = R @ X + im.t
    assert np.allclose(t_im.R @ X + t_im.t, R_rig @ x_rgb + rig.t)
    assert derive_rig_poses(cams, rig, ["thermal/DJI_0002.JPG"])[1] == ["DJI_0002.JPG"]
    with pytest.raises(InputError, match="needs sensors"):
        derive_rig_poses(CameraSet(sensors={"rgb": rgb}, images=[im]), rig)


def test_gimbal_rotation_directions():
    R = thermal.gimbal_rotation(0, 0, 0)  # level, facing north
    assert np.allclose(R @ [0, 1, 0], [0, 0, 1]) and np.allclose(R @ [1, 0, 0], [1, 0, 0])
    R = thermal.gimbal_rotation(90, 0, 0)  # facing east
    assert np.allclose(R @ [1, 0, 0], [0, 0, 1])
    R = thermal.gimbal_rotation(0, -90, 0)  # nadir; top of the image towards north
    assert np.allclose(R @ [0, 0, -1], [0, 0, 1]) and np.allclose(R @ [0, -1, 0], [0, 1, 0])
    R = thermal.gimbal_rotation(32.5, -10.5, 0)  # DJI_H20T sample: 10.5° below the horizon
    view = R.T @ [0, 0, 1]
    assert np.degrees(np.arcsin(-view[2])) == pytest.approx(10.5)
    assert np.degrees(np.arctan2(view[0], view[1])) == pytest.approx(32.5)


def test_coarse_pose_from_metadata():
    # DJI_H20T.jpg metadata (shared/data README): 40.5638 N, −79.7650, 221.40 m
    e = thermal.thermal_from_metadata("DJI_H20T.jpg", "DJI_H20T.jpg", "thermal", 40.5638,
                                      -79.7650, 221.40, 32.5, -10.5, 0.0,
                                      offset=np.array([600000.0, 4490000.0, 0.0]))
    assert e.extra["pose_quality"] == "coarse"
    x, y, z = Transformer.from_crs("EPSG:4979", "EPSG:32617", always_xy=True).transform(
        -79.7650, 40.5638, 221.40)
    assert np.allclose(e.center + [600000.0, 4490000.0, 0.0], [x, y, z], atol=1e-6)
