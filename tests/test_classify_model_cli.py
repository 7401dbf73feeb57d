"""``thermogis classify --method model`` with the shipped segmentation model on a small simulated
survey: the CLI segments its RGB views (RGB + registered thermal), votes the labels onto the
points with the fusion's visibility and writes them; unseen points keep the geometric class."""

from __future__ import annotations

import json

import laspy
import numpy as np
from click.testing import CliRunner

from thermogis.cli import main
from thermogis.evaluate.classification import classification_accuracy
from thermogis.simulate.survey import load_truth


def _summary(las: laspy.LasData) -> dict:
    """The run summary (Text Area Description VLR) of a written cloud."""
    vlr = next(v for v in las.header.vlrs if v.user_id == "LASF_Spec" and v.record_id == 3)
    return json.loads(vlr.record_data.rstrip(b"\0"))


def test_classify_with_the_shipped_model_votes_labels_onto_the_points(tiny_survey, tmp_path):
    out = tmp_path / "classified.laz"
    r = CliRunner().invoke(main, ["classify", str(tiny_survey / "cloud.laz"), "--method", "model",
                                  "--cameras", str(tiny_survey / "cameras.json"), "--out",
                                  str(out), "--quiet"])
    assert r.exit_code == 0, r.output
    las = laspy.read(out)
    truth = load_truth(tiny_survey)
    component = np.asarray(las["component"])
    acc = classification_accuracy(component, truth["component"])
    geo = CliRunner().invoke(main, ["classify", str(tiny_survey / "cloud.laz"), "--out",
                                    str(tmp_path / "geometric.laz"), "--quiet"])
    assert geo.exit_code == 0, geo.output
    geometric = np.asarray(laspy.read(tmp_path / "geometric.laz")["component"])
    geo_acc = classification_accuracy(geometric, truth["component"])["accuracy"]
    # measured on this sparse survey (2 m spacing, 18 frames of 128 × 96) with the shipped
    # model (2026-12-24): the model's route 0.767 against 0.620 for geometry alone, 25 % of the
    # points changed by the votes
    assert acc["accuracy"] > 0.70 and geo_acc < acc["accuracy"] - 0.08
    assert 0.15 < (component != geometric).mean() < 0.45
    model = _summary(las)["classification"]["model"]
    assert model["channels"] == "rgbt" and model["images"] == 18
    assert model["seen"] > 0.5 * len(component)
    assert np.all(np.asarray(las["class_confidence"]) > 0)
