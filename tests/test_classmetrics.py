"""Segmentation metrics on known masks: exact confusion counts and ratios."""

from __future__ import annotations

import numpy as np
import pytest

from thermogis.classes import FACADE, GROUND, NO_SURFACE, ROOF
from thermogis.classmetrics import confusion, scores


def test_confusion_and_scores_of_known_masks():
    truth = np.array([[ROOF, ROOF, ROOF, FACADE],
                      [ROOF, FACADE, FACADE, GROUND],
                      [GROUND, GROUND, GROUND, GROUND]], np.uint8)
    pred = np.array([[ROOF, ROOF, FACADE, FACADE],
                     [ROOF, FACADE, ROOF, GROUND],
                     [GROUND, GROUND, ROOF, NO_SURFACE]], np.uint8)
    classes = (NO_SURFACE, GROUND, ROOF, FACADE)
    cm = confusion(truth, pred, classes)
    assert cm.tolist() == [[0, 0, 0, 0],
                           [1, 3, 1, 0],
                           [0, 0, 3, 1],
                           [0, 0, 1, 2]]
    s = scores(cm, classes)
    by = {c["code"]: c for c in s["classes"]}
    assert s["pixels"] == 12 and s["accuracy"] == pytest.approx(8 / 12)
    r = by[ROOF]  # TP 3, FP 2, FN 1, TN 6
    assert (r["precision"], r["recall"], r["iou"], r["f1"], r["accuracy"]) == pytest.approx(
        (3 / 5, 3 / 4, 3 / 6, 6 / 9, 9 / 12))
    g = by[GROUND]  # TP 3, FP 0, FN 2, TN 7
    assert (g["precision"], g["recall"], g["iou"], g["f1"]) == pytest.approx(
        (1.0, 3 / 5, 3 / 5, 6 / 8))
    f = by[FACADE]  # TP 2, FP 1, FN 1
    assert f["iou"] == pytest.approx(2 / 4)
    n = by[NO_SURFACE]  # never true, predicted once: precision 0, recall undefined
    assert n["support"] == 0 and n["precision"] == 0.0 and n["recall"] is None
    assert s["miou"] == pytest.approx(np.mean([3 / 6, 3 / 5, 2 / 4]))  # classes present only


def test_truth_outside_the_classes_is_not_scored():
    truth = np.array([ROOF, 9, 9, ROOF], np.uint8)  # 9 (water) is not a model class
    pred = np.array([ROOF, ROOF, GROUND, GROUND], np.uint8)
    cm = confusion(truth, pred, (GROUND, ROOF))
    assert cm.tolist() == [[0, 0], [1, 1]]
    assert scores(cm, (GROUND, ROOF))["accuracy"] == 0.5


def test_perfect_prediction_scores_one():
    truth = np.array([[ROOF, FACADE], [GROUND, GROUND]], np.uint8)
    s = scores(confusion(truth, truth, (GROUND, ROOF, FACADE)), (GROUND, ROOF, FACADE))
    assert s["miou"] == 1.0 and s["accuracy"] == 1.0
    assert all(c["f1"] == 1.0 and c["accuracy"] == 1.0 for c in s["classes"])
