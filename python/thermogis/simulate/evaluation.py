"""Fused results measured against the simulation's truth: coverage, bias, MAE, RMSE per component.

Errors are ``fused mean − true temperature`` over the points seen at least ``min_count`` times
(the accuracy figures); coverage is the share of points seen at least once.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..classes import class_name
from ..evaluate.quality import truth_errors
from .district import BUILDING_COMPONENTS


def _group(mean: np.ndarray, count: np.ndarray, sd: np.ndarray, truth: np.ndarray,
           sel: np.ndarray, min_count: int) -> dict[str, Any]:
    n = int(sel.sum())
    seen = sel & (count > 0)
    multi = sel & (count >= min_count)
    out: dict[str, Any] = {
        "points": n,
        "coverage": float(seen.sum() / n) if n else None,
        "seen_min_count": int(multi.sum()),
        "mean_count": float(count[sel].mean()) if n else None,
        "sav": float(np.nanmean(sd[sel & (count >= 2)])) if (sel & (count >= 2)).any() else None,
    }
    err = truth_errors(mean[sel], count[sel], truth[sel], min_count)
    out.update({k: err[k] for k in ("bias", "mae", "rmse", "p95_abs")})
    return out


def evaluate_truth(mean: np.ndarray, count: np.ndarray, sd: np.ndarray, truth: np.ndarray,
                   component: np.ndarray, min_count: int = 2) -> dict[str, Any]:
    """Accuracy of a fusion against the truth, overall, for the building envelope and per
    component.

    Parameters
    ----------
    mean, count, sd : the fused per-point mean (°C), observation count and SD
    truth : true temperature per point (°C)
    component : component code per point
    min_count : observations a point needs to count in bias / MAE / RMSE
    """
    mean = np.asarray(mean, np.float64)
    count = np.asarray(count)
    sd = np.asarray(sd, np.float64)
    truth = np.asarray(truth, np.float64)
    component = np.asarray(component)
    everything = np.ones(len(mean), bool)
    out: dict[str, Any] = {
        "min_count": min_count,
        "all": _group(mean, count, sd, truth, everything, min_count),
        "building": _group(mean, count, sd, truth, np.isin(component, BUILDING_COMPONENTS),
                           min_count),
        "components": {},
    }
    for c in np.unique(component):
        name = class_name(c)
        out["components"][name] = {"code": int(c), **_group(mean, count, sd, truth,
                                                             component == c, min_count)}
    return out
