"""Hou (2021)'s five experiments under the realistic preset over several seeds: the study's
mean over offset draws, averaged again over the realisations of every other error source.

    python benchmarks/bench_study_seeds.py --out /tmp/seeds [--seeds 0,1,2,3,4] [--draws 64]
    python benchmarks/bench_study_seeds.py --reports /tmp/s0/report.json /tmp/s1/report.json

A study's offset draws (:mod:`thermogis.study.draws`) redraw only the per-frame offsets; the
registration homography, the capture lag, the lens error, the cloud's noise and every other
source keep the survey's realisation, which its seed sets. This runs
:func:`thermogis.study.run_study` (quick mode, the realistic preset) once per seed into
``--out/seed<N>`` (or reads the ``report.json`` of studies already run) and prints, per
experiment and threshold, the mean over the seeds of the draws' mean SAV of all buildings, its
SD over the seeds, its ratio to Hou 2021 and whether it is within ±30 %; then, for each of Hou
2021's orderings, in how many seeds it holds on the draws' mean and whether it holds on the
mean over the seeds. A simulation: a self-consistency check of the error model, not a
measurement of real flights.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np


def load(paths: list[Path]) -> list[dict[str, Any]]:
    """The studies' report.json documents (each with offset draws)."""
    docs = []
    for p in paths:
        doc = json.loads(p.read_text(encoding="utf-8"))
        if not any("offset_draws" in e for e in doc["experiments"]):
            raise SystemExit(f"{p}: a study without offset draws; run it with --offset-draws")
        docs.append(doc)
    return docs


def means(doc: dict[str, Any]) -> dict[str, dict[str, float]]:
    """Per experiment (E1…), per threshold key: the draws' mean SAV of all buildings."""
    return {e["experiment"]["name"].split(" ")[0]:
            {t: v["sav_mean"] for t, v in e["offset_draws"]["thresholds"].items()}
            for e in doc["experiments"] if "offset_draws" in e}


def main() -> None:
    from thermogis.study import SEED_EXPERIMENTS, run_study
    from thermogis.study.draws import ORDERINGS
    from thermogis.study.seed import seed_figures

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", type=Path, help="new or empty folder for the studies")
    ap.add_argument("--seeds", default="0,1,2,3,4")
    ap.add_argument("--draws", type=int, default=64)
    ap.add_argument("--reports", type=Path, nargs="+", help="report.json of studies already run")
    a = ap.parse_args()
    if a.reports:
        docs = load(a.reports)
    elif a.out:
        docs = []
        for s in (int(v) for v in a.seeds.split(",")):
            run_study(a.out / f"seed{s}", SEED_EXPERIMENTS, seed=s, quick=True,
                      keep_surveys=False, preset="realistic", offset_draws=a.draws)
            docs += load([a.out / f"seed{s}" / "report.json"])
    else:
        raise SystemExit("give --out (run the studies) or --reports (read them)")
    per_seed = [means(d) for d in docs]
    seeds = [d["seed"] for d in docs]
    names = {e["experiment"]["name"].split(" ")[0]: e["experiment"]["name"]
             for e in docs[0]["experiments"]}
    ts = list(next(iter(per_seed[0].values())))
    print(f"seeds {seeds}, {docs[0]['offset_draws']} offset draws each, quick mode, realistic "
          "preset; mean SAV of all buildings over the seeds (SD over the seeds) / Hou 2021 "
          "(ratio; * outside ±30 %), K\n")
    print("| experiment | " + " | ".join(ts) + " |")
    print("|---|" + "---|" * len(ts))
    avg: dict[str, dict[str, float]] = {}
    inside = total = 0
    for head, name in names.items():
        cells = []
        for t in ts:
            v = np.array([m[head][t] for m in per_seed])
            avg.setdefault(head, {})[t] = float(v.mean())
            ref = seed_figures(name, t)
            if ref is None:
                cells.append(f"{v.mean():.2f} ({v.std():.2f})")
                continue
            ratio = v.mean() / ref["sav"]
            ok = abs(ratio - 1) <= 0.3
            inside += ok
            total += 1
            cells.append(f"{v.mean():.2f} ({v.std():.2f}) / {ref['sav']:.2f} "
                         f"({ratio:.2f}{'' if ok else '*'})")
        print(f"| {name} | " + " | ".join(cells) + " |")
    print(f"\n{inside} of {total} cells within ±30 % of Hou 2021\n")
    print("| ordering | " + " | ".join(ts) + " |")
    print("|---|" + "---|" * len(ts))
    for label, better, worse in ORDERINGS:
        cells = []
        for t in ts:
            held = sum(m[better][t] < m[worse][t] for m in per_seed)
            on_avg = "yes" if avg[better][t] < avg[worse][t] else "no"
            cells.append(f"{on_avg} ({held}/{len(per_seed)})")
        print(f"| {label} | " + " | ".join(cells) + " |")
    print("\n(yes/no: on the mean over the seeds; in parentheses the seeds in which it holds on "
          "the draws' mean)")


if __name__ == "__main__":
    main()
