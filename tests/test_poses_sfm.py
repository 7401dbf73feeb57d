"""pycolmap SfM on OpenSfM's Lund images (a street walked with the camera facing forward)."""

from __future__ import annotations

import json
import shutil
import time

import laspy
import numpy as np
import pytest

pycolmap = pytest.importorskip("pycolmap")

from thermogis.cameras import read_cameras  # noqa: E402
from thermogis.poses.sfm import SfmOptions, run_sfm  # noqa: E402

SUBSET = ["09.jpg", "10.jpg", "11.jpg", "12.jpg", "13.jpg", "14.jpg"]


@pytest.fixture
def lund_subset(shared_data, tmp_path):
    src = shared_data / "sfm" / "opensfm-lund" / "images"
    d = tmp_path / "images"
    d.mkdir()
    for n in SUBSET:
        shutil.copy(src / n, d / n)
    return d


def test_sfm_subset_registers_all_where_defaults_register_two(lund_subset, tmp_path):
    out = tmp_path / "sfm"
    opts = SfmOptions(max_image_size=800, max_features=3000)
    r = run_sfm(lund_subset, out, opts)
    assert r.registered == 6 and r.total == 6
    cams = read_cameras(r.cameras_json)
    assert sorted(im.id for im in cams.images) == SUBSET
    assert cams.crs == "EPSG:32633"  # UTM 33N from the EXIF GPS (13.19° E)
    g = json.loads((out / "georef.json").read_text())
    assert g["rms_m"] < 10.0  # phone GPS (EXIF DOP 10 m)
    # sparse cloud as LAS in the same CRS, near the cameras
    las = laspy.read(r.sparse_las)
    xyz = np.column_stack([las.x, las.y, las.z])
    centres = np.array([im.center for im in cams.images]) + cams.offset
    assert len(xyz) == len(r.model.points) > 100
    assert np.median(np.linalg.norm(xyz[:, :2] - centres[:, :2].mean(0), axis=1)) < 200
    assert las.header.parse_crs().to_epsg() == 32633
    # COLMAP's default mapper on the same database: the forward-motion initial pair is refused
    m = tmp_path / "default"
    m.mkdir()
    o = pycolmap.IncrementalPipelineOptions()
    o.random_seed = o.mapper.random_seed = 0
    recs = pycolmap.incremental_mapping(out / "database.db", lund_subset, m, options=o)
    assert max((rec.num_reg_images() for rec in recs.values()), default=0) <= 2
    # resumable: a second run reuses features and matches
    t = time.perf_counter()
    r2 = run_sfm(lund_subset, out, opts)
    assert r2.registered == 6
    assert r2.timings["features_s"] < 1.0 and r2.timings["matching_s"] < 1.0
    assert time.perf_counter() - t < 30


@pytest.mark.slow
def test_sfm_lund_registers_all_29(shared_data, tmp_path):
    t = time.perf_counter()
    r = run_sfm(shared_data / "sfm" / "opensfm-lund" / "images", tmp_path / "sfm")
    elapsed = time.perf_counter() - t
    assert r.registered >= 27, r.registered  # 29 in every seed tried here
    g = json.loads((tmp_path / "sfm" / "georef.json").read_text())
    assert g["rms_m"] < 8.0
    print(f"lund: {r.registered}/29 registered, {r.timings}, total {elapsed:.0f} s")
