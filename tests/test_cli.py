"""The command line: fuse and info end to end, one-line errors, exit codes, nothing half-written."""

import laspy
import numpy as np
import pytest
from click.testing import CliRunner

from support.scene import make_box_scene
from thermogis.cli import main


@pytest.fixture(scope="module")
def scene_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("cli")
    make_box_scene(d, spacing=0.5, n_cameras=6)
    return d


def run(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


def test_fuse_then_info(scene_dir, tmp_path):
    out = tmp_path / "fused.laz"
    r = run("fuse", "--cloud", scene_dir / "cloud.laz", "--cameras", scene_dir / "cameras.json",
            "--out", out, "--quiet")
    assert r.exit_code == 0, r.output
    assert "observed" in r.output and "SAV" in r.output
    las = laspy.read(out)
    assert las.header.parse_crs().to_epsg() == 25832
    # The file holds exactly what the API computes.
    import thermogis

    ref = thermogis.fuse(thermogis.read_cloud(scene_dir / "cloud.laz"),
                         thermogis.read_cameras(scene_dir / "cameras.json"))
    np.testing.assert_array_equal(las["thermal_count"], ref.count)
    seen = ref.count > 0
    assert seen.mean() > 0.5
    np.testing.assert_array_equal(las["thermal_mean"][seen], ref.mean[seen])
    np.testing.assert_array_equal(las["thermal_sd"][seen], ref.sd[seen])
    info = run("info", out)
    assert info.exit_code == 0
    assert "EPSG:25832" in info.output and "thermal_mean" in info.output
    assert "observed" in info.output and "SAV" in info.output
    js = run("info", out, "--json")
    import json

    d = json.loads(js.output)
    assert d["points"] == len(las.points) and d["observed"] == int(seen.sum())
    assert d["crs"] == "EPSG:25832" and d["sav"] == pytest.approx(ref.sav, rel=1e-5)
    assert d["thermal"]["thermal_mean"]["mean"] == pytest.approx(float(ref.mean[seen].mean()), rel=1e-5)


def test_ray_with_no_threshold(scene_dir, tmp_path):
    out = tmp_path / "ray.las"
    r = run("fuse", "--cloud", scene_dir / "cloud.laz", "--cameras", scene_dir / "cameras.json",
            "--out", out, "--method", "ray", "--max-distance", "none", "--quiet")
    assert r.exit_code == 0, r.output
    summary = [v for v in laspy.read(out).vlrs if v.record_id == 3][0]
    assert b'"max_distance": null' in summary.record_data and b'"method": "ray"' in summary.record_data


@pytest.mark.parametrize("args, message", [
    (["--cloud", "{d}/missing.laz"], "missing.laz: no such file — check the --cloud path"),
    (["--cameras", "{d}/missing.json"], "missing.json: no such file"),
    (["--out", "{d}/cloud.laz"], "the output is an input"),
    (["--out", "{d}/nodir/x.laz"], "output folder does not exist"),
])
def test_user_errors_are_one_line_with_exit_2(scene_dir, tmp_path, args, message):
    base = {"--cloud": "{d}/cloud.laz", "--cameras": "{d}/cameras.json", "--out": str(tmp_path / "o.laz")}
    base.update(dict(zip(args[::2], args[1::2], strict=True)))
    argv = ["fuse", "--quiet"] + [x.format(d=scene_dir) for kv in base.items() for x in kv]
    r = CliRunner().invoke(main, argv)
    assert r.exit_code == 2
    assert message in r.output
    lines = [ln for ln in r.output.splitlines() if ln.strip()]
    assert lines[-1].startswith("error: ") and "Traceback" not in r.output
    assert not (tmp_path / "o.laz").exists()
    assert [p.name for p in tmp_path.iterdir()] == []


def test_bad_max_distance(scene_dir, tmp_path):
    r = run("fuse", "--cloud", scene_dir / "cloud.laz", "--cameras", scene_dir / "cameras.json",
            "--out", tmp_path / "o.laz", "--max-distance", "far")
    assert r.exit_code == 2 and "not a number of metres" in r.output


def test_wrong_image_size_is_reported(scene_dir, tmp_path):
    import shutil

    import tifffile

    d = tmp_path / "s"
    shutil.copytree(scene_dir, d)
    tifffile.imwrite(d / "thermal" / "0002.tiff", np.zeros((8, 8), np.float32))
    r = run("fuse", "--cloud", d / "cloud.laz", "--cameras", d / "cameras.json", "--out",
            tmp_path / "o.laz", "--quiet")
    assert r.exit_code == 2
    assert "0002.tiff: image is 8×8 but sensor 'thermal' is 640×512" in r.output
    assert not (tmp_path / "o.laz").exists()


def test_incidence_and_range_filters(scene_dir, tmp_path):
    base = ["fuse", "--cloud", scene_dir / "cloud.laz", "--cameras", scene_dir / "cameras.json",
            "--quiet"]
    assert run(*base, "--out", tmp_path / "all.las").exit_code == 0
    r = run(*base, "--out", tmp_path / "f.las", "--max-incidence", "45", "--max-range", "33")
    assert r.exit_code == 0, r.output
    every, kept = laspy.read(tmp_path / "all.las"), laspy.read(tmp_path / "f.las")
    seen = np.asarray(kept["thermal_count"]) > 0
    assert np.all(np.asarray(kept["thermal_angle"])[seen] <= 45.0)
    assert np.all(np.asarray(kept["thermal_range"])[seen] <= 33.0)
    assert seen.sum() < (np.asarray(every["thermal_count"]) > 0).sum()
    assert np.all(np.asarray(kept["thermal_count"]) <= np.asarray(every["thermal_count"]))
