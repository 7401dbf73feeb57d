"""CLI: poses import / export / check and georef, on real and hand-written data."""

from __future__ import annotations

import json
import sys
import types

import numpy as np
from click.testing import CliRunner

try:
    import thermogis.cli  # noqa: F401
except ModuleNotFoundError as e:  # another step's command module not merged into this branch
    for name in ("fusion", "info"):
        if e.name == f"thermogis.cli.{name}" or f"thermogis.cli.{name}" not in sys.modules:
            sys.modules.setdefault(f"thermogis.cli.{name}", types.SimpleNamespace(commands=[]))

from thermogis.cameras import read_cameras  # noqa: E402
from thermogis.cli import main  # noqa: E402
from thermogis.cli.poses import georef_cmd, poses  # noqa: E402


def test_import_opensfm_export_colmap_and_check(shared_data, tmp_path):
    d = shared_data / "sfm" / "opensfm-berlin"
    run = CliRunner()
    out = tmp_path / "cameras.json"
    r = run.invoke(poses, ["import", str(d / "reconstruction_example.json"), "--format",
                           "opensfm", "--tracks", str(d / "tracks_example.csv"), "--images",
                           str(d / "images"), "--out", str(out), "--points",
                           str(tmp_path / "sparse.las")])
    assert r.exit_code == 0, r.output
    assert "3 posed images" in r.output
    cams = read_cameras(out)
    assert [im.id for im in cams.images] == ["01.jpg", "02.jpg", "03.jpg"]
    assert cams.image_path(cams.images[0]).resolve() == (d / "images" / "01.jpg").resolve()
    r = run.invoke(poses, ["export", str(out), "--format", "colmap", "--out",
                           str(tmp_path / "colmap")])
    assert r.exit_code == 0, r.output
    assert (tmp_path / "colmap" / "cameras.txt").read_text().count("RADIAL") == 1
    r = run.invoke(poses, ["check", str(d / "reconstruction_example.json"), "--format",
                           "opensfm", "--tracks", str(d / "tracks_example.csv"), "--csv",
                           str(tmp_path / "check.csv")])
    assert r.exit_code == 0, r.output
    assert "median_px 0.796" in r.output
    rows = (tmp_path / "check.csv").read_text().splitlines()
    assert rows[1].startswith("01.jpg,1070,")


def test_import_bad_model_is_a_format_error(tmp_path):
    (tmp_path / "model").mkdir()
    (tmp_path / "model" / "cameras.txt").write_text("1 FOV 100 100 50 50 50 50 0.1\n")
    (tmp_path / "model" / "images.txt").write_text("1 1 0 0 0 0 0 0 1 a.jpg\n\n")
    r = CliRunner().invoke(main, ["poses", "import", str(tmp_path / "model"), "--format", "colmap",
                                  "--out", str(tmp_path / "c.json")])
    assert r.exit_code == 2
    assert "error:" in r.output and "FOV" in r.output and "Traceback" not in r.output
    assert not (tmp_path / "c.json").exists()


def test_georef_with_gcp_csv(tmp_path):
    from thermogis.cameras import CameraSet, ImageEntry, Sensor, write_cameras

    R = np.diag([1.0, -1.0, -1.0])
    cams = CameraSet(sensors={"s": Sensor(100, 100, 90, 90, 49.5, 49.5)},
                     images=[ImageEntry("a.jpg", "s", "a.jpg", R, -R @ [1.0, 2.0, 10.0])])
    write_cameras(tmp_path / "in.json", cams)
    # model → world: scale 2, shift (500000, 5400000, 100)
    rows = ["name,X,Y,Z,x,y,z"]
    for k, x in enumerate([(0, 0, 0), (10, 0, 0), (0, 10, 0), (0, 0, 5), (7, 3, 1)]):
        X = 2 * np.array(x, float) + [500000.0, 5400000.0, 100.0]
        rows.append(f"g{k},{X[0]},{X[1]},{X[2]},{x[0]},{x[1]},{x[2]}")
    (tmp_path / "gcp.csv").write_text("\n".join(rows) + "\n")
    r = CliRunner().invoke(georef_cmd, ["--cameras", str(tmp_path / "in.json"), "--gcp",
                                        str(tmp_path / "gcp.csv"), "--crs", "EPSG:32632",
                                        "--out", str(tmp_path / "out.json"), "--residuals",
                                        str(tmp_path / "res.csv")])
    assert r.exit_code == 0, r.output
    out = read_cameras(tmp_path / "out.json")
    assert out.crs == "EPSG:32632"
    assert np.allclose(out.images[0].center + out.offset, [500002.0, 5400004.0, 120.0])
    assert json.loads(json.dumps(out.to_dict()))["offset"] == [500000.0, 5400000.0, 0.0]
    assert len((tmp_path / "res.csv").read_text().splitlines()) == 6


def test_thermal_poses_through_rig(tmp_path):
    from thermogis.cameras import CameraSet, ImageEntry, RigEntry, Sensor, write_cameras

    R = np.diag([1.0, -1.0, -1.0])
    rig = RigEntry("thermal", "rgb", np.eye(3), np.array([0.05, 0.0, 0.0]))
    cams = CameraSet(sensors={"rgb": Sensor(400, 300, 350, 350, 199.5, 149.5),
                              "thermal": Sensor(64, 48, 60, 60, 31.5, 23.5)},
                     images=[ImageEntry(f"R{k}.jpg", "rgb", f"rgb/R{k}.jpg", R,
                                        -R @ [k, 0.0, 30.0]) for k in range(3)],
                     rig={"thermal": rig})
    write_cameras(tmp_path / "in.json", cams)
    (tmp_path / "pairs.csv").write_text(
        "thermal,rgb\nT0.jpg,R0.jpg\nT2.jpg,R2.jpg\nT9.jpg,R9.jpg\n")
    r = CliRunner().invoke(poses, ["thermal", "--cameras", str(tmp_path / "in.json"), "--pairs",
                                   str(tmp_path / "pairs.csv"), "--out",
                                   str(tmp_path / "out.json")])
    assert r.exit_code == 0, r.output
    assert "2 thermal image(s) posed" in r.output and "1 without" in r.output
    assert "warning: T9.jpg: no rgb partner" in r.output
    out = read_cameras(tmp_path / "out.json")
    t2 = next(im for im in out.images if im.path == "T2.jpg")
    # x_th = x_rgb + (0.05, 0, 0): the thermal centre sits at x_rgb = −0.05 (world −x here)
    assert np.allclose(t2.center, [2.0 - 0.05, 0.0, 30.0])
    assert t2.extra["paired_rgb"] == "R2.jpg"
