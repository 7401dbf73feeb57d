"""``study``: the seed's flight-configuration experiments on simulated districts, with the truth.

For each experiment: simulate the survey (same seed and noise for all), fuse it once per method
with the product's core and defaults (:func:`thermogis.fusion.observe`: z-buffer and the seed's
ray method, splat scale and incidence limit of :func:`thermogis.fuse`), keeping every observation
with its gap so that each threshold of the sweep is a mask; evaluate every subgroup (SAV, EMD and
its readings, errors against the true temperatures), try the corrections beyond the seed (those
of :mod:`thermogis.corrections` — per-image drift offset, cos θ weight, robust median — and a
range weight) and draw the seed's figures.
Then the seed-style tables and a recommendation: the configuration with the lowest error per
flight minute (RMSE of the building envelope × flight minutes).
"""

from __future__ import annotations

import os
import time
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..corrections import (
    CORRECTIONS,
    apply,
    corrected_values,
    cos_weights,
    drift_offsets,
    fuse_observations,
)
from ..directional import DirectionalEmissivity
from ..evaluate import figures
from ..evaluate.pointstats import THRESHOLDS
from ..evaluate.quality import ALL, BUILDINGS, evaluate_groups, subgroups, truth_errors
from ..evaluate.report import component_groups, write_report
from ..fusion import DEFAULT_MAX_INCIDENCE, DEFAULT_SPLAT_SCALE, observe
from ..observations import Observations
from ..progress import ProgressCallback, report, scaled
from .experiments import QUICK_THERMAL_SCALE, SEED_EXPERIMENTS, Experiment, thermal_resolution
from .tables import markdown

DEFAULT_THRESHOLD = 0.3
METHODS = ("zbuffer", "ray")
"""Both fusion methods are studied; the first (the product's default) fills the main tables."""


def tkey(t: float | None) -> str:
    """A threshold as a JSON key ('none' for no threshold)."""
    return "none" if t is None else f"{t:g}"


def corrections(obs: Observations, truth: np.ndarray, groups: dict[str, np.ndarray],
                max_distance: float | None = DEFAULT_THRESHOLD,
                directional: DirectionalEmissivity | None = None) -> dict[str, Any]:
    """Truth errors of the building envelope and of everything, per correction (item 4);
    with ``directional`` (the survey's reflected temperature and index) the emissivity
    correction too.

    The observations already obey the product's incidence limit (``DEFAULT_MAX_INCIDENCE``).
    """
    off = drift_offsets(obs, max_distance)
    r = obs.range.astype(np.float64)
    variants = {
        "plain mean (seed)": fuse_observations(obs, max_distance),
        "drift offset": fuse_observations(obs, max_distance, values=corrected_values(obs, off)),
        "incidence weight cos θ": fuse_observations(obs, max_distance, weights=cos_weights(obs)),
        "range weight 1/r²": fuse_observations(obs, max_distance, weights=1.0 / r ** 2),
        "robust (median)": fuse_observations(obs, max_distance, robust=True),
        "drift offset + cos θ + median": apply(obs, ("drift", "cos-weight", "median"),
                                               max_distance),
    }
    if directional is not None:
        variants["directional emissivity"] = apply(obs, ("emissivity",), max_distance,
                                                   directional)
        variants["emissivity + drift offset + cos θ"] = apply(
            obs, ("emissivity", "drift", "cos-weight"), max_distance, directional)
    out: dict[str, Any] = {"max_distance_m": max_distance, "drift_offset_k": off.tolist(),
                           "variants": {}}
    for name, res in variants.items():
        out["variants"][name] = {
            g: truth_errors(res.mean[groups[g]], res.count[groups[g]], truth[groups[g]])
            for g in (BUILDINGS, ALL)}
        out["variants"][name]["sav"] = float(res.sav)
    return out


def corrected_fusion(obs: Observations, max_distance: float | None,
                     directional: DirectionalEmissivity | None) -> Any:
    """The fusion with every correction the product offers (:data:`CORRECTIONS`: directional
    emissivity where the survey renders an angular effect, drift offset, cos θ, median)."""
    chosen = [c for c in CORRECTIONS if c != "emissivity" or directional is not None]
    return apply(obs, chosen, max_distance, directional)


def envelope_figures(res: Any, mask: np.ndarray, truth: np.ndarray) -> dict[str, Any]:
    """SAV, EMD, its both-masses reading, truth RMSE and bias, N of the points ``mask`` of a
    fusion result."""
    g = evaluate_groups(res.sd, res.count, {BUILDINGS: mask}, mean=res.mean,
                        truth=truth)[BUILDINGS]
    return {"sav": g["sav"], "emd": g["emd"],
            "emd_both_masses": (g.get("emd_readings") or {}).get("both_masses"),
            "rmse": g["truth"]["rmse"], "bias": g["truth"]["bias"], "n": g["multi"]}


def survey_directional(survey_dir: Path) -> DirectionalEmissivity | None:
    """The emissivity correction's settings of a simulated survey (its images were converted
    with the sensor model's reflected temperature); None when it renders no angular effect."""
    import json

    noise = json.loads((survey_dir / "survey.json").read_text())["config"]["noise"]
    if noise.get("refractive_index") is None:
        return None
    return DirectionalEmissivity(float(noise["t_reflected"]), float(noise["refractive_index"]))


def drift_check(survey_dir: Path, obs: Observations, estimate: list[float]) -> dict[str, Any]:
    """How well the estimated per-image offsets match the simulator's drift (truth/frames.csv)."""
    import csv

    with open(survey_dir / "truth" / "frames.csv", newline="") as fh:
        true = {r["id"]: float(r["drift_offset_k"]) for r in csv.DictReader(fh)}
    d = np.array([true.get(i, np.nan) for i in obs.image_ids])
    e = np.asarray(estimate)
    ok = np.isfinite(d)
    if ok.sum() < 3:
        return {"true_sd_k": None, "residual_rms_k": None, "correlation": None}
    d, e = d[ok] - d[ok].mean(), e[ok] - e[ok].mean()  # the absolute level is not observable
    corr = float(np.corrcoef(d, e)[0, 1]) if d.std() > 0 and e.std() > 0 else None
    return {"true_sd_k": float(d.std()), "residual_rms_k": float(np.sqrt(((e - d) ** 2).mean())),
            "correlation": corr}


def run_experiment(exp: Experiment, out: Path, seed: int = 0, quick: bool = False,
                   thresholds: Sequence[float | None] = THRESHOLDS, drift: bool = True,
                   keep_survey: bool = True, progress: ProgressCallback | None = None,
                   preset: str = "default", offset_draws: int = 1) -> dict[str, Any]:
    """Simulate, observe, sweep and evaluate one experiment (error model ``preset``); figures
    into ``out``. With ``offset_draws`` > 1 the default method's SAV, EMD and RMSE of all
    buildings also over that many draws of the per-frame offsets (:mod:`.draws`)."""
    from ..atomic import discard, ensure_folder
    from ..cameras import read_cameras
    from ..cloud import read_cloud
    from ..simulate.survey import load_truth, simulate_survey

    t0 = time.perf_counter()
    slug = exp.name.split(" ")[0] if exp.name[:1] == "E" else "exp"
    survey_dir = ensure_folder(out / "surveys") / slug
    cfg = exp.survey_config(seed, quick, drift, preset)
    with thermal_resolution(QUICK_THERMAL_SCALE if quick else 1.0):
        survey = simulate_survey(survey_dir, cfg, scaled(progress, 0.0, 0.6))
    t_sim = time.perf_counter() - t0
    cloud = read_cloud(survey.cloud_path)
    cameras = read_cameras(survey.cameras_path)
    truth_pts = load_truth(survey_dir)
    truth = truth_pts["temperature"].astype(np.float64)
    comp = truth_pts["component"]
    groups = subgroups(len(truth), truth_pts["building"].astype(np.int64), comp)
    x = exp.to_dict()
    x.update(front_overlap=cfg.front_overlap, side_overlap=cfg.side_overlap,
             spacing_m=cfg.spacing)
    doc: dict[str, Any] = {"experiment": x, "survey": survey_dir.name,
                           "images": survey.n_images, "points": int(len(truth)),
                           "flight_min": float(survey.flight.times[-1]) / 60.0,
                           "fusion": {"splat_scale": DEFAULT_SPLAT_SCALE,
                                      "max_incidence_deg": DEFAULT_MAX_INCIDENCE},
                           "method": METHODS[0], "methods": {}}
    t_obs = 0.0
    default = None
    for mi, method in enumerate(METHODS):
        lo = 0.6 + 0.35 * mi / len(METHODS)
        step = scaled(progress, lo, lo + 0.35 / len(METHODS))
        t1 = time.perf_counter()
        # a simulated image that sees no point (looking past the district) is no user mistake:
        # recorded, not warned about
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            obs = observe(cloud, cameras, method, None, scaled(step, 0.0, 0.7),
                          splat_scale=DEFAULT_SPLAT_SCALE, max_incidence=DEFAULT_MAX_INCIDENCE)
        t_obs += time.perf_counter() - t1
        doc.setdefault("blind_images", len(caught))
        part, res0 = _study_method(obs, survey_dir, truth, groups, thresholds,
                                   scaled(step, 0.7, 1.0))
        if default is None:  # the product's default method fills the seed-style tables
            default = res0
            doc.update(part)
            if offset_draws > 1:
                from .draws import offset_draws as draw_study

                doc["offset_draws"] = draw_study(obs, survey_dir, cfg.noise, groups[BUILDINGS],
                                                 truth, thresholds, offset_draws, seed)
        else:
            doc["methods"][method] = part
    assert default is not None
    comps = component_groups(comp, len(truth))
    figures.stacked_histogram(out / f"{slug}_sd_histogram.png", default.sd, default.count, comps,
                              f"{exp.name}: SD per point ({tkey(default.max_distance)} m)")
    figures.density_with_sav(out / f"{slug}_sd_density.png", default.sd, default.count, comps,
                             f"{exp.name}: SD density per component (dashed: SAV)")
    figures.cloud_by_sd(out / f"{slug}_cloud_sd.png", cloud.xyz, default.sd, default.count,
                        f"{exp.name}: SD per point")
    doc["figures"] = [f"{slug}_sd_histogram.png", f"{slug}_sd_density.png",
                      f"{slug}_cloud_sd.png"]
    if not keep_survey:
        discard(survey_dir)
    doc["timings_s"] = {"simulate": t_sim, "observe": t_obs,
                        "total": time.perf_counter() - t0}
    report(progress, 1.0, f"{exp.name} done")
    return doc


def _study_method(obs: Observations, survey_dir: Path, truth: np.ndarray,
                  groups: dict[str, np.ndarray], thresholds: Sequence[float | None],
                  progress: ProgressCallback | None) -> tuple[dict[str, Any], Any]:
    """Sweep, corrections and drift check of one method's observations; and the result at the
    default threshold (else the last) for the figures."""
    part: dict[str, Any] = {"observations": int(len(obs)), "sweep": {}}
    main = {g: m for g, m in groups.items() if not g.startswith("building ")}
    each = {g: m for g, m in groups.items() if g.startswith("building ")}
    default = None
    for k, t in enumerate(thresholds):
        res = fuse_observations(obs, t)
        part["sweep"][tkey(t)] = {
            **evaluate_groups(res.sd, res.count, main, mean=res.mean, truth=truth),
            **evaluate_groups(res.sd, res.count, each, mean=res.mean, truth=truth,
                              readings=False)}
        if t == DEFAULT_THRESHOLD or (default is None and k == len(thresholds) - 1):
            default = res
        report(progress, (k + 1) / (len(thresholds) + 1), f"{obs.method}: threshold {tkey(t)}")
    directional = survey_directional(survey_dir)
    part["corrected_sweep"] = {
        tkey(t): envelope_figures(corrected_fusion(obs, t, directional), groups[BUILDINGS], truth)
        for t in thresholds}
    part["corrections"] = corrections(obs, truth, groups,
                                      directional=directional)
    part["corrections"]["drift_estimate"] = drift_check(survey_dir, obs,
                                                        part["corrections"]["drift_offset_k"])
    return part, default


def recommend(experiments: list[dict[str, Any]]) -> dict[str, Any]:
    """Lowest building-envelope RMSE, and lowest RMSE × flight minutes (error per flight minute),
    with the plain fusion and with every correction (:func:`corrected_fusion`)."""
    t0 = tkey(DEFAULT_THRESHOLD)
    rows = []
    for e in experiments:
        tr = e["sweep"][t0][BUILDINGS]["truth"] if t0 in e["sweep"] else None
        if tr is None or tr["rmse"] is None:
            continue
        corr = e.get("corrected_sweep", {}).get(t0, {}).get("rmse")
        rows.append({"experiment": e["experiment"]["name"], "district": e["experiment"]["style"],
                     "rmse_k": tr["rmse"], "corrected_rmse_k": corr,
                     "flight_min": e["flight_min"], "rmse_x_min": tr["rmse"] * e["flight_min"]})
    out: dict[str, Any] = {
        "criterion": "building-envelope RMSE (K) at the default threshold; per minute: "
                     "RMSE × flight minutes; compared within each district",
        "rows": rows, "districts": {}}
    for style in dict.fromkeys(r["district"] for r in rows):
        mine = [r for r in rows if r["district"] == style]
        d = out["districts"][style] = {
            "lowest_error": min(mine, key=lambda r: r["rmse_k"])["experiment"],
            "lowest_error_per_minute": min(mine, key=lambda r: r["rmse_x_min"])["experiment"]}
        corrected = [r for r in mine if r["corrected_rmse_k"] is not None]
        if corrected:
            d["lowest_error_corrected"] = min(corrected,
                                              key=lambda r: r["corrected_rmse_k"])["experiment"]
            d["lowest_error_per_minute_corrected"] = min(
                corrected, key=lambda r: r["corrected_rmse_k"] * r["flight_min"])["experiment"]
    return out


def run_study(out: str | os.PathLike[str], experiments: Sequence[Experiment] = SEED_EXPERIMENTS,
              seed: int = 0, quick: bool = False,
              thresholds: Sequence[float | None] = THRESHOLDS, drift: bool = True,
              keep_surveys: bool = True, progress: ProgressCallback | None = None,
              preset: str = "default", offset_draws: int = 1) -> dict[str, Any]:
    """Run every experiment into ``out`` with the error model ``preset``; write report.json,
    report.md and the figures. ``offset_draws`` > 1: all buildings' figures also as the mean
    over that many draws of the sensor's per-frame offsets, and Hou 2021's orderings on them
    (:mod:`.draws`).

    ``out`` must be new or empty; a failed or cancelled study removes what it wrote.
    """
    from ..atomic import check_folder, ensure_folder, output_run
    from ..simulate.presets import with_preset
    from ..simulate.survey import SurveyConfig

    with_preset(SurveyConfig(), preset)  # an unknown preset fails before anything is written
    with output_run():
        out = ensure_folder(check_folder(out))
        return _run_study(out, experiments, seed, quick, thresholds, drift, keep_surveys,
                          progress, preset, offset_draws)


def _run_study(out: Path, experiments: Sequence[Experiment], seed: int, quick: bool,
               thresholds: Sequence[float | None], drift: bool, keep_surveys: bool,
               progress: ProgressCallback | None, preset: str,
               offset_draws: int = 1) -> dict[str, Any]:
    t0 = time.perf_counter()
    docs = []
    for i, exp in enumerate(experiments):
        step = scaled(progress, i / len(experiments), (i + 1) / len(experiments))
        docs.append(run_experiment(exp, out, seed, quick, thresholds, drift, keep_surveys, step,
                                   preset, offset_draws))
    curves = {d["experiment"]["name"]: {
        t: (d["sweep"][tkey(t)][ALL]["sav"] or np.nan, d["sweep"][tkey(t)][ALL]["emd"] or np.nan)
        for t in thresholds} for d in docs}
    figures.threshold_curves(out / "sav_emd_threshold.png", curves,
                             "SAV and EMD against the threshold (all points)")
    doc: dict[str, Any] = {"format": "thermogis.study", "version": 1, "seed": seed,
                           "quick": quick, "drift": drift, "preset": preset,
                           "thresholds": [tkey(t) for t in thresholds],
                           "default_threshold_m": DEFAULT_THRESHOLD,
                           "experiments": docs, "recommendation": recommend(docs),
                           "figures": ["sav_emd_threshold.png"],
                           "offset_draws": offset_draws,
                           "total_s": time.perf_counter() - t0}
    if offset_draws > 1:
        from .draws import orderings

        doc["orderings"] = orderings(docs)
    write_report(out, doc, markdown(doc))
    report(progress, 1.0, "study done")
    return doc
