"""Batch conversion: radiometric images → float32 °C TIFFs with a JSON sidecar each.

A sequence of several frames (FLIR SEQ) becomes one TIFF and one sidecar per frame,
``<stem>_f0000.tiff`` / ``<stem>_f0000.json``, … (frame numbers from 0, at least four digits),
so that cameras.json can name each frame's file; the sidecar's ``frame`` and its ``meta``
(``frame``, ``frames``, the frame's own time stamp) say where it came from.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..atomic import atomic_path, check_folder, ensure_folder, output_run
from ..errors import InputError, OutputError
from ..progress import ProgressCallback, report
from .overrides import Overrides, load_overrides

SIDECAR_FORMAT = "thermogis.thermal"
SIDECAR_VERSION = 1


def jsonable(v: Any) -> Any:
    """``v`` with numpy values, tuples and paths turned into JSON values (NaN/inf → None)."""
    if isinstance(v, dict):
        return {str(k): jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [jsonable(x) for x in v]
    if isinstance(v, np.ndarray):
        return jsonable(v.tolist())
    if isinstance(v, (np.integer,)):
        return int(v)
    if isinstance(v, (float, np.floating)):
        f = float(v)
        return f if math.isfinite(f) else None
    if isinstance(v, (bytes, bytearray)):
        return v.hex()
    if isinstance(v, Path):
        return str(v)
    return v


def sidecar(image: Any) -> dict[str, Any]:
    """The JSON sidecar of a converted image: parameters used, notes and all metadata."""
    c = image.celsius
    finite = c[np.isfinite(c)]
    stats = ({"min": float(finite.min()), "mean": float(finite.mean()),
              "max": float(finite.max())} if finite.size else {})
    return jsonable({
        "format": SIDECAR_FORMAT, "version": SIDECAR_VERSION,
        "source": str(image.path) if image.path else None,
        "source_format": image.format, "unit": "degC", "nodata": "NaN",
        "width": c.shape[1], "height": c.shape[0], "statistics": stats,
        "params": image.params, "notes": image.notes, "meta": image.meta,
    })


def write_celsius_tiff(path: Path, celsius: np.ndarray, description: str = "") -> None:
    """Write a single-band float32 °C TIFF (deflate) atomically."""
    import tifffile

    with atomic_path(path) as tmp:
        tifffile.imwrite(tmp, np.ascontiguousarray(celsius, dtype=np.float32),
                         compression="zlib", description=description or None,
                         metadata=None)


def convert(inputs: Sequence[str | os.PathLike[str]], out_dir: str | os.PathLike[str], *,
            emissivity: float | None = None, distance: float | None = None,
            reflected_temperature: float | None = None, air_temperature: float | None = None,
            humidity: float | None = None, params: str | os.PathLike[str] | Overrides | None = None,
            model: str = "flir", tiff_scale: float | None = None,
            tiff_offset: float | None = None,
            progress: ProgressCallback | None = None,
            failed: list[InputError] | None = None) -> list[Path]:
    """Convert each input to ``out_dir/<stem>.tiff`` (float32 °C) and ``<stem>.json``.

    Every frame of a multi-frame sequence is converted, to ``<stem>_f0000.tiff`` … (see the
    module doc). ``params`` is a CSV/JSON table of per-survey and per-image values (see
    :mod:`thermogis.thermal.overrides`). Returns the TIFF paths written. ``out_dir`` may be an
    existing folder that holds none of these files; a failed or cancelled run removes the files
    it wrote and nothing else. With ``failed`` (a list), an input that cannot be read is skipped
    and its error appended there, and the others are converted (the CLI's batch behaviour);
    without it the first such error is raised.
    """
    with output_run():
        return _convert(inputs, Path(out_dir), params, call={
            "emissivity": emissivity, "distance": distance,
            "reflected_temperature": reflected_temperature, "air_temperature": air_temperature,
            "humidity": humidity}, model=model, tiff_scale=tiff_scale, tiff_offset=tiff_offset,
            progress=progress, failed=failed)


def _convert(inputs: Sequence[str | os.PathLike[str]], out: Path,
             params: str | os.PathLike[str] | Overrides | None, *, call: dict[str, Any],
             model: str, tiff_scale: float | None, tiff_offset: float | None,
             progress: ProgressCallback | None,
             failed: list[InputError] | None = None) -> list[Path]:
    from . import read_thermal

    table = load_overrides(params) if isinstance(params, (str, os.PathLike)) else \
        params or Overrides()
    paths = [Path(p) for p in inputs]
    if not paths:
        raise InputError("no input images given", fix="name one or more thermal images")
    plan = _plan(paths, failed)
    stems: dict[str, Path] = {}
    for p, _, stem in plan:
        key = stem.lower()
        if key in stems:
            raise OutputError(f"two inputs would both write {stem}.tiff", path=p,
                              fix=f"convert {stems[key]} and {p} into different --out folders")
        stems[key] = p
    names = [f"{stem}{ext}" for _, _, stem in plan for ext in (".tiff", ".json")]
    check_folder(out, [*paths, *([params] if isinstance(params, (str, os.PathLike)) else [])],
                 names=names)
    ensure_folder(out)
    written = []
    for i, (p, frame, stem) in enumerate(plan):
        report(progress, i / len(plan), p.name if frame is None else f"{p.name} frame {frame}")
        target = out / f"{stem}.tiff"
        values = table.for_image(p, call)
        try:
            image = read_thermal(p, model=model, tiff_scale=tiff_scale, tiff_offset=tiff_offset,
                                 frame=frame, **values)
        except InputError as e:
            if failed is None:
                raise
            failed.append(e)
            continue
        side = sidecar(image)
        if frame is not None:
            side["frame"] = frame
        if table.source:
            side["params"]["table"] = table.source
        write_celsius_tiff(target, image.celsius,
                           json.dumps({"unit": "degC", "params": side["params"]}))
        with atomic_path(out / f"{stem}.json") as tmp:
            tmp.write_text(json.dumps(side, indent=1, ensure_ascii=False), encoding="utf-8")
        written.append(target)
    report(progress, 1.0, "done")
    return written


def frame_stem(stem: str, frame: int, frames: int) -> str:
    """Output stem of one frame of a sequence: ``<stem>_f0000`` (at least four digits)."""
    return f"{stem}_f{frame:0{max(4, len(str(frames - 1)))}d}"


def _plan(paths: list[Path], failed: list[InputError] | None = None,
          ) -> list[tuple[Path, int | None, str]]:
    """(input, frame or None, output stem) of every image to write, frames of sequences too;
    with ``failed``, an unreadable sequence is recorded there and left out."""
    from . import seq

    plan: list[tuple[Path, int | None, str]] = []
    for p in paths:
        try:
            n = len(seq.index(p)) if seq.is_seq(p) else 1
        except InputError as e:
            if failed is None:
                raise
            failed.append(e)
            continue
        if n == 1:
            plan.append((p, None, p.stem))
        else:
            plan.extend((p, k, frame_stem(p.stem, k, n)) for k in range(n))
    return plan
