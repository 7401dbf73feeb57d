"""The study's report.md: the seed-style tables (subgroup × threshold, SAV and EMD), truth errors,
corrections, both fusion methods side by side and the recommendation."""

from __future__ import annotations

from typing import Any

from ..evaluate.quality import BUILDINGS
from ..evaluate.report import fmt
from .seed import seed_figures


def metric_table(doc: dict[str, Any], key: str, reading: str | None = None) -> list[str]:
    """Rows experiment × subgroup, columns thresholds, cells ``key`` (sav | emd | a reading).

    Each cell gives N, the points seen at least twice that the value is taken over, in brackets.
    """
    ts = doc["thresholds"]
    rows = ["| experiment | subgroup | " + " | ".join(f"{t} m" if t != "none" else "none"
                                                     for t in ts) + " |",
            "|---|---|" + "---|" * len(ts)]
    for e in doc["experiments"]:
        for g in e["sweep"][ts[0]]:
            cells = []
            for t in ts:
                q = e["sweep"][t][g]
                v = (q.get("emd_readings") or {}).get(reading) if reading else q.get(key)
                cells.append(f"{fmt(v)} ({q.get('multi', '–')})")
            rows.append(f"| {e['experiment']['name']} | {g} | " + " | ".join(cells) + " |")
    return rows


def side_by_side(doc: dict[str, Any]) -> list[str]:
    """Hou 2021's SAV and EMD of all buildings beside ours, plain and with every correction,
    per experiment and threshold (the seed's columns empty for experiments not its own)."""
    rows = ["| experiment | threshold | Hou 2021 SAV | Hou 2021 EMD | SAV | SAV / Hou | EMD | "
            "EMD both masses | RMSE | corrected SAV | corrected RMSE | N |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for e in doc["experiments"]:
        name = e["experiment"]["name"]
        for t in doc["thresholds"]:
            ref = seed_figures(name, t) or {}
            q = e["sweep"][t][BUILDINGS]
            c = e.get("corrected_sweep", {}).get(t, {})
            ratio = q["sav"] / ref["sav"] if ref and q["sav"] is not None else None
            rows.append(f"| {name} | {t} | {fmt(ref.get('sav'))} | {fmt(ref.get('emd'))} | "
                        f"{fmt(q['sav'])} | {fmt(ratio, 2)} | {fmt(q['emd'])} | "
                        f"{fmt((q.get('emd_readings') or {}).get('both_masses'))} | "
                        f"{fmt(q['truth']['rmse'])} | {fmt(c.get('sav'))} | "
                        f"{fmt(c.get('rmse'))} | {q.get('multi', '–')} |")
    return rows


def draws_table(doc: dict[str, Any]) -> list[str]:
    """All buildings' SAV and RMSE over the offset draws beside Hou 2021's SAV, per experiment
    and threshold; empty without draws."""
    if not any("offset_draws" in e for e in doc["experiments"]):
        return []
    rows = ["| experiment | threshold | Hou 2021 SAV | single run | mean of draws (SD) | "
            "mean / Hou | mean RMSE (SD) |", "|---|---|---|---|---|---|---|"]
    for e in doc["experiments"]:
        d = e.get("offset_draws")
        if d is None:
            continue
        for t, q in d["thresholds"].items():
            ref = seed_figures(e["experiment"]["name"], t) or {}
            ratio = q["sav_mean"] / ref["sav"] if ref else None
            rows.append(f"| {e['experiment']['name']} | {t} | {fmt(ref.get('sav'))} | "
                        f"{fmt(q['sav'][0])} | {fmt(q['sav_mean'])} ({fmt(q['sav_sd'])}) | "
                        f"{fmt(ratio, 2)} | {fmt(q['rmse_mean'])} ({fmt(q['rmse_sd'])}) |")
    return rows


def orderings_table(doc: dict[str, Any]) -> list[str]:
    """Hou 2021's orderings over the offset draws (single run, on the mean, share of draws) and
    the mean SAV's steps as the threshold tightens; empty without draws."""
    o = doc.get("orderings")
    if not o:
        return []
    ts = doc["thresholds"]
    rows = ["| ordering | " + " | ".join(ts) + " |", "|---|" + "---|" * len(ts)]
    for name, p in o["pairs"].items():
        cells = []
        for t in ts:
            c = p["thresholds"].get(t)
            cells.append("–" if c is None else
                         f"{'yes' if c['on_mean'] else 'no'} / "
                         f"{'yes' if c['single_run'] else 'no'} / {c['share_of_draws']:.2f}")
        rows.append(f"| {name} ({p['better']} < {p['worse']}) | " + " | ".join(cells) + " |")
    rows += ["", "| experiment | mean SAV change as the threshold tightens (K) |", "|---|---|"]
    for head, steps in o["threshold_steps"].items():
        rows.append(f"| {head} | " + ", ".join(
            f"{s['from']} → {s['to']}: {s['change_k']:+.3f}" + ("" if s["falls"] else " (rises)")
            for s in steps) + " |")
    return rows


def study_tables(doc: dict[str, Any]) -> dict[str, list[str]]:
    """All tables of the study as markdown row lists."""
    t1 = ["| experiment | district | angle | path | altitude | overlap | images | points | "
          "flight (min) |", "|---|---|---|---|---|---|---|---|---|"]
    for e in doc["experiments"]:
        x = e["experiment"]
        t1.append(f"| {x['name']} | {x['style']} | {x['camera_angle_deg']:g}° | {x['pattern']} | "
                  f"{x['altitude_m']:g} m | {x['front_overlap']:g}/{x['side_overlap']:g} | "
                  f"{e['images']} | {e['points']} | {e['flight_min']:.1f} |")
    ts = doc["thresholds"]
    tr = ["| experiment | threshold | bias (K) | MAE (K) | RMSE (K) | p5 (K) | p95 (K) | coverage "
          "| SAV (K) | EMD (K) | N |",
          "|---|---|---|---|---|---|---|---|---|---|---|"]
    for e in doc["experiments"]:
        for t in ts:
            q = e["sweep"][t][BUILDINGS]
            x = q["truth"]
            p = x.get("percentiles") or {}
            tr.append(f"| {e['experiment']['name']} | {t} | {fmt(x['bias'])} | {fmt(x['mae'])} | "
                      f"{fmt(x['rmse'])} | {fmt(p.get('p5'))} | {fmt(p.get('p95'))} | "
                      f"{fmt(x['coverage'])} | {fmt(q['sav'])} | {fmt(q['emd'])} | "
                      f"{q.get('multi', '–')} |")
    names = list(doc["experiments"][0]["corrections"]["variants"]) if doc["experiments"] else []
    co = ["| correction | " + " | ".join(e["experiment"]["name"] for e in doc["experiments"])
          + " |", "|---|" + "---|" * len(doc["experiments"])]
    for n in names:
        cells = []
        for e in doc["experiments"]:
            v = e["corrections"]["variants"][n][BUILDINGS]
            cells.append(f"{fmt(v['rmse'])} / {fmt(v['bias'])}")
        co.append(f"| {n} | " + " | ".join(cells) + " |")
    me = ["| experiment | method | observations | building RMSE (K) | bias (K) | coverage | "
          "SAV (K) (N) | corrected RMSE (K) |", "|---|---|---|---|---|---|---|---|"]
    t0 = f"{doc['default_threshold_m']:g}"
    for e in doc["experiments"]:
        for m, part in [(e.get("method", "zbuffer"), e), *e.get("methods", {}).items()]:
            q = part["sweep"].get(t0, {}).get(BUILDINGS)
            if q is None:
                continue
            c = part["corrections"]["variants"]["drift offset + cos θ + median"][BUILDINGS]
            me.append(f"| {e['experiment']['name']} | {m} | {part['observations']} | "
                      f"{fmt(q['truth']['rmse'])} | {fmt(q['truth']['bias'])} | "
                      f"{fmt(q['truth']['coverage'])} | {fmt(q['sav'])} ({q.get('multi', '–')}) | "
                      f"{fmt(c['rmse'])} |")
    rec = doc["recommendation"]
    rc = ["| experiment | district | building RMSE (K) | corrected RMSE (K) | flight (min) | "
          "RMSE × min |", "|---|---|---|---|---|---|"]
    for r in rec["rows"]:
        rc.append(f"| {r['experiment']} | {r['district']} | {fmt(r['rmse_k'])} | "
                  f"{fmt(r.get('corrected_rmse_k'))} | {r['flight_min']:.1f} | "
                  f"{fmt(r['rmse_x_min'], 2)} |")
    for style, d in rec["districts"].items():
        rc += ["", f"{style}: lowest error **{d['lowest_error']}**; lowest error per flight "
                   f"minute **{d['lowest_error_per_minute']}**."]
        if "lowest_error_corrected" in d:
            rc[-1] += (f" With every correction: lowest error **{d['lowest_error_corrected']}**;"
                       f" per flight minute **{d['lowest_error_per_minute_corrected']}**.")
    dr = ["| experiment | true drift SD (K) | estimate residual RMS (K) | correlation |",
          "|---|---|---|---|"]
    for e in doc["experiments"]:
        x = e["corrections"]["drift_estimate"]
        dr.append(f"| {e['experiment']['name']} | {fmt(x['true_sd_k'])} | "
                  f"{fmt(x['residual_rms_k'])} | {fmt(x['correlation'], 2)} |")
    return {"experiments": t1, "sav": metric_table(doc, "sav"), "emd": metric_table(doc, "emd"),
            "emd_both": metric_table(doc, "emd", "both_masses"),
            "emd_add_one": metric_table(doc, "emd", "add_one"), "truth": tr,
            "corrections": co, "drift": dr, "methods": me, "recommendation": rc,
            "seed": side_by_side(doc), "draws": draws_table(doc),
            "orderings": orderings_table(doc)}


def markdown(doc: dict[str, Any]) -> str:
    """report.md of the study."""
    t = study_tables(doc)
    lines = [
        "# Flight-configuration study" + (" (quick)" if doc["quick"] else ""), "",
        f"Seed {doc['seed']}; sensor drift {'on' if doc['drift'] else 'off'}; "
        f"default threshold {doc['default_threshold_m']} m. SAV = mean per-point SD over the "
        "points seen at least twice (N, in brackets); EMD = Rubner's EMD (Hou 2021, Eqs. 7–12) "
        "to the ideal histogram, whose smoothing is 1 % of the histogram's mass (Hou 2021's "
        "add-one unit per bin made EMD depend on N); 'EMD, both masses' = the same optimal cost "
        "divided by the sum of both histograms' masses, the reading that reproduces Hou 2021's "
        "EMD ≈ SAV/2. SAV and EMD in K.", "",
        "## Table 1 — experiments", "", *t["experiments"], "",
        "## Table 2 — SAV (K) per subgroup and threshold", "", *t["sav"], "",
        "## Table 3 — EMD (K) per subgroup and threshold", "", *t["emd"], "",
        "## Table 3b — EMD, both-masses reading (K)", "", *t["emd_both"], "",
        "## Table 3c — EMD, the literal add-one reading (K; depends on N)", "",
        *t["emd_add_one"], "",
        "## Errors against the truth (all buildings; fused mean − true, K)", "", *t["truth"], "",
        f"## Corrections at {doc['default_threshold_m']} m: building RMSE / bias (K)", "",
        *t["corrections"], "",
        "Per-image drift offsets estimated from the 3D redundancy against the simulator's drift:",
        "", *t["drift"], "",
        f"## Methods at {doc['default_threshold_m']} m (the product's core and defaults; "
        "corrected = drift offset + cos θ + median)", "", *t["methods"], "",
        "## Hou 2021 vs thermogis (all buildings, K)", "",
        f"Preset {doc.get('preset', 'default')}; Hou 2021's Tables 2 and 3 beside the same "
        "experiment and threshold; ours with the product's default fusion (z-buffer) plain and "
        "with every correction (directional emissivity, drift offset, cos θ weight, median; the "
        "incidence limit is the fusion's default); RMSE = fused mean − true surface "
        "temperature, which Hou 2021 could not measure. A simulation: a self-consistency check.",
        "", *t["seed"], "", *_draws_section(doc, t),
        "## Recommendation", "", *t["recommendation"], "",
        "![SAV and EMD against the threshold](sav_emd_threshold.png)", ""]
    for e in doc["experiments"]:
        lines += [f"### {e['experiment']['name']}", "", *[f"![{f}]({f})" for f in e["figures"]],
                  ""]
    return "\n".join(lines)


def _draws_section(doc: dict[str, Any], t: dict[str, list[str]]) -> list[str]:
    """The report's section on the offset draws (none without them)."""
    if not t["draws"]:
        return []
    n = doc.get("offset_draws")
    return [f"## Over {n} draws of the per-frame offsets (all buildings, K)", "",
            "One survey has tens of frames, so one draw of the uncooled camera's per-frame "
            "offsets moves an experiment's SAV by more than the differences Hou 2021's orderings "
            "compare. Draw 0 is the survey's own (the single run above); the others replace "
            "the offsets by new draws, paired across the experiments (exact: an offset moves "
            "every observation of its frame by itself); every other error source keeps the "
            "survey's realisation.", "", *t["draws"], "",
            "Hou 2021's orderings: holds on the mean / in the single run / share of the draws "
            "in which it holds.", "", *t["orderings"], ""]
