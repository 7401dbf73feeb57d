"""Accuracy of a point classification against the truth (issue 14 item 6).

The confusion matrix counts points by (true class, predicted class); per class

* precision = TP / (TP + FP), of the points predicted as the class the share that are it;
* recall = TP / (TP + FN), of the points of the class the share found;
* IoU = TP / (TP + FP + FN) (Jaccard), F1 = 2 TP / (2 TP + FP + FN);

overall accuracy = Σ TP / points, mean IoU over the classes present in the truth. A class with
no point in the truth has recall and IoU ``None``; one never predicted has precision ``None``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ..classes import class_name
from ..classmetrics import confusion, scores
from ..errors import InputError


def classification_accuracy(predicted: np.ndarray, truth: np.ndarray,
                            classes: Sequence[int] | None = None,
                            mask: np.ndarray | None = None) -> dict[str, Any]:
    """Confusion matrix and per-class scores of ``predicted`` against ``truth`` (codes per point).

    Parameters
    ----------
    classes
        Codes to score, in table order (default: every code in either array). Points whose true
        or predicted code is not among them count in neither the matrix nor the accuracy;
        ``points`` says how many were scored.
    mask
        Points to score (default all), e.g. those a method labelled.

    Returns
    -------
    dict
        ``classes`` (codes), ``names``, ``confusion`` (rows: truth, columns: predicted, lists of
        ints), ``points``, ``accuracy``, ``mean_iou`` and ``per_class``: {name: code, support,
        predicted, precision, recall, iou, f1}.
    """
    p = np.asarray(predicted).astype(np.int64).ravel()
    t = np.asarray(truth).astype(np.int64).ravel()
    if p.shape != t.shape:
        raise InputError(f"the classification has {p.size} points but the truth {t.size}",
                         fix="give the truth of the same cloud, in the same point order")
    if mask is not None:
        m = np.asarray(mask, bool).ravel()
        if m.shape != p.shape:
            raise InputError("the mask does not match the points", fix="one flag per point")
        p, t = p[m], t[m]
    codes = (sorted(set(np.unique(p).tolist()) | set(np.unique(t).tolist()))
             if classes is None else [int(c) for c in classes])
    cm = confusion(t, p, codes)
    s = scores(cm, codes)
    per_class = {r["name"]: {"code": r["code"], "support": r["support"],
                             "predicted": r["predicted"], "precision": r["precision"],
                             "recall": r["recall"],
                             "iou": r["iou"] if r["support"] else None,
                             "f1": r["f1"] if r["support"] else None}
                 for r in s["classes"]}
    return {"classes": codes, "names": [class_name(c) for c in codes],
            "confusion": cm.tolist(), "points": s["pixels"], "accuracy": s["accuracy"],
            "mean_iou": s["miou"], "per_class": per_class}


def accuracy_table(acc: dict[str, Any]) -> list[str]:
    """Markdown rows of :func:`classification_accuracy`: one per class, then overall."""
    def f(v: float | None) -> str:
        return "—" if v is None else f"{v:.3f}"

    rows = ["| class | code | points (truth) | predicted | precision | recall | IoU | F1 |",
            "|---|---|---|---|---|---|---|---|"]
    for name, c in acc["per_class"].items():
        rows.append(f"| {name} | {c['code']} | {c['support']} | {c['predicted']} | "
                    f"{f(c['precision'])} | {f(c['recall'])} | {f(c['iou'])} | {f(c['f1'])} |")
    rows.append(f"| overall | | {acc['points']} | | | | mean {f(acc['mean_iou'])} | |")
    rows.append("")
    rows.append(f"Overall accuracy {f(acc['accuracy'])} over {acc['points']} points.")
    return rows


def confusion_table(acc: dict[str, Any]) -> list[str]:
    """Markdown rows of the confusion matrix (rows: truth, columns: predicted)."""
    names = acc["names"]
    rows = ["| truth \\ predicted | " + " | ".join(names) + " |",
            "|" + "---|" * (len(names) + 1)]
    for name, line in zip(names, acc["confusion"], strict=True):
        rows.append(f"| {name} | " + " | ".join(str(v) for v in line) + " |")
    return rows


def classification_section(acc: dict[str, Any]) -> list[str]:
    """The report's section on a classification scored against the truth."""
    return ["## Classification against the truth", "",
            "Per class: precision = share of the points predicted as the class that are it; "
            "recall = share of the class's points predicted as it; IoU = TP / (TP + FP + FN).",
            "", *accuracy_table(acc), "", "Confusion matrix (points):", "",
            *confusion_table(acc)]
