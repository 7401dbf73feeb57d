"""The demo: simulate the default survey, fuse it, measure it against the truth, report.

Outputs in the demo folder: ``survey/`` (the simulated survey), ``fused.laz`` (the cloud with the
thermal extra bytes), ``report.json`` + ``report.md`` (points, images, coverage, SAV, EMD, bias /
MAE / RMSE against the truth per component), ``sd_histogram.png`` and ``overview.png`` (the fused
cloud seen obliquely, coloured by temperature).
"""

from __future__ import annotations

import json
import os
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from ..progress import ProgressCallback, report, scaled
from .evaluation import evaluate_truth
from .survey import SurveyConfig, load_truth, simulate_survey

VARIANTS: tuple[dict[str, float | None], ...] = (
    {"max_incidence": None}, {"splat_scale": 1.0, "max_incidence": None}, {"splat_scale": 3.0},
    {"max_incidence": 60.0})
"""Further fusions of the same survey the report compares (the fusion's own defaults first)."""


def run_demo(out: str | os.PathLike[str], style: str = "campus", seed: int = 0,
             config: SurveyConfig | None = None, method: str = "zbuffer",
             max_distance: float | None = 0.3,
             progress: ProgressCallback | None = None) -> dict[str, Any]:
    """Run the demo into folder ``out``; returns the report (as written to report.json).

    ``out`` must be new or empty; a failed or cancelled run removes what it wrote and nothing
    else.
    """
    from ..atomic import claim_folder, output_run

    with output_run():
        out = claim_folder(out)
        return _run_demo(out, style, seed, config, method, max_distance, progress)


def _run_demo(out: Path, style: str, seed: int, config: SurveyConfig | None, method: str,
              max_distance: float | None, progress: ProgressCallback | None) -> dict[str, Any]:
    import thermogis

    from ..atomic import atomic_path

    cfg = config or SurveyConfig(style=style, seed=seed)
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    survey = simulate_survey(out / "survey", cfg, scaled(progress, 0.0, 0.8))
    timings["simulate_s"] = time.perf_counter() - t0
    report(progress, 0.8, "fusing")
    t1 = time.perf_counter()
    cloud = thermogis.read_cloud(survey.cloud_path)
    cameras = thermogis.read_cameras(survey.cameras_path)
    mesh = None
    if method == "ray":
        from ..cloud import read_mesh

        mesh = read_mesh(survey.mesh_path)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = thermogis.fuse(cloud, cameras, method=method, max_distance=max_distance,
                                progress=scaled(progress, 0.8, 0.92), mesh=mesh)
    timings["fuse_s"] = time.perf_counter() - t1
    truth = load_truth(survey.root)
    acc = evaluate_truth(result.mean, result.count, result.sd, truth["temperature"],
                         truth["component"])
    n_thermal = sum(1 for im in cameras.images if im.sensor == "thermal")
    summary = result.summary()
    doc: dict[str, Any] = {
        "format": "thermogis.demo", "version": 1,
        "survey": {"style": cfg.style, "seed": cfg.seed, "pattern": cfg.pattern,
                   "altitude_m": cfg.altitude, "camera_angle_deg": cfg.camera_angle,
                   "front_overlap": cfg.front_overlap, "side_overlap": cfg.side_overlap,
                   "faces": int(len(survey.district.triangles)),
                   "duration_s": float(survey.flight.times[-1])},
        "fusion": {"method": method, "max_distance_m": max_distance},
        "points": int(len(cloud)),
        "images": n_thermal,
        "coverage": summary["coverage"],
        "observed": summary["observed"],
        "single_observation": summary["single_observation"],
        "sd_points": summary["sd_points"],
        "sav": summary["sav"],
        "emd": summary["emd"],
        "accuracy": acc,
        "warnings": [str(w.message) for w in caught],
        "target": {"building_rmse_max": 0.5, "roof_coverage_min": 0.95,
                   "building_rmse": acc["building"]["rmse"],
                   "roof_coverage": acc["components"].get("roof", {}).get("coverage")},
    }
    doc["variants"] = _variants(cloud, cameras, method, max_distance, mesh, truth,
                                scaled(progress, 0.92, 0.95))
    doc["oracle"] = _oracle(survey.root, truth)
    report(progress, 0.95, "writing fused.laz")
    thermogis.write_cloud(out / "fused.laz", cloud, result,
                          summary={"software": "thermogis demo", **summary})
    report(progress, 0.96, "plotting")
    _plot_sd_histogram(out / "sd_histogram.png", result.sd, result.count)
    _plot_overview(out / "overview.png", cloud.xyz - cameras.offset, result.mean, result.count)
    timings["total_s"] = time.perf_counter() - t0
    doc["timings"] = timings
    with atomic_path(out / "report.json") as tmp:
        tmp.write_text(json.dumps(doc, indent=1, allow_nan=False) + "\n", encoding="utf-8")
    with atomic_path(out / "report.md") as tmp:
        tmp.write_text(_markdown(doc), encoding="utf-8")
    report(progress, 1.0, "done")
    return doc


def _variants(cloud: Any, cameras: Any, method: str, max_distance: float | None,
              mesh: Any, truth: dict[str, np.ndarray],
              progress: ProgressCallback | None) -> list[dict[str, Any]]:
    """Accuracy of the same survey fused with the parameters in :data:`VARIANTS`."""
    import thermogis

    out = []
    for i, kw in enumerate(VARIANTS):
        report(progress, i / len(VARIANTS), f"fusion variant {kw}")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            r = thermogis.fuse(cloud, cameras, method=method, max_distance=max_distance,
                               mesh=mesh, **kw)
        a = evaluate_truth(r.mean, r.count, r.sd, truth["temperature"], truth["component"])
        comp = a["components"]
        out.append({"parameters": kw, "sav": r.summary()["sav"],
                    "building_rmse": a["building"]["rmse"],
                    "building_coverage": a["building"]["coverage"],
                    **{f"{k}_{m}": comp.get(k, {}).get(m) for k in ("roof", "facade", "glazing")
                       for m in ("rmse", "coverage")}})
    return out


def _oracle(root: Path, truth: dict[str, np.ndarray]) -> dict[str, Any] | None:
    """Accuracy of the survey's oracle fusion (true poses, mesh visibility), if it was written."""
    path = root / "truth" / "oracle.npz"
    if not path.is_file():
        return None
    with np.load(path) as z:
        mean, count = z["mean"], z["count"]
    a = evaluate_truth(mean, count, np.zeros(len(mean)), truth["temperature"],
                       truth["component"])
    comp = a["components"]
    return {"building_rmse": a["building"]["rmse"], "building_coverage": a["building"]["coverage"],
            **{f"{k}_{m}": comp.get(k, {}).get(m) for k in ("roof", "facade", "glazing")
               for m in ("rmse", "coverage", "bias")}}


def _fmt(v: Any, digits: int = 3) -> str:
    if v is None:
        return "—"
    if isinstance(v, float):
        return f"{v:.{digits}f}"
    return str(v)


def _markdown(doc: dict[str, Any]) -> str:
    s, acc = doc["survey"], doc["accuracy"]
    lines = [
        "# thermogis demo",
        "",
        f"Simulated **{s['style']}** survey (seed {s['seed']}): {s['pattern']} path at "
        f"{s['altitude_m']:g} m, camera {s['camera_angle_deg']:g}° from the vertical, overlaps "
        f"{s['front_overlap']:.0%} / {s['side_overlap']:.0%}; fused with "
        f"`{doc['fusion']['method']}`, max distance {doc['fusion']['max_distance_m']} m.",
        "",
        "| | |", "|---|---|",
        f"| points | {doc['points']} |",
        f"| thermal images | {doc['images']} |",
        f"| coverage (seen ≥ 1) | {_fmt(doc['coverage'])} |",
        f"| points seen once | {doc['single_observation']} |",
        f"| points seen ≥ 2 times (N of SAV, EMD) | {doc['sd_points']} |",
        f"| SAV (K) | {_fmt(doc['sav'])} |",
        f"| EMD (K) | {_fmt(doc['emd'])} |",
        "",
        f"## Accuracy against the truth (points seen ≥ {acc['min_count']} times)",
        "",
        "| group | points | coverage | bias (°C) | MAE (°C) | RMSE (°C) | SAV (°C) |",
        "|---|---|---|---|---|---|---|",
    ]
    rows = [("all", acc["all"]), ("building envelope", acc["building"])]
    rows += sorted(acc["components"].items(), key=lambda kv: kv[1]["code"])
    for name, g in rows:
        lines.append(f"| {name} | {g['points']} | {_fmt(g['coverage'])} | {_fmt(g['bias'])} | "
                     f"{_fmt(g['mae'])} | {_fmt(g['rmse'])} | {_fmt(g['sav'])} |")
    t = doc["target"]
    ok = (t["building_rmse"] is not None and t["building_rmse"] <= t["building_rmse_max"]
          and t["roof_coverage"] is not None and t["roof_coverage"] >= t["roof_coverage_min"])
    lines += ["", f"Target (building RMSE ≤ {t['building_rmse_max']} °C, roof coverage ≥ "
              f"{t['roof_coverage_min']:.0%}): **{'met' if ok else 'not met'}** "
              f"(RMSE {_fmt(t['building_rmse'])} °C, roof coverage {_fmt(t['roof_coverage'])}).",
              ""]
    if doc.get("variants"):
        lines += ["## The same survey with other fusion parameters", "",
                  "| parameters | SAV | envelope RMSE | envelope coverage | roof RMSE "
                  "| roof coverage | facade RMSE | facade coverage | glazing RMSE |",
                  "|---|---|---|---|---|---|---|---|---|"]
        for v in doc["variants"]:
            p = ", ".join(f"{k}={'none' if val is None else f'{val:g}'}"
                          for k, val in v["parameters"].items())
            lines.append(
                f"| {p} | {_fmt(v['sav'])} | {_fmt(v['building_rmse'])} | "
                f"{_fmt(v['building_coverage'])} | {_fmt(v['roof_rmse'])} | "
                f"{_fmt(v['roof_coverage'])} | {_fmt(v['facade_rmse'])} | "
                f"{_fmt(v['facade_coverage'])} | {_fmt(v['glazing_rmse'])} |")
        o = doc.get("oracle")
        if o:
            lines.append(
                f"| oracle: true poses, mesh visibility | — | {_fmt(o['building_rmse'])} | "
                f"{_fmt(o['building_coverage'])} | {_fmt(o['roof_rmse'])} | "
                f"{_fmt(o['roof_coverage'])} | {_fmt(o['facade_rmse'])} | "
                f"{_fmt(o['facade_coverage'])} | {_fmt(o['glazing_rmse'])} |")
            lines += ["", "The oracle samples the same images at each point's true projection "
                      "where the mesh shows the point: what is left is the images' own error "
                      "(emissivity falloff at grazing views, blur, noise, drift, resolution)."]
        lines.append("")
    lines += ["![SD histogram](sd_histogram.png)", "", "![overview](overview.png)", ""]
    tm = doc.get("timings", {})
    if tm:
        lines.insert(-4, "")
        lines.insert(-4, "Timings: " + ", ".join(f"{k[:-2]} {v:.1f} s" for k, v in tm.items()))
    return "\n".join(lines) + "\n"


def _plot_sd_histogram(path: Path, sd: np.ndarray, count: np.ndarray) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..atomic import atomic_path
    from ..metrics import BIN, sd_histogram

    h = sd_histogram(sd, count)
    edges = np.arange(len(h)) * BIN
    fig, ax = plt.subplots(figsize=(7, 4), dpi=100)
    ax.bar(edges, h, width=BIN, align="edge", color="#c0392b")
    ax.set_xlim(0, max(min(edges[-1] + BIN, 3.0), 0.1))
    ax.set_xlabel("per-point SD of the observations (°C), bin 0.01")
    ax.set_ylabel("points")
    ax.set_title("SD histogram (points seen ≥ 2 times)")
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png")
    plt.close(fig)


def _plot_overview(path: Path, xyz: np.ndarray, mean: np.ndarray, count: np.ndarray,
                   width: int = 900, height: int = 600) -> None:
    """An oblique view of the fused cloud (z-buffered point splats), coloured by temperature."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..atomic import atomic_path
    from .flight import camera_rotation

    seen = count > 0
    p = xyz[seen]
    v = mean[seen]
    c = p.mean(axis=0)
    R = camera_rotation(30.0, 55.0)
    span = float(np.ptp(p[:, :2], axis=0).max())
    centre = c - R[2] * span * 1.1
    cam = (p - centre) @ R.T
    f = width * 0.95
    u = f * cam[:, 0] / cam[:, 2] + width / 2
    w = f * cam[:, 1] / cam[:, 2] + height / 2
    ok = (cam[:, 2] > 0) & (u >= 1) & (u < width - 2) & (w >= 1) & (w < height - 2)
    u, w, z, v = u[ok].astype(int), w[ok].astype(int), cam[ok, 2], v[ok]
    img = np.full((height, width), np.nan)
    depth = np.full((height, width), np.inf)
    order = np.argsort(-z)  # far to near: nearer points overwrite
    for du in (-1, 0, 1):
        for dv in (-1, 0, 1):
            uu, vv = u[order] + du, w[order] + dv
            closer = z[order] < depth[vv, uu] + 0.5
            img[vv[closer], uu[closer]] = v[order][closer]
            depth[vv[closer], uu[closer]] = np.minimum(depth[vv[closer], uu[closer]],
                                                       z[order][closer])
    lo, hi = np.nanpercentile(v, [1, 99])
    fig, ax = plt.subplots(figsize=(width / 100, height / 100 + 0.6), dpi=100)
    im = ax.imshow(img, cmap="inferno", vmin=lo, vmax=hi, interpolation="nearest")
    ax.set_axis_off()
    ax.set_title("fused cloud, thermal_mean (°C)")
    fig.colorbar(im, ax=ax, fraction=0.03, pad=0.01)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png")
    plt.close(fig)
