"""Score segmentation models on simulated surveys: the seed's per-class metrics and its
RGB-vs-RGB+T comparison (Table 5's shape: one row per model, the IoU of every class, mIoU and
pixel accuracy)."""

from __future__ import annotations

import csv
import io
import json
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..classmetrics import confusion, scores
from ..progress import ProgressCallback, report
from .card import label_name

OUTPUTS = ("metrics.json", "metrics.md", "table5.csv", "table5.md")
"""The files ``evaluate`` writes into its output folder."""


def evaluate_frames(model: Any, frames: Any, progress: ProgressCallback | None = None
                    ) -> dict[str, Any]:
    """Per-class metrics of ``model`` (a SegmentationModel) on labelled ``frames``."""
    k = len(model.classes)
    cm = np.zeros((k, k), np.int64)
    for i in range(len(frames)):
        report(progress, i / len(frames), f"frame {i + 1}/{len(frames)}")
        th = frames.thermal[i] if model.channels == "rgbt" else None
        pred = model.classify(frames.rgb[i], th)
        cm += confusion(frames.labels[i], pred, model.classes)
    out = scores(cm, model.classes, name=label_name)
    out["frames"] = len(frames)
    out["confusion"] = cm.tolist()
    return out


def _pct(v: float | None) -> str:
    return "—" if v is None else f"{100 * v:.1f}"


def table5(rows: list[dict[str, Any]], classes: Sequence[int]) -> tuple[str, str]:
    """The comparison table as CSV and Markdown: per model, IoU % of each class, mIoU, accuracy."""
    head = ["model", "arch", "channels"] + [label_name(c) for c in classes] + ["mIoU",
                                                                              "accuracy"]
    body = []
    for r in rows:
        iou = {c["code"]: c["iou"] for c in r["metrics"]["classes"] if c["support"] > 0}
        body.append([r["name"], r["arch"], r["channels"]] + [_pct(iou.get(c)) for c in classes]
                    + [_pct(r["metrics"]["miou"]), _pct(r["metrics"]["accuracy"])])
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerows([head] + body)
    md = ["| " + " | ".join(head) + " |", "|" + " --- |" * 3 + " ---: |" * (len(head) - 3)]
    md += ["| " + " | ".join(b) + " |" for b in body]
    return buf.getvalue(), "\n".join(md) + "\n"


def evaluate(models: Sequence[str | os.PathLike[str] | None],
             surveys: Sequence[str | os.PathLike[str]], out: str | os.PathLike[str],
             progress: ProgressCallback | None = None) -> dict[str, Any]:
    """Score every model on the labelled frames of ``surveys``; write ``metrics.json``,
    ``metrics.md`` (per-class tables), ``table5.csv`` and ``table5.md`` into ``out`` (new, or
    holding none of them). Returns the metrics document."""
    from ..atomic import output_run

    with output_run():
        return _evaluate(models, surveys, out, progress)


def _evaluate(models: Sequence[str | os.PathLike[str] | None],
              surveys: Sequence[str | os.PathLike[str]], out: str | os.PathLike[str],
              progress: ProgressCallback | None) -> dict[str, Any]:
    from ..atomic import atomic_path, check_folder, ensure_folder
    from ..errors import InputError
    from .data import load_frames
    from .model import SegmentationModel

    if not models:
        raise InputError("no model given", fix="give --model MODEL_DIR (repeatable)")
    if not surveys:
        raise InputError("no survey given", fix="give --surveys DIR…")
    inputs = [Path(m) for m in models if m is not None] + [Path(s) for s in surveys]
    out = check_folder(out, inputs, names=OUTPUTS)
    loaded = [SegmentationModel.load(m) for m in models]
    report(progress, 0.02, "reading the surveys")
    frames = load_frames(surveys)
    rows = []
    for j, m in enumerate(loaded):
        from ..progress import scaled

        met = evaluate_frames(m, frames, scaled(progress, 0.05 + 0.9 * j / len(loaded),
                                                0.05 + 0.9 * (j + 1) / len(loaded)))
        rows.append({"name": m.card.get("name", m.path.name), "path": str(m.path),
                     "arch": m.card.get("arch"), "channels": m.channels, "metrics": met})
    classes = sorted({c for m in loaded for c in m.classes})
    doc = {"surveys": [str(s) for s in surveys], "frames": len(frames), "models": rows,
           "definitions": "precision TP/(TP+FP), recall TP/(TP+FN), IoU TP/(TP+FP+FN), "
                          "F1 2TP/(2TP+FP+FN), accuracy (TP+TN)/N per class; mIoU over the "
                          "classes present in the truth"}
    csv_text, md_table = table5(rows, classes)
    ensure_folder(out)
    with atomic_path(out / "metrics.json") as tmp:
        tmp.write_text(json.dumps(doc, indent=1) + "\n", encoding="utf-8")
    with atomic_path(out / "table5.csv") as tmp:
        tmp.write_text(csv_text, encoding="utf-8")
    with atomic_path(out / "table5.md") as tmp:
        tmp.write_text("# RGB vs RGB + thermal: IoU % per class (Table 5's shape)\n\n"
                       + md_table, encoding="utf-8")
    with atomic_path(out / "metrics.md") as tmp:
        tmp.write_text(_metrics_md(doc), encoding="utf-8")
    report(progress, 1.0, "evaluated")
    return doc


def _metrics_md(doc: dict[str, Any]) -> str:
    lines = ["# Segmentation metrics", "", f"{doc['frames']} frames of "
             + ", ".join(Path(s).name for s in doc["surveys"]), "", doc["definitions"], ""]
    for r in doc["models"]:
        m = r["metrics"]
        lines += [f"## {r['name']} ({r['arch']}, {r['channels']})", "",
                  f"pixel accuracy {_pct(m['accuracy'])} %, mIoU {_pct(m['miou'])} %", "",
                  "| class | precision % | recall % | IoU % | F1 % | accuracy % | pixels |",
                  "| --- | ---: | ---: | ---: | ---: | ---: | ---: |"]
        lines += [f"| {c['name']} | {_pct(c['precision'])} | {_pct(c['recall'])} | "
                  f"{_pct(c['iou'])} | {_pct(c['f1'])} | {_pct(c['accuracy'])} | "
                  f"{c['support']} |" for c in m["classes"]]
        lines.append("")
    return "\n".join(lines)
