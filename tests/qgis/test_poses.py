"""Import poses through the provider: OpenSfM's Berlin example (3 shots, known conventions)."""

from __future__ import annotations

import laspy
import numpy as np
import pytest

pytest.importorskip("qgis.core", reason="needs QGIS' Python bindings (Debian: python3-qgis)")
from qgis.core import QgsProcessingException  # noqa: E402

from conftest import run_alg  # noqa: E402
from thermogis.cameras import (  # noqa: E402
    CameraSet,
    ImageEntry,
    RigEntry,
    Sensor,
    read_cameras,
    write_cameras,
)
from thermogis.poses.importers import import_poses  # noqa: E402
from thermogis.poses.opensfm import import_opensfm  # noqa: E402


def test_import_opensfm(shared_data, tmp_path, project):
    folder = shared_data / "sfm" / "opensfm-berlin"
    results, _ = run_alg("thermogis:importposes", {
        "INPUT": str(folder / "reconstruction_example.json"), "FORMAT": 4,
        "IMAGES": str(folder / "images"), "OUTPUT": str(tmp_path / "cameras.json"),
        "POSITIONS": str(tmp_path / "cameras.gpkg")})
    assert results["IMAGES_POSED"] == 3 and results["SKIPPED"] == 0
    cams = read_cameras(tmp_path / "cameras.json")
    assert len(cams.images) == 3 and len(cams.sensors) == 1
    # The same poses as the API's importer gives.
    direct = import_opensfm(folder / "reconstruction_example.json", folder / "images")
    by_id = {im.id: im for im in direct.cameras.images}
    for im in cams.images:
        np.testing.assert_allclose(im.R, by_id[im.id].R, atol=1e-12)
        np.testing.assert_allclose(im.t, by_id[im.id].t, atol=1e-9)
        # Image paths are relative to the written cameras.json and find the images.
        assert not im.path.startswith("/") and (tmp_path / im.path).resolve().is_file()
    # the camera positions layer: one point per image at its centre (plus the offset)
    (layer,) = project.mapLayersByName("imported cameras")
    by_index = {f["image_index"]: f for f in layer.getFeatures()}
    assert len(by_index) == 3
    for i, im in enumerate(cams.images):
        p = by_index[i].geometry().constGet()
        np.testing.assert_allclose([p.x(), p.y(), p.z()], im.center + cams.offset, atol=1e-9)
        assert by_index[i]["filename"] == im.path


def test_import_errors(tmp_path):
    with pytest.raises(QgsProcessingException, match="Import poses: '.*missing.json' does not"):
        run_alg("thermogis:importposes", {"INPUT": str(tmp_path / "missing.json"), "FORMAT": 4,
                                          "OUTPUT": str(tmp_path / "cameras.json")})
    (tmp_path / "bad.json").write_text("{not json")
    with pytest.raises(QgsProcessingException, match="Import camera poses: .*bad.json"):
        run_alg("thermogis:importposes", {"INPUT": str(tmp_path / "bad.json"), "FORMAT": 4,
                                          "OUTPUT": str(tmp_path / "cameras.json")})
    assert not (tmp_path / "cameras.json").exists()


def test_import_tracks_and_sparse_points_reach_the_api(shared_data, tmp_path):
    folder = shared_data / "sfm" / "opensfm-berlin"
    results, _ = run_alg("thermogis:importposes", {
        "INPUT": str(folder / "reconstruction_example.json"), "FORMAT": 4,
        "TRACKS": str(folder / "tracks_example.csv"), "IMAGES": str(folder / "images"),
        "OUTPUT": str(tmp_path / "cameras.json"), "POINTS": str(tmp_path / "sparse.las")})
    model = import_poses(folder / "reconstruction_example.json", "opensfm", folder / "images",
                         tracks=folder / "tracks_example.csv")
    assert results["SPARSE_POINTS"] == len(model.points) > 0
    las = laspy.read(tmp_path / "sparse.las")
    np.testing.assert_allclose(np.column_stack([las.x, las.y, las.z]),
                               model.points + model.cameras.offset, atol=1e-3)


def _bundler_export(tmp_path, shared_data):
    folder = shared_data / "sfm" / "opensfm-berlin"
    run_alg("thermogis:importposes", {
        "INPUT": str(folder / "reconstruction_example.json"), "FORMAT": 4,
        "IMAGES": str(folder / "images"), "OUTPUT": str(tmp_path / "cameras.json")})
    return tmp_path / "cameras.json"


def test_export_poses_colmap_and_bundler_round_trip(shared_data, tmp_path):
    cameras = _bundler_export(tmp_path, shared_data)
    results, _ = run_alg("thermogis:exportposes", {
        "CAMERAS": str(cameras), "FORMAT": 0, "OUTPUT": str(tmp_path / "colmap" / "cameras.txt")})
    assert results["IMAGES"] == 3 and results["OUTPUT"] == str(tmp_path / "colmap")
    assert (tmp_path / "colmap" / "cameras.txt").read_text().count("RADIAL") == 1
    out = tmp_path / "b" / "bundle.out"
    out.parent.mkdir()
    run_alg("thermogis:exportposes", {"CAMERAS": str(cameras), "FORMAT": 2, "OUTPUT": str(out)})
    # the Bundler list under another name: the check's LIST parameter finds it
    (out.parent / "list.txt").rename(out.parent / "names.txt")
    back = import_poses(out, "bundler", shared_data / "sfm" / "opensfm-berlin" / "images",
                        list_file=out.parent / "names.txt")
    orig = {im.id: im for im in read_cameras(cameras).images}
    for im in back.cameras.images:
        np.testing.assert_allclose(im.center + back.cameras.offset,
                                   orig[im.id].center + read_cameras(cameras).offset, atol=1e-4)
    images = str(shared_data / "sfm" / "opensfm-berlin" / "images")
    with pytest.raises(QgsProcessingException, match="list.txt"):
        run_alg("thermogis:importposes", {"INPUT": str(out), "FORMAT": 3, "IMAGES": images,
                                          "OUTPUT": str(tmp_path / "back.json")})
    results, _ = run_alg("thermogis:importposes", {
        "INPUT": str(out), "FORMAT": 3, "LIST": str(out.parent / "names.txt"), "IMAGES": images,
        "OUTPUT": str(tmp_path / "back.json")})
    assert len(read_cameras(tmp_path / "back.json").images) == 3
    # A Bundler file written from cameras.json holds no 2D observations: checking it is refused
    # with what is needed, and its LIST parameter is read (the list's name is not the issue).
    with pytest.raises(QgsProcessingException, match="no 2D observations"):
        run_alg("thermogis:checkposes", {"INPUT": str(out), "FORMAT": 4, "IMAGES": images,
                                         "LIST": str(out.parent / "names.txt")})


def test_export_poses_refuses_a_wrong_suffix(shared_data, tmp_path):
    cameras = _bundler_export(tmp_path, shared_data)
    with pytest.raises(QgsProcessingException, match=r"must end in \.xml"):
        run_alg("thermogis:exportposes", {"CAMERAS": str(cameras), "FORMAT": 1,
                                          "OUTPUT": str(tmp_path / "x.txt")})
    assert not (tmp_path / "x.txt").exists()


def _rig_cameras(tmp_path):
    R = np.diag([1.0, -1.0, -1.0])
    rig = RigEntry("thermal", "rgb", np.eye(3), np.array([0.05, 0.0, 0.0]))
    cams = CameraSet(sensors={"rgb": Sensor(400, 300, 350, 350, 199.5, 149.5),
                              "thermal": Sensor(64, 48, 60, 60, 31.5, 23.5)},
                     images=[ImageEntry(f"R{k}.jpg", "rgb", f"rgb/R{k}.jpg", R,
                                        -R @ [k, 0.0, 30.0]) for k in range(3)],
                     rig={"thermal": rig})
    write_cameras(tmp_path / "in.json", cams)
    return cams, rig


def test_thermal_poses_from_pairs(tmp_path):
    _rig_cameras(tmp_path)
    (tmp_path / "pairs.csv").write_text(
        "thermal,rgb\nT0.jpg,R0.jpg\nT2.jpg,R2.jpg\nT9.jpg,R9.jpg\n")
    results, _ = run_alg("thermogis:thermalposes", {
        "CAMERAS": str(tmp_path / "in.json"), "PAIRS": str(tmp_path / "pairs.csv"),
        "OUTPUT": str(tmp_path / "out.json")})
    assert (results["POSED"], results["UNPOSED"]) == (2, 1)
    t2 = next(im for im in read_cameras(tmp_path / "out.json").images
              if im.sensor == "thermal" and im.path.endswith("T2.jpg"))
    # x_th = x_rgb + (0.05, 0, 0): the thermal centre sits at x_rgb = −0.05 (world −x here)
    np.testing.assert_allclose(t2.center, [2.0 - 0.05, 0.0, 30.0], atol=1e-12)


def test_thermal_poses_from_a_rig_file_pair_by_name(tmp_path):
    _, rig = _rig_cameras(tmp_path)
    rig_only = CameraSet(sensors={"rgb": Sensor(400, 300, 350, 350, 199.5, 149.5),
                                  "thermal": Sensor(64, 48, 60, 60, 31.5, 23.5)},
                         images=[], rig={"thermal": rig})
    write_cameras(tmp_path / "rig.json", rig_only)
    (tmp_path / "thermal").mkdir()
    for k in (0, 1, 7):  # R0/R1 have partners by name, R7 none
        (tmp_path / "thermal" / f"R{k}.jpg").write_bytes(b"")
    with pytest.raises(QgsProcessingException, match="does not exist"):
        run_alg("thermogis:thermalposes", {
            "CAMERAS": str(tmp_path / "in.json"), "RIG": str(tmp_path / "rig.json"),
            "PAIRS": str(tmp_path / "no.csv"), "OUTPUT": str(tmp_path / "out.json")})
    results, _ = run_alg("thermogis:thermalposes", {
        "CAMERAS": str(tmp_path / "in.json"), "RIG": str(tmp_path / "rig.json"),
        "THERMAL_IMAGES": str(tmp_path / "thermal"), "OUTPUT": str(tmp_path / "out.json")})
    assert (results["POSED"], results["UNPOSED"]) == (2, 1)
    out = read_cameras(tmp_path / "out.json")
    th = sorted((im for im in out.images if im.sensor == "thermal"), key=lambda im: im.path)
    np.testing.assert_allclose(th[1].center, [1.0 - 0.05, 0.0, 30.0], atol=1e-12)
