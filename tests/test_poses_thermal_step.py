"""thermogis.poses.thermalstep (the plugin's thermal-poses step) writes what the CLI writes."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

from thermogis.cameras import CameraSet, ImageEntry, RigEntry, Sensor, write_cameras
from thermogis.cli import main
from thermogis.errors import InputError
from thermogis.poses.thermalstep import pose_from_pairs, pose_from_rig_file

RGB = Sensor(400, 300, 350, 350, 199.5, 149.5)
THERMAL = Sensor(64, 48, 60, 60, 31.5, 23.5)
RIG = RigEntry("thermal", "rgb", np.eye(3), np.array([0.05, 0.0, 0.0]))


def rgb_cameras(path):
    R = np.diag([1.0, -1.0, -1.0])
    write_cameras(path, CameraSet(sensors={"rgb": RGB, "thermal": THERMAL},
                                  images=[ImageEntry(f"R{k}.jpg", "rgb", f"rgb/R{k}.jpg", R,
                                                     -R @ [k, 0.0, 30.0]) for k in range(3)],
                                  rig={"thermal": RIG}))


def test_pose_from_pairs_writes_what_poses_thermal_writes(tmp_path):
    rgb_cameras(tmp_path / "in.json")
    (tmp_path / "pairs.csv").write_text("thermal,rgb\nT0.jpg,R0.jpg\nT2.jpg,R2.jpg\n"
                                        "T9.jpg,R9.jpg\n")
    r = CliRunner().invoke(main, ["poses", "thermal", "--cameras", str(tmp_path / "in.json"),
                                  "--pairs", str(tmp_path / "pairs.csv"),
                                  "--out", str(tmp_path / "cli.json")])
    assert r.exit_code == 0, r.output
    result = pose_from_pairs(tmp_path / "in.json", tmp_path / "api.json",
                             pairs=tmp_path / "pairs.csv")
    assert (result.posed, result.unposed) == (2, ["T9.jpg"])
    write_cameras(tmp_path / "api.json", result.cameras)
    assert json.loads((tmp_path / "api.json").read_text()) == \
        json.loads((tmp_path / "cli.json").read_text())
    t2 = next(im for im in result.cameras.images if im.id == "T2.jpg")
    # x_th = x_rgb + (0.05, 0, 0): the thermal centre sits at x_rgb = −0.05 (world −x here)
    np.testing.assert_allclose(t2.center, [2.0 - 0.05, 0.0, 30.0], atol=1e-12)


def test_pose_from_rig_file_writes_what_rig_poses_writes(tmp_path):
    rgb_cameras(tmp_path / "in.json")
    write_cameras(tmp_path / "rig.json", CameraSet(sensors={"rgb": RGB, "thermal": THERMAL},
                                                   images=[], rig={"thermal": RIG}))
    (tmp_path / "thermal").mkdir()
    for k in (0, 1, 7):
        (tmp_path / "thermal" / f"R{k}.jpg").write_bytes(b"")
    r = CliRunner().invoke(main, ["rig-poses", "--cameras", str(tmp_path / "in.json"),
                                  "--rig", str(tmp_path / "rig.json"), "--thermal",
                                  str(tmp_path / "thermal"), "--out", str(tmp_path / "cli.json")])
    assert r.exit_code == 0, r.output
    result = pose_from_rig_file(tmp_path / "in.json", tmp_path / "rig.json",
                                tmp_path / "api.json", thermal_images=tmp_path / "thermal")
    assert (result.posed, result.unposed) == (2, ["R7.jpg"])
    write_cameras(tmp_path / "api.json", result.cameras)
    assert json.loads((tmp_path / "api.json").read_text()) == \
        json.loads((tmp_path / "cli.json").read_text())


def test_thermal_step_refusals(tmp_path):
    rgb_cameras(tmp_path / "in.json")
    with pytest.raises(InputError, match="give a pairs CSV or a thermal image folder"):
        pose_from_pairs(tmp_path / "in.json", tmp_path / "out.json")
    (tmp_path / "sub").mkdir()
    with pytest.raises(InputError, match="must lie in the folder"):
        pose_from_rig_file(tmp_path / "in.json", tmp_path / "in.json", tmp_path / "sub" / "o.json")
