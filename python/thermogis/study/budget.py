"""The error budget (issue 19 item 3): each error source of the realistic preset alone, none and
all, per experiment — SAV, EMD (and its both-masses reading), truth RMSE and N of the building
envelope at each threshold, plain and with the product's corrections.

A source "alone" is the ideal preset (:mod:`thermogis.simulate.presets`) with that source's
fields taken from the realistic preset: its values are never repeated here, so the budget always
measures the preset as it stands. "none" is the ideal preset, "all" the realistic one. The
fusion is the product's default (z-buffer, :func:`thermogis.fusion.observe` with its splat scale
and incidence limit); "corrected" adds every correction of :mod:`thermogis.corrections`
(directional emissivity, per-image drift offset, cos θ weight, robust median).

With ``offset_draws`` > 1, a row whose sensor makes per-frame offsets (the offsets-and-drift
source alone, and all) also gives its plain fusion's SAV and RMSE as the mean (and SD) over that
many draws of the offsets (:mod:`thermogis.study.draws`: exact, without rendering again; the
same draws in every row and experiment), the figure the study's orderings are judged on; a row
without offsets is its single run in every draw.

A simulation is a self-consistency check of the error model, not a measurement of real flights.
"""

from __future__ import annotations

import csv
import io
import os
import time
import warnings
from collections.abc import Sequence
from dataclasses import fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..corrections import CORRECTIONS, fuse_observations
from ..evaluate.quality import BUILDINGS, subgroups
from ..progress import ProgressCallback, report, scaled
from ..simulate.sensor import SensorModel
from ..simulate.survey import SurveyConfig
from .experiments import QUICK_THERMAL_SCALE, SEED_EXPERIMENTS, Experiment, thermal_resolution
from .run import corrected_fusion, envelope_figures, survey_directional, tkey
from .seed import seed_figures

SOURCES: dict[str, tuple[str, ...]] = {
    "NETD": ("netd",),
    "optics blur": ("blur_px",),
    "view-angle emissivity": ("refractive_index",),
    "sensor offsets and drift": ("drift_step", "ffc_residual", "frame_offset_k",
                                 "corr_offset_k", "offset_corr_s", "drift_rate_k_min"),
    "vignetting": ("vignetting_k",),
    "time constant + rolling readout": ("time_constant_s", "readout_s"),
    "capture lag": ("capture_lag_s", "capture_jitter_s"),
    "homography registration": ("registration_px", "registration_points"),
    "lens calibration": ("focal_error", "k1_error"),
    "poses and rig": ("pose_sigma_m", "pose_sigma_deg", "rig_error_deg"),
    "sky and ground reflections": ("reflect_sky_c", "reflect_ground_c"),
    "photogrammetric cloud": ("cloud_noise", "cloud_hole_fraction", "cloud_hole_radius_m",
                              "cloud_shift_m"),
    "surface change in flight": ("drift",),
}
"""Each error source and the fields (of :class:`SensorModel`, else of :class:`SurveyConfig`)
that switch it on."""
OFFSET_FIELDS = ("drift_step", "ffc_residual", "frame_offset_k", "corr_offset_k",
                 "drift_rate_k_min")
"""The sensor model's fields that make per-frame offsets (:func:`.draws.draw_offsets`)."""
NONE, ALL_SOURCES = "none", "all"
BUDGET_THRESHOLDS: tuple[float | None, ...] = (0.1, 0.3, 0.5, None)
_MODEL_FIELDS = frozenset(f.name for f in fields(SensorModel))


def source_config(ideal: SurveyConfig, realistic: SurveyConfig, names: Sequence[str]
                  ) -> SurveyConfig:
    """``ideal`` with the fields of the sources ``names`` taken from ``realistic``."""
    picked = [f for n in names for f in SOURCES[n]]
    noise = {f: getattr(realistic.noise, f) for f in picked if f in _MODEL_FIELDS}
    survey = {f: getattr(realistic, f) for f in picked if f not in _MODEL_FIELDS}
    return replace(ideal, noise=replace(ideal.noise, **noise), **survey)


def budget_configs(exp: Experiment, sources: Sequence[str], seed: int = 0,
                   quick: bool = False, realistic: SensorModel | None = None
                   ) -> dict[str, SurveyConfig]:
    """The survey of every row: "none", each source alone, "all" (``realistic``: the sensor
    model of "all" instead of :meth:`SensorModel.realistic`)."""
    from ..errors import InputError

    unknown = [s for s in sources if s not in SOURCES]
    if unknown:
        raise InputError(f"unknown error source {', '.join(map(repr, unknown))}",
                         fix=f"choose from {', '.join(SOURCES)}")
    ideal = exp.survey_config(seed, quick, preset="ideal")
    real = exp.survey_config(seed, quick, preset="realistic")
    if realistic is not None:
        real = replace(real, noise=realistic)
    return {NONE: ideal, **{s: source_config(ideal, real, (s,)) for s in sources},
            ALL_SOURCES: real}


def makes_offsets(noise: SensorModel) -> bool:
    """Whether ``noise`` adds per-frame offsets (which offset draws replace)."""
    return any(getattr(noise, f) for f in OFFSET_FIELDS)


def budget_run(cfg: SurveyConfig, survey_dir: Path, quick: bool,
               thresholds: Sequence[float | None], progress: ProgressCallback | None = None,
               offset_draws: int = 1, seed: int = 0) -> dict[str, Any]:
    """Simulate ``cfg`` into ``survey_dir`` (removed afterwards), fuse it with the product's
    default method and return the envelope's figures per threshold, plain and corrected, and
    with ``offset_draws`` > 1 ``plain_draws``: the plain SAV and RMSE over the offset draws
    (``seed``: their stream)."""
    from ..atomic import discard
    from ..cameras import read_cameras
    from ..cloud import read_cloud
    from ..fusion import DEFAULT_MAX_INCIDENCE, DEFAULT_SPLAT_SCALE, observe
    from ..simulate.survey import load_truth, simulate_survey

    with thermal_resolution(QUICK_THERMAL_SCALE if quick else 1.0):
        survey = simulate_survey(survey_dir, cfg, scaled(progress, 0.0, 0.7))
    try:
        cloud, cameras = read_cloud(survey.cloud_path), read_cameras(survey.cameras_path)
        pts = load_truth(survey_dir)
        truth = pts["temperature"].astype(np.float64)
        mask = subgroups(len(truth), pts["building"].astype(np.int64),
                         pts["component"])[BUILDINGS]
        with warnings.catch_warnings():  # an image seeing no point is no user mistake here
            warnings.simplefilter("ignore")
            obs = observe(cloud, cameras, "zbuffer", None, scaled(progress, 0.7, 0.85),
                          splat_scale=DEFAULT_SPLAT_SCALE, max_incidence=DEFAULT_MAX_INCIDENCE)
        directional = survey_directional(survey_dir)
        out: dict[str, Any] = {}
        for t in thresholds:
            out[tkey(t)] = {
                "plain": envelope_figures(fuse_observations(obs, t), mask, truth),
                "corrected": envelope_figures(corrected_fusion(obs, t, directional), mask, truth)}
        if offset_draws > 1:
            add_offset_draws(out, obs, survey_dir, cfg.noise, mask, truth, thresholds,
                             offset_draws, seed)
        report(progress, 1.0, "fused")
        return out
    finally:
        discard(survey_dir)


def add_offset_draws(out: dict[str, Any], obs: Any, survey_dir: Path, noise: SensorModel,
                     mask: np.ndarray, truth: np.ndarray, thresholds: Sequence[float | None],
                     draws: int, seed: int) -> None:
    """``out[threshold]["plain_draws"]``: the plain fusion's SAV and RMSE per draw of the
    per-frame offsets, their mean and SD; a sensor without offsets: its single run (one draw)."""
    if makes_offsets(noise):
        from .draws import offset_draws as draw_figures

        d = draw_figures(obs, survey_dir, noise, mask, truth, thresholds, draws, seed)
        for t in thresholds:
            out[tkey(t)]["plain_draws"] = {"draws": draws, **d["thresholds"][tkey(t)]}
        return
    for t in thresholds:
        p = out[tkey(t)]["plain"]
        out[tkey(t)]["plain_draws"] = {
            "draws": 1, "sav": [p["sav"]], "rmse": [p["rmse"]], "sav_mean": p["sav"],
            "sav_sd": 0.0, "rmse_mean": p["rmse"], "rmse_sd": 0.0}


def budget_experiment(exp: Experiment, work: Path, sources: Sequence[str] = tuple(SOURCES),
                      seed: int = 0, quick: bool = False,
                      thresholds: Sequence[float | None] = BUDGET_THRESHOLDS,
                      progress: ProgressCallback | None = None,
                      realistic: SensorModel | None = None,
                      offset_draws: int = 1) -> dict[str, Any]:
    """One experiment's budget: ``{"experiment", "rows": {row: {threshold: figures}}}``."""
    cfgs = budget_configs(exp, sources, seed, quick, realistic)
    rows: dict[str, Any] = {}
    for i, (name, cfg) in enumerate(cfgs.items()):
        rows[name] = budget_run(cfg, work / f"survey{i:02d}", quick, thresholds,
                                scaled(progress, i / len(cfgs), (i + 1) / len(cfgs)),
                                offset_draws, seed)
    return {"experiment": exp.to_dict(), "rows": rows}


CSV_COLUMNS = ("experiment", "source", "threshold", "fusion", "sav_k", "emd_k",
               "emd_both_masses_k", "rmse_k", "bias_k", "n", "seed_sav_k", "seed_emd_k",
               "offset_draws", "sav_draws_mean_k", "sav_draws_sd_k", "rmse_draws_mean_k",
               "rmse_draws_sd_k")
_DRAW_KEYS = ("sav_mean", "sav_sd", "rmse_mean", "rmse_sd")


def budget_csv(doc: dict[str, Any]) -> str:
    """budget.csv: one row per experiment × source × threshold × fusion, full precision; the
    seed's figures of "all buildings" beside each of its five experiments; on the plain rows of
    a budget with offset draws, the mean and SD over the draws."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CSV_COLUMNS)
    for e in doc["experiments"]:
        name = e["experiment"]["name"]
        for src, per_t in e["rows"].items():
            for t, parts in per_t.items():
                ref = seed_figures(name, t) or {}
                draws = parts.get("plain_draws")
                for fusion in ("plain", "corrected"):
                    f = parts[fusion]
                    extra = ([draws["draws"], *(draws[k] for k in _DRAW_KEYS)]
                             if draws and fusion == "plain" else [""] * 5)
                    w.writerow([name, src, t, fusion, *("" if f[k] is None else f[k] for k in (
                        "sav", "emd", "emd_both_masses", "rmse", "bias", "n")),
                        ref.get("sav", ""), ref.get("emd", ""), *extra])
    return buf.getvalue()


def budget_markdown(doc: dict[str, Any]) -> str:
    """report.md of the budget: per experiment, one table of every source at each threshold."""
    from ..evaluate.report import fmt

    lines = ["# Error budget" + (" (quick)" if doc["quick"] else ""), "",
             "Each source of the realistic preset alone (the ideal preset plus that source), none "
             "(ideal) and all (realistic); all buildings, the product's default fusion "
             "(z-buffer) plain and corrected (" + ", ".join(CORRECTIONS) + "). SAV, EMD, EMD "
             "both-masses reading (the reading that gives Hou 2021's EMD ≈ SAV/2) and the "
             "truth RMSE (fused mean − true surface temperature, which the seed could not "
             "measure) in K; N = points seen at least twice. A simulation: a self-consistency "
             "check of the error model, not a measurement of real flights.", ""]
    draws = doc.get("offset_draws", 1)
    if draws > 1:
        lines += [f"Mean of {draws} draws: the plain SAV and RMSE over {draws} draws of the "
                  "sensor's per-frame offsets (± their SD over the draws), the figure the "
                  "study's orderings are judged on; a row without offsets has one value.", ""]
    for e in doc["experiments"]:
        name = e["experiment"]["name"]
        ts = list(next(iter(e["rows"].values())))
        lines += [f"## {name}", ""]
        for t in ts:
            ref = seed_figures(name, t)
            seed_txt = f"; Hou 2021: SAV {ref['sav']:.3f}, EMD {ref['emd']:.3f}" if ref else ""
            head = ["source", "SAV", "EMD", "EMD both", "RMSE", "N", "corrected SAV",
                    "corrected RMSE"]
            if draws > 1:
                head[2:2] = ["SAV, mean of draws", "RMSE, mean of draws"]
            lines += [f"Threshold {t}{' m' if t != 'none' else ''}{seed_txt}", "",
                      "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
            for src, per_t in e["rows"].items():
                p, c = per_t[t]["plain"], per_t[t]["corrected"]
                cells = [src, fmt(p["sav"]), fmt(p["emd"]), fmt(p["emd_both_masses"]),
                         fmt(p["rmse"]), str(p["n"]), fmt(c["sav"]), fmt(c["rmse"])]
                if draws > 1:
                    cells[2:2] = [_mean_sd(per_t[t]["plain_draws"], "sav"),
                                  _mean_sd(per_t[t]["plain_draws"], "rmse")]
                lines.append("| " + " | ".join(cells) + " |")
            lines.append("")
    return "\n".join(lines)


def _mean_sd(d: dict[str, Any], key: str) -> str:
    """``mean ± SD`` of a row's draws (its single value when it has one draw)."""
    from ..evaluate.report import fmt

    if d["draws"] == 1:
        return fmt(d[f"{key}_mean"])
    return f"{fmt(d[f'{key}_mean'])} ± {fmt(d[f'{key}_sd'])}"


def run_budget(out: str | os.PathLike[str],
               experiments: Sequence[Experiment] = SEED_EXPERIMENTS,
               sources: Sequence[str] = tuple(SOURCES), seed: int = 0, quick: bool = False,
               thresholds: Sequence[float | None] = BUDGET_THRESHOLDS,
               progress: ProgressCallback | None = None,
               realistic: SensorModel | None = None,
               offset_draws: int = 1) -> dict[str, Any]:
    """The budget of every experiment into ``out`` (new or empty): budget.csv, report.json and
    report.md; the surveys are simulated in ``out`` and removed one by one. ``realistic``: the
    sensor model whose sources are budgeted instead of :meth:`SensorModel.realistic`;
    ``offset_draws`` > 1: the plain figures also over that many draws of the offsets."""
    from ..atomic import atomic_path, check_folder, discard, ensure_folder, output_run
    from ..evaluate.report import write_report

    for exp in experiments:  # an unknown source fails before anything is written
        budget_configs(exp, sources, seed, quick, realistic)
    with output_run():
        root = ensure_folder(check_folder(out))
        t0 = time.perf_counter()
        docs = [budget_experiment(exp, ensure_folder(root / "surveys"), sources, seed, quick,
                                  thresholds, scaled(progress, i / len(experiments),
                                                     (i + 1) / len(experiments)), realistic,
                                  offset_draws)
                for i, exp in enumerate(experiments)]
        discard(root / "surveys")
        doc = {"format": "thermogis.budget", "version": 1, "seed": seed, "quick": quick,
               "sources": {s: list(SOURCES[s]) for s in sources}, "offset_draws": offset_draws,
               "experiments": docs,
               "total_s": time.perf_counter() - t0}
        with atomic_path(root / "budget.csv") as tmp:
            tmp.write_text(budget_csv(doc), encoding="utf-8")
        write_report(root, doc, budget_markdown(doc))
        report(progress, 1.0, "budget done")
        return doc
