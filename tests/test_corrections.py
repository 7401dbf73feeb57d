"""Corrections on the core's single observations (issue 12 items 5, 6, 11): the records match the
fused statistics for both methods; drift correction, cos θ weight and a true weighted median give
known answers; ``fuse(corrections=…)`` / ``thermogis fuse --correct`` offer them."""

import json

import laspy
import numpy as np
import pytest
import tifffile
from click.testing import CliRunner

import thermogis
from support.scene import make_box_scene, thermal_sensor
from thermogis import corrections
from thermogis.cli import main
from thermogis.errors import InputError
from thermogis.fusion import iter_observations, observe
from thermogis.observations import Observations

BAD_IMAGE, OFFSET_K = 3, 2.0


@pytest.fixture(scope="module")
def box(tmp_path_factory):
    """The analytic box scene (8 cameras, quarter-resolution) with one image 2 K too warm."""
    d = tmp_path_factory.mktemp("box")
    scene = make_box_scene(d, spacing=0.3, n_cameras=8, sensor=thermal_sensor(160, 128, 272.5))
    path = d / "thermal" / f"{BAD_IMAGE:04d}.tiff"
    tifffile.imwrite(path, tifffile.imread(path) + np.float32(OFFSET_K))
    return d, scene, thermogis.read_cloud(d / "cloud.laz"), thermogis.read_cameras(
        d / "cameras.json")


def _obs(point, value, angle=None, image=None, n_points=None):
    point = np.asarray(point, np.uint32)
    n = len(point)
    image = np.zeros(n, np.uint32) if image is None else np.asarray(image, np.uint32)
    return Observations(point=point, image=image, value=np.asarray(value, np.float32),
                        gap=np.zeros(n, np.float32),
                        angle=np.zeros(n, np.float32) if angle is None
                        else np.asarray(angle, np.float32),
                        range=np.full(n, 10.0, np.float32),
                        n_points=n_points or int(point.max()) + 1,
                        image_ids=[str(i) for i in range(int(image.max()) + 1)],
                        image_times=[None] * (int(image.max()) + 1))


@pytest.mark.parametrize("method", ["zbuffer", "ray"])
def test_core_observations_reproduce_the_fused_statistics(box, method):
    _, _, cloud, cameras = box
    obs = observe(cloud, cameras, method, None)
    assert len(obs) > 10_000 and obs.method == method
    assert obs.angle.max() <= thermogis.fusion.DEFAULT_MAX_INCIDENCE
    for t in (0.1, 0.3):
        fused = thermogis.fuse(cloud, cameras, method=method, max_distance=t)
        mine = corrections.fuse_observations(obs, t)
        np.testing.assert_array_equal(mine.count, fused.count)
        seen = fused.count > 0
        np.testing.assert_allclose(mine.mean[seen], fused.mean[seen], atol=1e-4)
        np.testing.assert_allclose(mine.sd[seen], fused.sd[seen], atol=1e-3)
        assert mine.observations_per_image == fused.observations_per_image
    # a tighter threshold is a real cut of the records
    assert (obs.gap > 0.1).sum() > 0
    # per batch: global image indices, the same records in all
    parts = list(iter_observations(cloud, cameras, method, None, batch_size=3))
    assert len(parts) == 3
    assert [sorted(set(p.image.tolist())) for p in parts][1] == [3, 4, 5]
    assert sum(len(p) for p in parts) == len(obs)
    # each record's range is its camera's distance to its point
    local = cloud.xyz - cameras.offset
    centres = np.array([-im.R.T @ im.t for im in cameras.images])
    d = np.linalg.norm(centres[obs.image] - local[obs.point], axis=1)
    np.testing.assert_allclose(obs.range, d, rtol=1e-5)


def test_drift_correction_recovers_a_2k_offset_and_lowers_the_error(box):
    _, scene, cloud, cameras = box
    obs = observe(cloud, cameras)
    off = corrections.drift_offsets(obs, 0.3)
    others = np.delete(off, BAD_IMAGE)
    print(f"estimated offset of the +2 K image: {off[BAD_IMAGE]:.3f} K; others "
          f"{others.min():+.3f} … {others.max():+.3f} K")
    assert off[BAD_IMAGE] == pytest.approx(OFFSET_K, abs=0.1)
    assert np.abs(others).max() < 0.1
    plain = thermogis.fuse(cloud, cameras)
    fixed = thermogis.fuse(cloud, cameras, corrections=["drift"])
    assert fixed.corrections == ("drift",)
    np.testing.assert_array_equal(fixed.count, plain.count)
    seen = plain.count > 0

    def rmse(r):
        return float(np.sqrt(np.mean((r.mean[seen] - scene.truth[seen]) ** 2)))

    print(f"RMSE against the truth: plain {rmse(plain):.3f} K, drift-corrected {rmse(fixed):.3f} K")
    assert rmse(fixed) < 0.8 * rmse(plain)
    assert fixed.sav < plain.sav


def test_median_resists_the_outlier_image(box):
    _, scene, cloud, cameras = box
    obs = observe(cloud, cameras, max_distance=0.3)
    # points seen by the warm image and at least three others
    n = np.bincount(obs.point, minlength=obs.n_points)
    hit = np.zeros(obs.n_points, bool)
    hit[obs.point[obs.image == BAD_IMAGE]] = True
    sel = hit & (n >= 4)
    assert sel.sum() > 100
    mean = thermogis.fuse(cloud, cameras)
    med = thermogis.fuse(cloud, cameras, corrections="median")
    err_mean = np.abs(mean.mean[sel] - scene.truth[sel]).mean()
    err_med = np.abs(med.mean[sel] - scene.truth[sel]).mean()
    print(f"points seen by the +2 K image and ≥ 3 others: mean error {err_mean:.3f} K, "
          f"median {err_med:.3f} K")
    assert err_med < 0.6 * err_mean


def test_weighted_median_uses_its_weights():
    # point 0: values 1, 2, 10 with weights 1, 1, 5 → 10 (unweighted: 2)
    # point 1: equal weights, even count → the mean of the middle two; point 2: unobserved
    p = np.array([0, 0, 0, 1, 1, 1, 1])
    v = np.array([10.0, 1.0, 2.0, 4.0, 1.0, 3.0, 2.0])
    w = np.array([5.0, 1.0, 1.0, 2.0, 2.0, 2.0, 2.0])
    np.testing.assert_array_equal(corrections.grouped_median(p, v, 3, w)[:2], [10.0, 2.5])
    np.testing.assert_array_equal(corrections.grouped_median(p, v, 3)[:2], [2.0, 2.5])
    assert np.isnan(corrections.grouped_median(p, v, 3, w)[2])
    # the cumulative weight lands exactly on half: mean of that value and the next
    assert corrections.grouped_median(np.zeros(3, int), np.array([1.0, 3.0, 7.0]), 1,
                                      np.array([2.0, 1.0, 1.0]))[0] == 2.0
    # through the fusion: median + cos-weight, the grazing observation weighs less
    # (weights 1, 1, cos 80° = 0.17, 0.17: half the total is reached at 12; unweighted: 16)
    obs = _obs([0, 0, 0, 0], [10.0, 12.0, 20.0, 21.0], angle=[0.0, 0.0, 80.0, 80.0])
    assert corrections.apply(obs, ["median"]).mean[0] == 16.0
    assert corrections.apply(obs, ["median", "cos-weight"]).mean[0] == 12.0


def test_cos_weight_on_a_hand_example():
    # 10 °C seen along the normal (w = 1), 16 °C at 60° (w = cos 60° = 0.5)
    obs = _obs([0, 0], [10.0, 16.0], angle=[0.0, 60.0])
    r = corrections.apply(obs, "cos-weight")
    assert r.mean[0] == pytest.approx((10 + 0.5 * 16) / 1.5)  # 12
    assert r.sd[0] == pytest.approx(np.sqrt((4 + 0.5 * 16) / 1.5), rel=1e-6)  # √8
    assert corrections.fuse_observations(obs).mean[0] == 13.0
    assert r.corrections == ("cos-weight",) and r.summary()["corrections"] == ["cos-weight"]


def test_pointstats_thermal_count_does_not_wrap_at_65536():
    obs = _obs(np.zeros(70_000, int), np.full(70_000, 5.0))
    r = corrections.fuse_observations(obs)
    assert int(r.count[0]) == 70_000  # was uint16: 70 000 − 65 536 = 4 464


def test_unknown_correction_is_refused_naming_the_valid_ones(box):
    _, _, cloud, cameras = box
    with pytest.raises(InputError) as e:
        thermogis.fuse(cloud, cameras, corrections=("drift", "gain"))
    assert e.value.one_line() == ("corrections: unknown 'gain' — choose from emissivity, drift, "
                                  "cos-weight, median (comma-separated)")
    assert corrections.check("median, DRIFT") == ("drift", "median")


def test_cli_fuse_correct_is_recorded_in_the_run_summary(box, tmp_path):
    d, _, _, _ = box
    out = tmp_path / "fused.las"
    args = ["fuse", "--cloud", str(d / "cloud.laz"), "--cameras", str(d / "cameras.json"),
            "--quiet"]
    res = CliRunner().invoke(main, [*args, "--out", str(out), "--correct",
                                    "drift,median,cos-weight"])
    assert res.exit_code == 0, res.output
    vlr = [v for v in laspy.read(out).vlrs if v.record_id == 3][0]
    summary = json.loads(vlr.record_data.rstrip(b"\0"))
    assert summary["corrections"] == ["drift", "cos-weight", "median"]
    bad = tmp_path / "bad.las"
    res = CliRunner().invoke(main, [*args, "--out", str(bad), "--correct", "drift,foo"])
    assert res.exit_code == 2
    assert res.output.strip().splitlines() == [
        "error: --correct: unknown 'foo' — choose from emissivity, drift, cos-weight, "
        "median (comma-separated)"]
    assert not bad.exists()


def test_weighted_median_matches_its_definition_on_random_groups():
    # the smallest value whose cumulative weight reaches half the group's (no ties here), and
    # equal non-integer weights in pairs after a large running sum: the mean of the pair
    rng = np.random.default_rng(0)
    g, v, w = rng.integers(0, 300, 4000), rng.normal(size=4000), rng.uniform(0.1, 2, 4000)
    got = corrections.grouped_median(g, v, 300, w)
    for k in range(300):
        o = np.argsort(v[g == k])
        x, c = v[g == k][o], np.cumsum(w[g == k][o])
        assert got[k] == x[np.searchsorted(c, c[-1] / 2)]
    n = 100_000
    pairs = rng.normal(size=2 * n)
    m = corrections.grouped_median(np.repeat(np.arange(n), 2), pairs, n,
                                   np.repeat(rng.uniform(0.2, 1, n), 2))
    np.testing.assert_allclose(m, 0.5 * (pairs[0::2] + pairs[1::2]), rtol=0, atol=1e-15)


def test_group_medians_equal_grouped_median_and_numpys_median():
    # the drift estimate's per-size batches: the same values as grouped_median bit for bit
    # (ties from rounding, empty groups, groups of 1 … ~40 and one of thousands) and as
    # np.median per group
    rng = np.random.default_rng(3)
    for decimals in (0, 1, 6):
        g = np.concatenate([rng.integers(0, 400, 6000), np.full(3000, 401)])
        v = np.round(rng.normal(0.0, 3.0, len(g)), decimals)
        fast = corrections.GroupMedians(g, 403)
        for values in (v, v[::-1].copy()):
            got = fast(values)
            assert np.array_equal(got, corrections.grouped_median(g, values, 403),
                                  equal_nan=True)
            for k in (0, 17, 399, 401):
                assert got[k] == np.median(values[g == k])
            assert np.isnan(got[400]) and np.isnan(got[402])  # empty groups


def test_emissivity_correction_undoes_the_oblique_views_cold_reading():
    """One wall point at −2 °C seen at 0°, 60° and 75° under a reflected −7 °C: the readings of
    the simulator's sensor model (which uses the wall's own ε₀ = 0.93; the correction needs no ε₀)
    fuse to −2 °C with no spread; without the correction the oblique views pull the mean down."""
    from thermogis.directional import DirectionalEmissivity
    from thermogis.simulate.sensor import SensorModel

    angles = np.array([0.0, 60.0, 75.0])
    read = SensorModel().apparent(np.full(3, -2.0), np.cos(np.radians(angles)), np.full(3, 0.93))
    assert read[0] == pytest.approx(-2.0) and read[2] < read[1] < -2.1
    obs = _obs([0, 0, 0], read, angle=angles, image=[0, 1, 2])
    plain = corrections.apply(obs, ())
    assert plain.mean[0] < -2.3 and plain.sd[0] > 0.3
    fixed = corrections.apply(obs, "emissivity", directional=DirectionalEmissivity(-7.0))
    assert fixed.mean[0] == pytest.approx(-2.0, abs=2e-6)  # float32 readings
    assert fixed.sd[0] == pytest.approx(0.0, abs=2e-6)
    assert fixed.corrections == ("emissivity",)
    with pytest.raises(InputError, match="reflected temperature"):
        corrections.apply(obs, "emissivity")


def test_emissivity_correction_runs_before_the_drift_estimate():
    """Three images, the one at 70° also 1 K warm: with both corrections the offset is found on
    the emissivity-corrected values and every point comes out true (without the first, the
    70° image's cold reading would be taken for part of its offset)."""
    from thermogis.directional import DirectionalEmissivity

    d = DirectionalEmissivity(-7.0)
    truth = np.array([-2.0, 0.0, 3.0, 5.0])
    angles = np.array([0.0, 20.0, 70.0])  # per image
    pts = np.repeat(np.arange(4), 3)
    img = np.tile([0, 1, 2], 4)
    read = d.read_temperature(truth[pts], np.cos(np.radians(angles[img]))) + 1.0 * (img == 2)
    obs = _obs(pts, read, angle=angles[img], image=img)
    r = corrections.apply(obs, "drift,emissivity", directional=d)
    assert r.corrections == ("emissivity", "drift")
    assert np.allclose(r.mean, truth, atol=5e-3)  # the iterated medians stop within 2e-3 K
    assert not np.allclose(corrections.apply(obs, "drift").mean, truth, atol=0.05)


def test_fuse_asks_for_the_reflected_temperature_before_the_work(box, tmp_path):
    d, _, cloud, cameras = box
    with pytest.raises(InputError) as e:
        thermogis.fuse(cloud, cameras, corrections="emissivity")
    assert "--reflected-temperature" in e.value.one_line()
    with pytest.warns(UserWarning, match="emissivity correction only"):
        thermogis.fuse(cloud, cameras, reflected_temperature=-7.0)
    r = thermogis.fuse(cloud, cameras, corrections="emissivity", reflected_temperature=-7.0,
                       refractive_index=1.6)
    assert r.summary()["directional_emissivity"] == {"reflected_temperature": -7.0,
                                                     "refractive_index": 1.6}
    args = ["fuse", "--cloud", str(d / "cloud.laz"), "--cameras", str(d / "cameras.json"),
            "--quiet", "--out", str(tmp_path / "f.las")]
    for extra, line in (
            (["--correct", "emissivity"], "error: thermogis fuse: --correct emissivity needs "
             "--reflected-temperature (°C, the value the images were converted with) — see "
             "thermogis fuse --help"),
            (["--reflected-temperature", "-7"], "error: thermogis fuse: --reflected-temperature "
             "is for --correct emissivity: add emissivity to --correct or leave it out — see "
             "thermogis fuse --help")):
        res = CliRunner().invoke(main, [*args, *extra])
        assert res.exit_code == 2 and res.output.strip().splitlines() == [line], res.output
        assert not (tmp_path / "f.las").exists()
