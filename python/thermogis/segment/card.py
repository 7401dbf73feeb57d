"""The model card: ``model.json`` beside ``model.onnx`` (what a model takes and gives, how it was
trained, how well it did on held-out surveys) and its readable twin ``MODEL.md``."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from ..classes import NO_SURFACE, class_name
from ..errors import FormatError
from .inputs import CHANNELS, DEFAULT_THERMAL_NORM, THERMAL_NORMS

FORMAT = "thermogis.segmentation-model"
VERSION = 1
CARD = "model.json"
ONNX = "model.onnx"
README = "MODEL.md"
CHECKPOINT = "model.pt"


def label_name(code: int) -> str:
    """Display name of a model class (``no surface`` for the sky label)."""
    return "no surface" if code == NO_SURFACE else class_name(code)


def read_card_json(path: Path, card_format: str, version: int, fix: str) -> dict[str, Any]:
    """A ``model.json`` of ``card_format`` and ``version`` as a dict; FormatError (with
    ``fix``) for an unreadable file, another format (named) or another version."""
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise FormatError(f"not a readable model card ({e.__class__.__name__})", path=path,
                          fix=fix) from None
    if not isinstance(doc, dict) or doc.get("format") != card_format:
        what = doc.get("format") if isinstance(doc, dict) else None
        raise FormatError(f"not a {card_format} card" + (f" (a {what} one)" if what else ""),
                          path=path, fix=fix)
    if doc.get("version") != version:
        raise FormatError(f"model card version {doc.get('version')!r}, this thermogis reads "
                          f"{version}", path=path, fix="retrain with this thermogis")
    return doc


def read_card(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Read and check a ``model.json`` (FormatError when it is not a thermogis model card);
    a card without ``thermal_norm`` (trained before the key) reads as ``absolute``."""
    path = Path(path)
    fix = "give a model folder written by `thermogis segment train`"
    doc = read_card_json(path, FORMAT, VERSION, fix)
    try:
        classes = tuple(int(c) for c in doc["classes"])
        size = tuple(int(v) for v in doc["input_size"])
        channels = str(doc["channels"])
        thermal_norm = str(doc.get("thermal_norm", DEFAULT_THERMAL_NORM))
    except (KeyError, TypeError, ValueError) as e:
        raise FormatError(f"model card lacks or garbles {e}", path=path, fix=fix) from None
    if channels not in CHANNELS or len(size) != 2 or min(size) < 32 or len(classes) < 2:
        raise FormatError("model card has unknown channels, input size or classes", path=path,
                          fix=fix)
    if thermal_norm not in THERMAL_NORMS:
        raise FormatError(f"model card has an unknown thermal_norm {thermal_norm!r}", path=path,
                          fix=f"use {' or '.join(THERMAL_NORMS)} (or retrain the model)")
    doc["classes"], doc["input_size"], doc["channels"] = list(classes), list(size), channels
    doc["thermal_norm"] = thermal_norm
    return doc


def write_card(folder: Path, doc: dict[str, Any], markdown: str | None = None) -> None:
    """Write ``model.json`` and ``MODEL.md`` (``markdown``, default this card's
    :func:`card_markdown`) into ``folder`` (through the guarded writer)."""
    from ..atomic import atomic_path

    with atomic_path(folder / CARD) as tmp:
        tmp.write_text(json.dumps(doc, indent=1) + "\n", encoding="utf-8")
    with atomic_path(folder / README) as tmp:
        tmp.write_text(card_markdown(doc) if markdown is None else markdown, encoding="utf-8")


def _pct(v: float | None) -> str:
    return "—" if v is None else f"{100 * v:.1f}"


def card_markdown(doc: dict[str, Any]) -> str:
    """The model card as Markdown."""
    tr = doc.get("training", {})
    lines = [f"# Segmentation model `{doc.get('name', '')}`", "",
             f"- architecture: {doc['arch']} with a {doc['encoder']} encoder "
             f"(depth {doc.get('encoder_depth')}), trained from scratch (no pretrained weights)",
             f"- input: {doc['channels']} ({CHANNELS[doc['channels']]} channels), "
             f"{doc['input_size'][0]} × {doc['input_size'][1]} pixels (images are resized to it)",
             f"- normalisation: {json.dumps(doc['normalisation'])}",
             "- output: softmax probabilities of the classes "
             + ", ".join(f"{c} {label_name(c)}" for c in doc["classes"]),
             f"- weights in the ONNX graph: {doc.get('parameters', '?')}, ONNX file "
             f"{doc.get('onnx_bytes', '?')} bytes", "", "## Training data", "",
             f"{tr.get('data', '')}", "",
             f"- surveys: {len(tr.get('surveys', []))} ({tr.get('frames', '?')} frames), "
             f"steps {tr.get('steps')}, batch {tr.get('batch')}, crops {tr.get('crop')} px, "
             f"seed {tr.get('seed')}, {tr.get('time_s', 0):.0f} s on {tr.get('device', 'cpu')}",
             f"- loss: {tr.get('loss_start', float('nan')):.3f} → "
             f"{tr.get('loss_end', float('nan')):.3f} (class-weighted cross entropy)", ""]
    m = doc.get("metrics")
    if m:
        lines += ["## Held-out metrics", "",
                  f"{m.get('data', '')}: {m.get('frames')} frames, "
                  f"pixel accuracy {_pct(m.get('accuracy'))} %, mIoU {_pct(m.get('miou'))} %", "",
                  "| class | precision % | recall % | IoU % | F1 % | pixels |",
                  "| --- | ---: | ---: | ---: | ---: | ---: |"]
        for c in m["classes"]:
            lines.append(f"| {c['name']} | {_pct(c['precision'])} | {_pct(c['recall'])} | "
                         f"{_pct(c['iou'])} | {_pct(c['f1'])} | {c['support']} |")
        lines.append("")
    if doc.get("comparison"):
        lines += ["## RGB vs RGB + thermal", "", doc["comparison"], ""]
    lines += ["## Limits", ""] + [f"- {x}" for x in doc.get("limits", [])] + [""]
    return "\n".join(lines)
