"""Per-class scores of a classification from a confusion matrix (Hou 2021, Chapter 5's measures):
the one implementation for pixels (:mod:`thermogis.segment`) and points
(:mod:`thermogis.evaluate.classification`).

For class c with true positives TP, false positives FP, false negatives FN and true negatives
TN over all N scored pixels or points: precision TP/(TP+FP), recall TP/(TP+FN), IoU TP/(TP+FP+FN),
F1 2TP/(2TP+FP+FN), accuracy (TP+TN)/N (one class against the rest). Overall: pixel accuracy
(the diagonal over N) and mIoU, the mean IoU of the classes present in the truth. A ratio with
a zero denominator is None (undefined), never 0.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from .classes import class_name


def confusion(truth: np.ndarray, pred: np.ndarray, classes: Sequence[int]) -> np.ndarray:
    """Confusion matrix (K, K) int64, rows = truth, columns = prediction, over ``classes``;
    pixels or points whose truth or prediction is not one of ``classes`` are not scored."""
    lut = np.full(256, -1, np.int64)
    lut[np.asarray(classes, np.int64)] = np.arange(len(classes))
    t = np.asarray(truth).astype(np.int64).ravel()
    p = np.asarray(pred).astype(np.int64).ravel()
    inside = (t >= 0) & (t <= 255) & (p >= 0) & (p <= 255)
    t = np.where(inside, lut[np.clip(t, 0, 255)], -1)
    p = np.where(inside, lut[np.clip(p, 0, 255)], -1)
    k = len(classes)
    ok = (t >= 0) & (p >= 0)
    return np.bincount(t[ok] * k + p[ok], minlength=k * k).reshape(k, k).astype(np.int64)


def _ratio(a: float, b: float) -> float | None:
    return None if b == 0 else float(a) / float(b)


def scores(cm: np.ndarray, classes: Sequence[int],
           name: Callable[[int], str] = class_name) -> dict[str, Any]:
    """Per-class and overall metrics of a confusion matrix (see the module's formulas);
    ``name`` gives each class's display name."""
    cm = np.asarray(cm, np.int64)
    n = int(cm.sum())
    tp = np.diag(cm)
    fp = cm.sum(axis=0) - tp
    fn = cm.sum(axis=1) - tp
    rows = []
    for i, c in enumerate(classes):
        tn = n - tp[i] - fp[i] - fn[i]
        rows.append({"code": int(c), "name": name(int(c)), "support": int(tp[i] + fn[i]),
                     "predicted": int(tp[i] + fp[i]),
                     "precision": _ratio(tp[i], tp[i] + fp[i]),
                     "recall": _ratio(tp[i], tp[i] + fn[i]),
                     "iou": _ratio(tp[i], tp[i] + fp[i] + fn[i]),
                     "f1": _ratio(2 * tp[i], 2 * tp[i] + fp[i] + fn[i]),
                     "accuracy": _ratio(tp[i] + tn, n)})
    present = [r["iou"] for r in rows if r["support"] > 0]
    return {"pixels": n, "accuracy": _ratio(int(tp.sum()), n),
            "miou": float(np.mean(present)) if present else None, "classes": rows}

