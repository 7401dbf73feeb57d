"""``evaluate``: a fused cloud's quality per subgroup, against a truth when one exists; the report.

Writes into ``out``: ``report.json`` (all numbers), ``report.md`` (the tables), ``groups.csv``
(one row per subgroup: every component, the envelope, all buildings, each building), the
figures after Hou (2021) (``sd_histogram.png``, ``sd_density.png``, ``cloud_sd.png``) and the
oblique 3-D pictures of :mod:`thermogis.view.pictures` (``oblique_*.png``). The demo's report
uses the same numbers (:func:`evaluate_fused`) and the same table (:func:`group_table`).

Classes come from the cloud (:func:`point_classes`: the fine ``component`` extra byte where a
cloud written in the ASPRS-compatible mode has one, else ``classification``); a cloud whose
points are all unclassified (codes 0 and 1) has none, and gets no component or envelope
groups. With a truth that holds classes (a simulated survey's ``component``) the report also
scores the cloud's classification against it (:mod:`thermogis.evaluate.classification`).
"""

from __future__ import annotations

import csv
import io
import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from ..atomic import atomic_path, check_folder, ensure_folder, output_run
from ..classes import UNCLASSIFIED
from ..errors import InputError
from ..progress import ProgressCallback, report
from ..view.pictures import PICTURES
from . import figures
from .classification import classification_accuracy, classification_section
from .quality import ALL, BUILDINGS, ENVELOPE, evaluate_groups, subgroups

NO_DATA = -9999.0


def _field(las: Any, name: str, path: Path) -> np.ndarray:
    names = set(las.point_format.dimension_names)
    if name not in names:
        raise InputError(f"the cloud has no field {name!r}", path=path,
                         fix=f"choose one of {', '.join(sorted(names))}")
    return np.asarray(las[name])


def load_fused(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The thermal fields of a fused LAS/LAZ (NaN where no data), xyz and classification."""
    from ..cloud import read_cloud

    path = Path(path)
    cloud = read_cloud(path)
    if cloud.las is None:
        raise InputError("evaluate reads LAS/LAZ written by thermogis fuse", path=path,
                         fix="give the fused .las/.laz")
    las = cloud.las
    if "thermal_sd" not in set(las.point_format.dimension_names):
        raise InputError("the cloud has no thermal_sd field (not a fused cloud)", path=path,
                         fix="run thermogis fuse first and evaluate its output")

    def f32(name: str) -> np.ndarray:
        a = _field(las, name, path).astype(np.float64)
        return np.where(a <= NO_DATA + 0.5, np.nan, a)

    return {"cloud": cloud, "xyz": cloud.xyz, "classification": point_classes(cloud),
            "sd": f32("thermal_sd"), "mean": f32("thermal_mean"),
            "count": _field(las, "thermal_count", path).astype(np.int64)}


def point_classes(cloud: Any) -> np.ndarray | None:
    """The class code of every point, or None when the cloud is not classified.

    The fine code of the ``component`` extra byte (written beside an ASPRS-compatible
    ``classification``, where building parts are 6 and vehicles 1) wherever it is set (> 0),
    else ``classification``; None when every code is 0 (never classified) or 1 (unclassified).
    """
    c = None if cloud.classification is None else np.asarray(cloud.classification, np.uint8)
    las = getattr(cloud, "las", None)
    if las is not None and "component" in set(las.point_format.dimension_names):
        comp = np.asarray(las["component"]).astype(np.uint8)
        c = comp if c is None else np.where(comp > 0, comp, c).astype(np.uint8)
    if c is None or np.all(c <= UNCLASSIFIED):
        return None
    return c


def read_truth(spec: str | os.PathLike[str], fused: dict[str, Any]) -> dict[str, np.ndarray]:
    """A truth: a simulated survey folder or its ``truth/points.npz`` (arrays per point, same order
    as the cloud), or the name of a true-temperature field of the fused cloud."""
    p = Path(spec)
    if p.is_dir():
        p = p / "truth" / "points.npz"
    if p.suffix == ".npz":
        if not p.exists():
            raise InputError("no such truth file", path=p,
                             fix="give a survey folder, its truth/points.npz or a field name")
        with np.load(p) as z:
            truth = {k: z[k] for k in z.files}
        if "temperature" not in truth or len(truth["temperature"]) != len(fused["count"]):
            raise InputError("the truth does not match the cloud (temperature per point)",
                             path=p, fix="give the truth of the survey this cloud was fused from")
        return truth
    las = fused["cloud"].las
    return {"temperature": _field(las, str(spec), fused["cloud"].path).astype(np.float64)}


def evaluate_fused(sd: np.ndarray, count: np.ndarray, *, mean: np.ndarray | None = None,
                   building: np.ndarray | None = None, classification: np.ndarray | None = None,
                   truth: np.ndarray | None = None, readings: bool = True) -> dict[str, Any]:
    """The numbers for one fusion: per subgroup SAV, EMD (all readings), truth errors.

    ``mean`` and ``sd`` are taken as float32, the precision the fused LAS stores, so that the
    numbers of a fusion in memory are those of its written cloud.
    """
    groups = subgroups(len(count), building, classification)
    sd64 = np.asarray(sd, np.float32).astype(np.float64)
    t64 = None if truth is None else np.asarray(truth, np.float64)
    return {"groups": evaluate_groups(sd64, np.asarray(count), groups, mean=_f32(mean),
                                      truth=t64, readings=readings)}


def _f32(a: np.ndarray | None) -> np.ndarray | None:
    """``a`` at the fused LAS's float32 precision, as float64."""
    return None if a is None else np.asarray(a, np.float32).astype(np.float64)


def component_groups(classification: np.ndarray | None, n: int) -> dict[str, np.ndarray]:
    """Disjoint component subgroups for stacking (everything when there are no classes)."""
    if classification is None:
        return {ALL: np.ones(n, bool)}
    g = subgroups(n, None, classification)
    return {k: v for k, v in g.items() if k not in (ALL, BUILDINGS, ENVELOPE)}


def evaluate(fused_path: str | os.PathLike[str], out: str | os.PathLike[str],
             groups_field: str | None = None, truth: str | os.PathLike[str] | None = None,
             progress: ProgressCallback | None = None) -> dict[str, Any]:
    """Evaluate a fused cloud; write report.json, report.md and the figures into ``out``.

    ``out`` may be an existing folder that holds none of :data:`OUTPUTS`.
    """
    with output_run():
        return _evaluate(fused_path, Path(out), groups_field, truth, progress)


OUTPUTS = ("report.json", "report.md", "groups.csv", "sd_histogram.png", "sd_density.png",
           "cloud_sd.png", *PICTURES.values())
"""The files :func:`evaluate` adds to its folder."""


def _evaluate(fused_path: str | os.PathLike[str], out: Path, groups_field: str | None,
              truth: str | os.PathLike[str] | None,
              progress: ProgressCallback | None) -> dict[str, Any]:
    inputs = [fused_path] + ([truth] if truth is not None and Path(truth).exists() else [])
    check_folder(out, inputs, names=OUTPUTS)
    report(progress, 0.0, "reading the fused cloud")
    fused = load_fused(fused_path)
    building = None
    t = read_truth(truth, fused) if truth is not None else None
    if groups_field is not None:
        building = _field(fused["cloud"].las, groups_field, Path(fused_path)).astype(np.int64)
    elif t is not None and "building" in t:
        building = np.asarray(t["building"], np.int64)
    report(progress, 0.2, "metrics per subgroup")
    doc: dict[str, Any] = {"format": "thermogis.evaluation", "version": 1,
                           "input": str(fused_path), "truth": None if truth is None else str(truth),
                           "bin_k": 0.01}
    doc.update(evaluate_fused(fused["sd"], fused["count"], mean=fused["mean"], building=building,
                              classification=fused["classification"],
                              truth=None if t is None else t["temperature"]))
    classes = fused["classification"]
    if t is not None and "component" in t and classes is not None:
        doc["classification"] = classification_accuracy(classes, t["component"])
    ensure_folder(out)
    report(progress, 0.6, "figures")
    comps = component_groups(fused["classification"], len(fused["count"]))
    figures.stacked_histogram(out / "sd_histogram.png", fused["sd"], fused["count"], comps,
                              "SD per point, stacked by component")
    figures.density_with_sav(out / "sd_density.png", fused["sd"], fused["count"], comps,
                             "SD density per component (dashed: SAV)")
    figures.cloud_by_sd(out / "cloud_sd.png", fused["xyz"], fused["sd"], fused["count"],
                        "fused cloud coloured by SD", crs=fused["cloud"].crs)
    doc["figures"] = ["sd_histogram.png", "sd_density.png", "cloud_sd.png"]
    from ..view.pictures import fused_view_cloud, oblique_pictures

    report(progress, 0.8, "3-D pictures")
    seen = fused_view_cloud(fused["xyz"], fused["mean"], fused["sd"], fused["count"],
                            fused["classification"], fused["cloud"].crs)
    pictures, note = oblique_pictures(out, seen)
    doc["figures"] += pictures
    if note:
        doc["notes"] = [note]
    write_report(out, doc, markdown(doc))
    with atomic_path(out / "groups.csv") as tmp:
        tmp.write_text(group_csv(doc["groups"]), encoding="utf-8")
    report(progress, 1.0, "done")
    return doc


def write_report(out: Path, doc: dict[str, Any], md: str) -> None:
    """report.json + report.md, atomically."""
    with atomic_path(out / "report.json") as tmp:
        tmp.write_text(json.dumps(doc, indent=1, allow_nan=False) + "\n", encoding="utf-8")
    with atomic_path(out / "report.md") as tmp:
        tmp.write_text(md, encoding="utf-8")


CSV_COLUMNS = ("subgroup", "points", "seen_1", "coverage", "seen_2", "sav_k", "emd_k",
               "bias_k", "mae_k", "rmse_k")
"""Columns of groups.csv: the figures of :func:`group_table` (truth columns empty without one)."""


def group_csv(groups: dict[str, Any]) -> str:
    """groups.csv: one row per subgroup, full precision, empty cells for missing values."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CSV_COLUMNS)
    for name, g in groups.items():
        tr = g.get("truth") or {}
        cells = (g["points"], g["observed"], g["coverage"], g["multi"], g["sav"], g["emd"],
                 tr.get("bias"), tr.get("mae"), tr.get("rmse"))
        w.writerow([name, *("" if v is None else repr(v) if isinstance(v, float) else v
                            for v in cells)])
    return buf.getvalue()


def fmt(v: Any, digits: int = 3) -> str:
    """A number for a table (— for missing)."""
    if v is None:
        return "—"
    if isinstance(v, float):
        return f"{v:.{digits}f}"
    return str(v)


POINTS_NOTE = (
    "Which points: *points* = every point of the group; *seen ≥ 1* = points with a fused "
    "value (coverage = seen ≥ 1 / points); *seen ≥ 2* = N of SAV and EMD (a single observation "
    "has no spread); bias, MAE and RMSE (fused mean − true temperature, K) over the points seen "
    "≥ 1. *All buildings* = every point of a building (its id from the truth or `--groups`, "
    "else the building classes); *building envelope* = roofs, facades and glazing only (all "
    "buildings without roof equipment).")
"""The legend of :func:`group_table`, printed above it in every report."""


def group_table(groups: dict[str, Any]) -> list[str]:
    """Markdown rows: subgroup, points, seen ≥ 1, seen ≥ 2, SAV, EMD, EMD readings, truth errors
    (those columns only when a truth was given)."""
    truth = any(g.get("truth") for g in groups.values())
    head = ("| subgroup | points | seen ≥ 1 | coverage | seen ≥ 2 | SAV (K) | EMD (K) | "
            "EMD/SAV | EMD both masses (K) |")
    if truth:
        head += " bias (K) | MAE (K) | RMSE (K) |"
    rows = [head, "|" + "---|" * (head.count("|") - 1)]
    for name, g in groups.items():
        ratio = (g["emd"] / g["sav"]) if g.get("emd") and g.get("sav") else None
        row = (f"| {name} | {g['points']} | {g['observed']} | {fmt(g['coverage'])} | "
               f"{g['multi']} | {fmt(g['sav'])} | {fmt(g['emd'])} | {fmt(ratio, 2)} | "
               f"{fmt((g.get('emd_readings') or {}).get('both_masses'))} |")
        if truth:
            tr = g.get("truth") or {}
            row += f" {fmt(tr.get('bias'))} | {fmt(tr.get('mae'))} | {fmt(tr.get('rmse'))} |"
        rows.append(row)
    return rows


METRICS_NOTE = (
    "SD histogram bin 0.01 K; SAV = mean SD over the points seen at least twice; EMD (K) = "
    "Rubner's EMD (Hou 2021, Eqs. 7–12) to the ideal histogram (all mass at 0, 1 % of the mass "
    "spread over the other bins, so that EMD does not depend on the number of points N = seen "
    "≥ 2); 'EMD both masses' = cost / (sum of both masses), the reading that reproduces Hou "
    "(2021)'s EMD ≈ SAV/2.")
"""How SAV and EMD are computed, printed in every report."""


def markdown(doc: dict[str, Any]) -> str:
    """report.md of :func:`evaluate`."""
    lines = [f"# Fusion quality: {doc['input']}", "", METRICS_NOTE, "", POINTS_NOTE, ""]
    if doc.get("truth"):
        lines += [f"Truth: {doc['truth']}.", ""]
    lines += group_table(doc["groups"])
    if doc.get("classification"):
        lines += ["", *classification_section(doc["classification"])]
    lines += ["", *[f"![{f}]({f})" for f in doc.get("figures", [])], ""]
    lines += [f"{n}." for n in doc.get("notes", [])]
    return "\n".join(lines)
