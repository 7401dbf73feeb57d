"""The threshold sweep from one projection equals separate fusions (Rust core) at each threshold;
``thermogis evaluate`` on a fused cloud with a truth field."""

import json

import numpy as np
import pytest
from click.testing import CliRunner

import thermogis
from support.scene import make_box_scene, thermal_sensor
from thermogis.cli import main
from thermogis.evaluate import THRESHOLDS, observe, sweep


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    d = tmp_path_factory.mktemp("box")
    scene = make_box_scene(d, spacing=0.3, n_cameras=8, sensor=thermal_sensor(200, 160, 340.0))
    # One set of normals for both implementations: on this regular grid the 12 nearest
    # neighbours tie at the box's edges and each KD-tree would pick others (other PCA normals,
    # other oriented splats there).
    from scipy.spatial import cKDTree

    from support.reference import spacing_normals

    _, normals = spacing_normals(scene.local, cKDTree(scene.local))
    scene.cloud.normals = normals
    return scene


@pytest.fixture(scope="module")
def swept(scene):
    obs = observe(scene.cloud, scene.cameras)
    return obs, sweep(obs, THRESHOLDS)


@pytest.mark.parametrize("threshold", THRESHOLDS)
def test_sweep_equals_separate_fusions(scene, swept, threshold):
    _, results = swept
    a = results[threshold]
    # observe() and fuse() share the core and its defaults (incidence limit 70°)
    r = thermogis.fuse(scene.cloud, scene.cameras, max_distance=threshold)
    same = r.count == a.count
    assert same.mean() > 0.999
    both = same & (r.count > 0)
    assert np.abs(r.mean[both] - a.mean[both]).max() < 1e-3
    assert np.abs(r.sd[both] - a.sd[both]).max() < 1e-3
    assert a.sav == pytest.approx(r.sav, abs=1e-3)
    assert a.emd == pytest.approx(r.emd, abs=1e-3)


def test_tighter_thresholds_keep_fewer_observations(swept):
    obs, results = swept
    kept = [int(results[t].count.sum()) for t in THRESHOLDS]
    assert kept == sorted(kept) and kept[0] < kept[-1] == len(obs)


def test_evaluate_cli_with_a_truth_field(scene, swept, tmp_path):
    _, results = swept
    cloud = scene.cloud
    cloud.dims["true_temperature"] = scene.truth.astype(np.float32)
    fused = tmp_path / "fused.laz"
    thermogis.write_cloud(fused, cloud, results[0.3])
    out = tmp_path / "eval"
    res = CliRunner().invoke(main, ["evaluate", str(fused), "--truth", "true_temperature",
                                    "--out", str(out)])
    assert res.exit_code == 0, res.output
    doc = json.loads((out / "report.json").read_text())
    g = doc["groups"]["all buildings with surroundings"]
    assert g["sav"] == pytest.approx(results[0.3].sav, abs=1e-4)
    assert g["emd"] == pytest.approx(results[0.3].emd, abs=1e-4)
    # the box scene's analytic images are exact: the fused mean is the truth up to sampling
    assert g["truth"]["compared"] == int((results[0.3].count > 0).sum()) > 0.8 * len(scene.truth)
    assert abs(g["truth"]["bias"]) < 0.2 and g["truth"]["mae"] < 0.5
    assert {"roof", "facade", "ground", "all buildings"} <= set(doc["groups"])
    roof = doc["groups"]["roof"]
    assert roof["points"] == int((scene.part == 64).sum())
    pictures = ["oblique_thermal_mean.png", "oblique_thermal_sd.png", "oblique_classes.png"]
    assert doc["figures"] == ["sd_histogram.png", "sd_density.png", "cloud_sd.png", *pictures]
    for f in ("sd_histogram.png", "sd_density.png", "cloud_sd.png", "report.md", *pictures):
        assert (out / f).stat().st_size > 1000
    # a cloud without thermal fields: one-line error, exit 2
    res = CliRunner().invoke(main, ["evaluate", str(scene.cloud.path), "--out",
                                    str(tmp_path / "eval2")])
    assert res.exit_code == 2 and "thermal_sd" in res.output
    assert not (tmp_path / "eval2").exists()


def test_core_fuse_sweep_equals_the_observation_sweep(scene, swept):
    from thermogis.fusion import fuse_sweep

    _, results = swept
    core = fuse_sweep(scene.cloud, scene.cameras, THRESHOLDS)
    assert list(core) == list(THRESHOLDS)
    for t in THRESHOLDS:
        a, r = results[t], core[t]
        same = r.count == a.count
        assert same.mean() > 0.999
        both = same & (r.count > 0)
        assert np.abs(r.mean[both] - a.mean[both]).max() < 1e-3
        assert a.sav == pytest.approx(r.sav, abs=1e-3)
        assert a.emd == pytest.approx(r.emd, abs=1e-3)
