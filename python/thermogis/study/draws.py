"""The study's figures over many draws of the sensor's per-frame offsets.

A survey has only tens of frames, and the per-frame offsets of an uncooled camera (its drift walk,
the independent offset, the time-correlated one and the drift since the last correction: every
term of :meth:`SensorModel.drift` and :meth:`SensorModel.offsets`) are one value added to a whole
frame, after the optics and before the noise. So one draw of them moves an experiment's SAV by
more than the differences the seed's orderings compare (docs/study.md), and a study from one
draw ranks its experiments by chance.

An offset's effect is exact without rendering again: an observation moves by its frame's offset
whichever pixel it reads (``tests/test_simulate_errors.py`` checks it to 1 mK). Draw 0 is the
survey's own offsets (``truth/frames.csv``), so its figures are the study's single-run ones; draw
``d ≥ 1`` replaces them by a new draw from the stream ``[seed, d, 19, 1]``, the same for every
experiment of a study (paired draws). Every other error source keeps the survey's realisation.
"""

from __future__ import annotations

import csv
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .. import metrics
from ..observations import Observations
from ..simulate.sensor import SensorModel

REALISTIC_DRAWS = 64
"""Draws of the realistic preset's study by default: the SD of a mean of 64 is an eighth of one
draw's (0.5–1.1 K for quick surveys, docs/study.md)."""


def default_offset_draws(preset: str) -> int:
    """The study's offset draws unless given: :data:`REALISTIC_DRAWS` for the realistic preset
    (whose per-frame offsets make most of the SAV), else 1 (the single run)."""
    return REALISTIC_DRAWS if preset == "realistic" else 1


ORDERINGS: tuple[tuple[str, str, str], ...] = (
    ("35 m < 60 m", "E1", "E2"), ("30° < 45°", "E3", "E2"), ("grid < Y", "E3", "E4"),
    ("city < campus", "E5", "E2"))
"""Hou 2021's orderings of all buildings' SAV (every cell of its Tables 2–3) as (name, the
better experiment, the worse one)."""


def frame_offsets(survey_dir: Path,
                  obs: Observations) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The frames' times (s), each observation's frame (its row in ``truth/frames.csv``) and the
    offsets the survey rendered per frame (K)."""
    with open(survey_dir / "truth" / "frames.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    index = {r["id"]: i for i, r in enumerate(rows)}
    frame = np.array([index[i] for i in obs.image_ids], np.int64)[obs.image]
    times = np.array([float(r["time_s"]) for r in rows])
    offsets = np.array([float(r["drift_offset_k"]) for r in rows])
    return times, frame, offsets


def draw_offsets(noise: SensorModel, times: np.ndarray, seed: int, draw: int) -> np.ndarray:
    """One new draw of every per-frame offset of ``noise`` (K per frame)."""
    rng = np.random.default_rng([seed, draw, 19, 1])
    out = noise.drift(len(times), rng)
    if noise.has_offsets:
        out = out + noise.offsets(times, rng)
    return out


def offset_draws(obs: Observations, survey_dir: Path, noise: SensorModel, mask: np.ndarray,
                 truth: np.ndarray, thresholds: Sequence[float | None], draws: int,
                 seed: int) -> dict[str, Any]:
    """SAV and truth RMSE of the points ``mask`` per threshold over ``draws`` draws of the
    per-frame offsets: each draw's figures, their mean and SD over the draws. (Not EMD: at
    about 50 ms a histogram it would be most of the draws' time, and Hou 2021's orderings hold
    for SAV and EMD alike.) The statistics are the bincounts of
    :func:`thermogis.corrections.fuse_observations` without its other outputs (minimum,
    maximum, angles, EMD), which a draw does not need."""
    from .run import tkey

    times, frame, recorded = frame_offsets(survey_dir, obs)
    value = obs.value.astype(np.float64)
    base = value - recorded[frame]
    series = [value] + [base + draw_offsets(noise, times, seed, d)[frame]
                        for d in range(1, draws)]
    out: dict[str, Any] = {"draws": draws, "stream": [seed, "d", 19, 1], "thresholds": {}}
    for t in thresholds:
        keep = obs.within(t) & np.isfinite(value)
        p = obs.point[keep].astype(np.int64)
        n = np.bincount(p, minlength=obs.n_points)
        seen = n > 0
        use = mask & seen & np.isfinite(truth)
        count = n[mask]
        rows = []
        for v in series:
            x = v[keep]
            mu = np.bincount(p, x, obs.n_points) / np.maximum(n, 1)
            sd = np.sqrt(np.maximum(np.bincount(p, (x - mu[p]) ** 2, obs.n_points)
                                    / np.maximum(n, 1), 0.0))
            sd32 = np.where(seen, sd, np.nan).astype(np.float32)[mask]
            err = mu.astype(np.float32)[use] - truth[use]
            rows.append((metrics.sav(sd32, count),
                         float(np.sqrt(np.mean(err ** 2))) if err.size else float("nan")))
        a = np.array(rows)
        out["thresholds"][tkey(t)] = {
            "sav": a[:, 0].tolist(), "rmse": a[:, 1].tolist(),
            "sav_mean": float(a[:, 0].mean()), "sav_sd": float(a[:, 0].std()),
            "rmse_mean": float(a[:, 1].mean()), "rmse_sd": float(a[:, 1].std())}
    return out


def orderings(experiments: list[dict[str, Any]]) -> dict[str, Any]:
    """Hou 2021's orderings between the study's experiments with offset draws, per threshold:
    whether each holds in the single run (draw 0) and on the mean of the draws, and the share of
    draws in which it holds; and, per experiment, whether the mean SAV falls at each step of the
    threshold (from no threshold down to the tightest)."""
    by = {e["experiment"]["name"].split(" ")[0]: e["offset_draws"] for e in experiments
          if "offset_draws" in e}
    out: dict[str, Any] = {"pairs": {}, "threshold_steps": {}}
    for name, better, worse in ORDERINGS:
        if better not in by or worse not in by:
            continue
        b, w = by[better]["thresholds"], by[worse]["thresholds"]
        cells = {}
        for t in b:
            if t not in w:
                continue
            sb, sw = np.array(b[t]["sav"]), np.array(w[t]["sav"])
            k = min(len(sb), len(sw))
            cells[t] = {"single_run": bool(sb[0] < sw[0]),
                        "on_mean": bool(b[t]["sav_mean"] < w[t]["sav_mean"]),
                        "share_of_draws": float(np.mean(sb[:k] < sw[:k]))}
        out["pairs"][name] = {"better": better, "worse": worse, "thresholds": cells}
    for head, d in by.items():
        ts = sorted((t for t in d["thresholds"]), key=_loosest_first)
        steps = []
        for a, b in zip(ts, ts[1:], strict=False):
            ma, mb = d["thresholds"][a]["sav_mean"], d["thresholds"][b]["sav_mean"]
            steps.append({"from": a, "to": b, "falls": bool(mb < ma), "change_k": mb - ma})
        out["threshold_steps"][head] = steps
    return out


def _loosest_first(key: str) -> float:
    """Sort key: no threshold first, then from the widest to the tightest."""
    return -np.inf if key == "none" else -float(key)
