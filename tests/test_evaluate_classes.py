"""Issue 14 items 5 and 6: per-component and envelope-only statistics from the cloud's classes
(`thermogis evaluate` on a cloud with known classes and thermal fields, JSON, Markdown and CSV),
and the accuracy of a classification against the truth on known arrays."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest
from click.testing import CliRunner

from thermogis.classes import GLAZING, GROUND, ROOF, ROOF_EQUIPMENT, VEHICLE
from thermogis.errors import InputError
from thermogis.evaluate.classification import accuracy_table, classification_accuracy

FACADE = 65
# per class: points, SD (K), error of the fused mean (K); every point seen 3 times except
# the first facade point (once: no SD, still an error) and the first ground point (never)
PARTS = {ROOF: (4, 0.1, 0.1), FACADE: (4, 0.2, -0.2), GLAZING: (2, 0.3, 0.4),
         ROOF_EQUIPMENT: (2, 1.0, 3.0), VEHICLE: (2, 2.0, 5.0), GROUND: (4, 0.05, 0.0)}


def _cloud(tmp_path, *, asprs: bool = False, unclassified: bool = False, wrong: int = 0):
    """fused.laz with the PARTS and a truth npz (temperature, component, building); ``wrong``
    glazing points classified as facade in the cloud (not in the truth)."""
    import pyproj

    import thermogis
    from thermogis.cloud import Cloud
    from thermogis.fusion import FusionResult

    codes = np.concatenate([np.full(n, c, np.uint8) for c, (n, _, _) in PARTS.items()])
    sd = np.concatenate([np.full(n, s) for n, s, _ in PARTS.values()]).astype(np.float32)
    err = np.concatenate([np.full(n, e) for n, _, e in PARTS.values()])
    n = len(codes)
    count = np.full(n, 3, np.uint16)
    facade0, ground0 = int(np.flatnonzero(codes == FACADE)[0]), int(np.flatnonzero(codes == GROUND)[0])
    count[facade0], count[ground0] = 1, 0
    sd[facade0] = 0.0
    truth_t = 10.0 + np.arange(n) * 0.5
    mean = (truth_t + err).astype(np.float32)
    sd[ground0] = mean[ground0] = np.nan
    predicted = codes.copy()
    predicted[np.flatnonzero(codes == GLAZING)[:wrong]] = FACADE
    xyz = np.column_stack([np.arange(n) * 1.0, np.zeros(n), np.zeros(n)]) + [456000, 5428000, 0]
    dims = {}
    cls = predicted
    if asprs:  # building parts 6, vehicles 1, the fine code in `component`
        cls = np.where(np.isin(predicted, (ROOF, FACADE, GLAZING, ROOF_EQUIPMENT)), 6,
                       np.where(predicted == VEHICLE, 1, predicted)).astype(np.uint8)
        dims["component"] = predicted
    if unclassified:
        cls = np.ones(n, np.uint8)
    cloud = Cloud(xyz=xyz, crs=pyproj.CRS.from_epsg(25832), classification=cls, dims=dims)
    res = FusionResult(mean=mean, sd=sd, count=count, min=mean, max=mean,
                       angle=np.full(n, 20, np.float32), range=np.full(n, 50, np.float32),
                       sav=float("nan"), emd=float("nan"), method="zbuffer", max_distance=0.3)
    thermogis.write_cloud(tmp_path / "fused.laz", cloud, res)
    building = np.where(np.isin(codes, (GROUND, VEHICLE)), -1, 0)
    np.savez(tmp_path / "truth.npz", temperature=truth_t, component=codes, building=building)
    return codes, count


def _evaluate(tmp_path):
    from thermogis.cli import main

    r = CliRunner().invoke(main, ["evaluate", str(tmp_path / "fused.laz"), "--truth",
                                  str(tmp_path / "truth.npz"), "--out", str(tmp_path / "ev"),
                                  "--quiet"])
    assert r.exit_code == 0, r.output
    doc = json.loads((tmp_path / "ev" / "report.json").read_text())
    with open(tmp_path / "ev" / "groups.csv", newline="") as fh:
        rows = {row["subgroup"]: row for row in csv.DictReader(fh)}
    return doc, rows, (tmp_path / "ev" / "report.md").read_text()


def _expected(codes, count, members):
    sel = np.isin(codes, members)
    multi = sel & (count >= 2)
    sd = np.concatenate([np.full(n, s) for n, s, _ in PARTS.values()])
    err = np.concatenate([np.full(n, e) for n, _, e in PARTS.values()])
    seen = sel & (count >= 1)
    return {"points": int(sel.sum()), "multi": int(multi.sum()),
            "sav": float(sd[multi].mean()), "rmse": float(np.sqrt((err[seen] ** 2).mean())),
            "bias": float(err[seen].mean())}


@pytest.mark.parametrize("asprs", [False, True], ids=["design-codes", "asprs-with-component"])
def test_envelope_and_every_component_get_their_own_sav_emd_and_errors(tmp_path, asprs):
    codes, count = _cloud(tmp_path, asprs=asprs)
    doc, rows, md = _evaluate(tmp_path)
    g = doc["groups"]
    env = _expected(codes, count, (ROOF, FACADE, GLAZING))
    # envelope = roof + facade + glazing: 10 points, 9 seen twice; SAV (4·0.1 + 3·0.2 + 2·0.3)/9;
    # RMSE over the 10 seen points; equipment, vehicles and ground left out
    assert env == pytest.approx({"points": 10, "multi": 9, "sav": 1.6 / 9,
                                 "rmse": np.sqrt((4 * 0.01 + 4 * 0.04 + 2 * 0.16) / 10),
                                 "bias": (0.4 - 0.8 + 0.8) / 10})
    e = g["building envelope"]
    assert (e["points"], e["multi"]) == (env["points"], env["multi"])
    assert e["sav"] == pytest.approx(env["sav"], rel=1e-6)
    assert e["truth"]["rmse"] == pytest.approx(env["rmse"], abs=1e-5)
    assert e["truth"]["bias"] == pytest.approx(env["bias"], abs=1e-5)
    assert e["emd"] is not None and e["emd"] < g["all buildings with surroundings"]["emd"]
    # all buildings (from the truth's building id) keep the roof equipment: a larger SAV
    b = _expected(codes, count, (ROOF, FACADE, GLAZING, ROOF_EQUIPMENT))
    assert g["all buildings"]["sav"] == pytest.approx(b["sav"], rel=1e-6) and b["sav"] > env["sav"]
    for code, name in ((ROOF, "roof"), (FACADE, "facade"), (GLAZING, "glazing"),
                       (ROOF_EQUIPMENT, "roof equipment"), (VEHICLE, "vehicle")):
        want = _expected(codes, count, (code,))
        assert g[name]["points"] == want["points"], name
        assert g[name]["sav"] == pytest.approx(want["sav"], rel=1e-6), name
        assert g[name]["truth"]["rmse"] == pytest.approx(want["rmse"], abs=1e-5), name
        # the CSV holds the same figures at full precision, the report's table rounded
        assert float(rows[name]["sav_k"]) == pytest.approx(g[name]["sav"], rel=1e-12)
        assert float(rows[name]["rmse_k"]) == pytest.approx(want["rmse"], abs=1e-5)
        assert int(rows[name]["points"]) == want["points"]
    assert g["vehicle"]["truth"]["rmse"] == pytest.approx(5.0, abs=1e-5)
    assert float(rows["building envelope"]["sav_k"]) == pytest.approx(env["sav"], rel=1e-6)
    assert f"| building envelope | 10 | 10 | 1.000 | 9 | {env['sav']:.3f} |" in md
    # the cloud's classes are the truth's: accuracy 1
    assert doc["classification"]["accuracy"] == 1.0
    assert "## Classification against the truth" in md


def test_an_unclassified_cloud_has_no_component_or_envelope_rows(tmp_path):
    _cloud(tmp_path, unclassified=True)
    doc, rows, md = _evaluate(tmp_path)
    assert set(doc["groups"]) == {"all buildings with surroundings", "all buildings", "building 0"}
    assert set(rows) == set(doc["groups"])
    assert "classification" not in doc and "Classification against" not in md
    assert int(rows["all buildings"]["points"]) == 12  # by the truth's building id


def test_evaluate_scores_the_clouds_classification_against_the_truth(tmp_path):
    codes, count = _cloud(tmp_path, wrong=1)  # one glazing point classified facade
    doc, _, md = _evaluate(tmp_path)
    acc = doc["classification"]
    assert acc["points"] == len(codes) and acc["accuracy"] == pytest.approx(17 / 18)
    assert acc["per_class"]["glazing"]["recall"] == 0.5
    assert acc["per_class"]["facade"]["precision"] == pytest.approx(4 / 5)
    # the groups follow the cloud's (predicted) classes: the facade group has 5 points
    assert doc["groups"]["facade"]["points"] == 5 and doc["groups"]["glazing"]["points"] == 1
    assert "| glazing | 67 | 2 | 1 | 1.000 | 0.500 | 0.500 | 0.667 |" in md


def test_accuracy_on_known_arrays():
    truth = np.array([64, 64, 64, 65, 65, 67, 67, 2])
    pred = np.array([64, 64, 65, 65, 65, 65, 67, 2])
    a = classification_accuracy(pred, truth)
    assert a["classes"] == [2, 64, 65, 67]
    assert a["confusion"] == [[1, 0, 0, 0], [0, 2, 1, 0], [0, 0, 2, 0], [0, 0, 1, 1]]
    assert a["points"] == 8 and a["accuracy"] == 0.75
    roof, facade, glazing = (a["per_class"][k] for k in ("roof", "facade", "glazing"))
    assert (roof["precision"], roof["recall"], roof["iou"], roof["f1"]) == pytest.approx(
        (1.0, 2 / 3, 2 / 3, 0.8))
    assert (facade["precision"], facade["recall"], facade["iou"], facade["f1"]) == pytest.approx(
        (0.5, 1.0, 0.5, 2 / 3))
    assert (glazing["precision"], glazing["recall"], glazing["iou"]) == (1.0, 0.5, 0.5)
    assert (roof["support"], facade["predicted"]) == (3, 4)
    assert a["mean_iou"] == pytest.approx((1 + 2 / 3 + 0.5 + 0.5) / 4)
    # a class asked for but absent from both: no precision, recall or IoU, not in the mean
    b = classification_accuracy(pred, truth, classes=(2, 64, 65, 67, 69))
    v = b["per_class"]["vehicle"]
    assert (v["support"], v["predicted"], v["precision"], v["recall"], v["iou"]) == (
        0, 0, None, None, None)
    assert b["mean_iou"] == a["mean_iou"] and b["confusion"][4] == [0] * 5
    # classes outside the list are not scored; a mask selects points
    c = classification_accuracy(pred, truth, classes=(64, 65))
    assert c["points"] == 5 and c["accuracy"] == pytest.approx(4 / 5)
    d = classification_accuracy(pred, truth, mask=truth != 67)
    assert d["points"] == 6 and d["accuracy"] == pytest.approx(5 / 6)
    # predicted never but present in the truth: precision None, recall 0
    e = classification_accuracy(np.full(4, 65), np.array([65, 65, 67, 67]))
    assert e["per_class"]["glazing"]["precision"] is None
    assert e["per_class"]["glazing"]["recall"] == 0.0 and e["accuracy"] == 0.5
    rows = accuracy_table(a)
    assert "| roof | 64 | 3 | 2 | 1.000 | 0.667 | 0.667 | 0.800 |" in rows
    assert rows[-1] == "Overall accuracy 0.750 over 8 points."
    with pytest.raises(InputError, match="8 points but the truth 7"):
        classification_accuracy(pred, truth[:7])
