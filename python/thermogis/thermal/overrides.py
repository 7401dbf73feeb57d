"""Radiometric parameter overrides for a survey: defaults and per-image rows from CSV or JSON.

Camera-stored values are often wrong for buildings (emissivity 0.95 for plaster, 0.90 for
glass, …), so a survey may carry a table. Precedence, weakest first: the file's own value, the
table's defaults, the per-call values (API arguments / CLI options), the table's row for that
image. CSV: a header with ``image`` (file name or stem; ``*`` = default row) and any of the
parameter columns; FLIR Tools export names (``Obj_emissivity``, ``Obj_distance``, ``Air_temp``,
``Air_rel_hum``, ``App_refl_temp``) are accepted. JSON: ``{"default": {...}, "images":
{"name": {...}}}`` or a list of row objects.
"""

from __future__ import annotations

import csv
import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import FormatError, InputError, article

PARAMETERS = ("emissivity", "distance", "reflected_temperature", "air_temperature", "humidity")
ALIASES = {
    "obj_emissivity": "emissivity", "e": "emissivity", "eps": "emissivity",
    "obj_distance": "distance", "object_distance": "distance",
    "air_temp": "air_temperature", "atmospheric_temperature": "air_temperature",
    "air_rel_hum": "humidity", "relative_humidity": "humidity", "rh": "humidity",
    "app_refl_temp": "reflected_temperature", "reflected_apparent_temperature":
        "reflected_temperature", "reflected": "reflected_temperature",
    "file": "image", "name": "image", "path": "image",
}
RANGES = {"emissivity": (0.01, 1.0), "distance": (0.0, 10_000.0),
          "reflected_temperature": (-273.15, 2000.0), "air_temperature": (-90.0, 100.0),
          "humidity": (0.0, 100.0)}

Values = dict[str, float]


def check(values: dict[str, float | None], where: str | os.PathLike[str] | None = None) -> Values:
    """Validate parameter values (units: °C, m, % 0–100); drop the ``None`` ones."""
    out: Values = {}
    for k, v in values.items():
        if v is None:
            continue
        if k not in RANGES:
            raise InputError(f"unknown radiometric parameter {k!r}", path=where,
                             fix=f"use {', '.join(PARAMETERS)}")
        lo, hi = RANGES[k]
        if not (isinstance(v, (int, float)) and math.isfinite(v) and lo <= v <= hi):
            hint = " (humidity is in percent, 0–100)" if k == "humidity" else ""
            raise InputError(f"{k} = {v!r} is outside {lo:g}…{hi:g}{hint}", path=where,
                             fix=f"give {article(k)} within {lo:g}…{hi:g}")
        out[k] = float(v)
    return out


@dataclass
class Overrides:
    """Survey defaults and per-image values (keys: file name and stem, lower case)."""

    default: Values = field(default_factory=dict)
    images: dict[str, Values] = field(default_factory=dict)
    source: str | None = None

    def for_image(self, path: str | os.PathLike[str], call: dict[str, float | None] | None = None
                  ) -> Values:
        """The overrides that apply to one image (per-call ``call`` values included)."""
        p = Path(path)
        out = dict(self.default)
        out.update(check(call or {}))
        for key in (p.name.lower(), p.stem.lower()):
            if key in self.images:
                out.update(self.images[key])
                break
        return out


def _row(raw: dict[str, object], where: str) -> tuple[str | None, Values]:
    image = None
    vals: dict[str, float | None] = {}
    for k, v in raw.items():
        if k is None:
            continue
        key = ALIASES.get(k.strip().lower(), k.strip().lower())
        if key == "image":
            image = str(v).strip()
            continue
        if key not in RANGES:
            continue  # other columns (camera model, notes …) are kept out of the physics
        if v is None or (isinstance(v, str) and not v.strip()):
            continue
        try:
            vals[key] = float(v)  # type: ignore[arg-type]
        except (TypeError, ValueError):
            raise FormatError(f"{where}: {k} = {v!r} is not a number",
                              fix="write plain numbers (°C, m, %)") from None
    return image, check(vals, where)


def load_overrides(path: str | os.PathLike[str]) -> Overrides:
    """Read a CSV or JSON parameter table (see the module doc)."""
    path = Path(path)
    if not path.is_file():
        raise InputError("parameter table not found", path=path, fix="check the --params path")
    text = path.read_text(encoding="utf-8-sig")
    ov = Overrides(source=str(path))
    rows: list[dict[str, object]]
    if path.suffix.lower() == ".json":
        try:
            doc = json.loads(text)
        except json.JSONDecodeError as e:
            raise FormatError(f"not valid JSON ({e})", path=path, fix="fix the JSON syntax") \
                from None
        if isinstance(doc, dict):
            if "default" in doc:
                _, ov.default = _row(dict(doc["default"]), f"{path}: default")
            rows = [{"image": k, **v} for k, v in dict(doc.get("images", {})).items()]
        elif isinstance(doc, list):
            rows = [dict(r) for r in doc]
        else:
            raise FormatError("expected an object or a list", path=path,
                              fix='write {"default": {...}, "images": {...}}')
    else:
        try:
            dialect = csv.Sniffer().sniff(text.splitlines()[0] if text else ",",
                                          delimiters=",;\t")
        except csv.Error:
            dialect = csv.excel
        rows = list(csv.DictReader(text.splitlines(), dialect=dialect))
    for i, r in enumerate(rows):
        image, vals = _row(r, f"{path.name} row {i + 1}")
        if image in (None, "", "*", "default"):
            ov.default.update(vals)
        else:
            name = Path(image).name.lower()
            ov.images[name] = vals
            ov.images.setdefault(Path(name).stem, vals)
    return ov
