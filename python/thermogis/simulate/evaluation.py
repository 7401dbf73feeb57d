"""The demo's numbers, from the one evaluation module (:mod:`thermogis.evaluate.quality`).

The demo evaluates its fusion exactly as ``thermogis evaluate fused.laz --truth survey/`` does:
the same subgroups (per building from the truth, per class from the cloud), the same points
(SAV and EMD over the points seen ≥ 2 times, bias / MAE / RMSE over the points seen ≥ 1 time),
the same float32 precision as the written cloud. So both reports print the same figures.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..evaluate.quality import ENVELOPE, truth_errors
from ..evaluate.report import evaluate_fused

VARIANT_GROUPS: tuple[str, ...] = (ENVELOPE, "roof", "facade", "glazing")
"""The groups the demo's comparison of fusion parameters shows."""


def demo_groups(mean: np.ndarray, count: np.ndarray, sd: np.ndarray,
                classification: np.ndarray, truth: dict[str, np.ndarray],
                readings: bool = True) -> dict[str, Any]:
    """Per subgroup: points, coverage, SAV, EMD and the errors against the truth.

    Parameters
    ----------
    mean, count, sd : the fused per-point mean (°C), observation count and SD (K)
    classification : class code per point (the cloud's)
    truth : the survey's ``truth/points.npz`` (``temperature``, ``building``)
    """
    return evaluate_fused(sd, count, mean=mean, building=np.asarray(truth["building"], np.int64),
                          classification=classification, truth=truth["temperature"],
                          readings=readings)["groups"]


def variant_row(groups: dict[str, Any]) -> dict[str, Any]:
    """RMSE and coverage of :data:`VARIANT_GROUPS` (keys ``<group>_rmse``, ``<group>_coverage``)."""
    out: dict[str, Any] = {}
    for name in VARIANT_GROUPS:
        g = groups.get(name) or {}
        out[f"{name}_rmse"] = (g.get("truth") or {}).get("rmse")
        out[f"{name}_coverage"] = g.get("coverage")
    return out


def images_at_true_poses(mean: np.ndarray, count: np.ndarray, truth: dict[str, np.ndarray],
                         masks: dict[str, np.ndarray]) -> dict[str, Any]:
    """:func:`variant_row` of the simulator's own cross-check (``truth/oracle.npz``)."""
    out: dict[str, Any] = {}
    t = np.asarray(truth["temperature"], np.float64)
    m = np.asarray(mean, np.float32).astype(np.float64)
    c = np.asarray(count)
    for name in VARIANT_GROUPS:
        sel = masks[name]
        e = truth_errors(m[sel], c[sel], t[sel])
        out[f"{name}_rmse"], out[f"{name}_coverage"] = e["rmse"], e["coverage"]
    return out
