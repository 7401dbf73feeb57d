"""Fusion quality per subgroup: Hou (2021)'s SD metrics and, with a truth, the errors.

The one module that computes every figure the reports show (``thermogis evaluate``, the demo,
the study), so that the same group of the same cloud reads the same everywhere. Which points:

* **points**: every point of the group; **seen ≥ 1** (coverage): points with a fused value;
* **SAV, EMD**: over the points seen ≥ 2 times (:data:`SD_MIN_COUNT`; one observation has no
  spread);
* **bias, MAE, RMSE** against a truth: over the points seen ≥ 1 time (:data:`ERROR_MIN_COUNT`),
  i.e. every point that carries a ``thermal_mean``.

Subgroups (DESIGN.md "Evaluation"):

* :data:`ALL`, every point;
* :data:`BUILDINGS`, every point of a building: the points with a building id ≥ 0 (from
  ``--groups`` or the truth), else the building classes (:data:`thermogis.classes.BUILDING_CODES`:
  envelope, roof equipment, building of unknown part);
* :data:`ENVELOPE`, the building envelope: roofs, facades and glazing only
  (:data:`ENVELOPE_CODES`, needs classes) — all buildings without their roof equipment; the
  demo's accuracy target is stated for it;
* ``building <id>`` per building id, and one group per class present.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import metrics
from ..classes import BUILDING_CODES, FACADE, GLAZING, ROOF, class_name

ALL = "all buildings with surroundings"
BUILDINGS = "all buildings"
ENVELOPE = "building envelope"
ENVELOPE_CODES: tuple[int, ...] = (ROOF, FACADE, GLAZING)
"""Classes of the building envelope (roofs, facades, glazing)."""
SD_MIN_COUNT = 2
"""Observations a point needs to count in SAV and EMD."""
ERROR_MIN_COUNT = 1
"""Observations a point needs to count in bias, MAE and RMSE (every point with a fused value)."""


def subgroups(n: int, building: np.ndarray | None = None,
              classification: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Masks of the subgroups (module docstring), in report order.

    Parameters
    ----------
    building : building id per point (< 0 = not a building); each id becomes "building <id>"
    classification : class code per point; each present class becomes a component subgroup
    """
    groups: dict[str, np.ndarray] = {ALL: np.ones(n, bool)}
    c = None if classification is None else np.asarray(classification)
    b = None if building is None else np.asarray(building)
    if b is not None:
        groups[BUILDINGS] = b >= 0
    elif c is not None:
        groups[BUILDINGS] = np.isin(c, BUILDING_CODES)
    if c is not None:
        groups[ENVELOPE] = np.isin(c, ENVELOPE_CODES)
    if b is not None:
        for i in np.unique(b[b >= 0]):
            groups[f"building {int(i)}"] = b == i
    if c is not None:
        for code in np.unique(c):
            groups[class_name(code)] = c == code
    return groups


def sd_quality(sd: np.ndarray, count: np.ndarray, readings: bool = True) -> dict[str, Any]:
    """Points, single-observation points, SAV, EMD (Rubner) and the other EMD readings."""
    count = np.asarray(count)
    out: dict[str, Any] = {
        "points": int(len(count)),
        "observed": int((count > 0).sum()),
        "multi": int((count >= 2).sum()),
        "single": int((count == 1).sum()),
        "coverage": float((count > 0).mean()) if len(count) else None,
        "sav": _num(metrics.sav(sd, count)),
    }
    if readings:
        r = metrics.emd_readings(sd, count)
        out["emd"] = _num(r["rubner"])
        out["emd_readings"] = {k: _num(v) for k, v in r.items()}
    else:
        out["emd"] = _num(metrics.emd(sd, count))
    return out


def truth_errors(mean: np.ndarray, count: np.ndarray, truth: np.ndarray,
                 min_count: int = ERROR_MIN_COUNT) -> dict[str, Any]:
    """Error of the fused mean against the true temperature over the points seen ≥ min_count.

    Returns bias, MAE, RMSE, percentiles of the error (5, 25, 50, 75, 95) and of |error| (95),
    and coverage (share of points seen at least once).
    """
    count = np.asarray(count)
    use = (count >= min_count) & np.isfinite(mean) & np.isfinite(truth)
    err = np.asarray(mean, np.float64)[use] - np.asarray(truth, np.float64)[use]
    out: dict[str, Any] = {"points": int(len(count)), "compared": int(use.sum()),
                           "coverage": float((count > 0).mean()) if len(count) else None}
    if err.size == 0:
        out.update({"bias": None, "mae": None, "rmse": None, "percentiles": None,
                    "p95_abs": None})
        return out
    pct = np.percentile(err, [5, 25, 50, 75, 95])
    out.update({"bias": float(err.mean()), "mae": float(np.abs(err).mean()),
                "rmse": float(np.sqrt((err ** 2).mean())),
                "percentiles": {f"p{q}": float(x) for q, x in zip((5, 25, 50, 75, 95), pct,
                                                                   strict=True)},
                "p95_abs": float(np.percentile(np.abs(err), 95))})
    return out


def evaluate_groups(sd: np.ndarray, count: np.ndarray, groups: dict[str, np.ndarray],
                    mean: np.ndarray | None = None, truth: np.ndarray | None = None,
                    readings: bool = True) -> dict[str, Any]:
    """:func:`sd_quality` (and :func:`truth_errors` when ``truth`` is given) per subgroup."""
    out: dict[str, Any] = {}
    for name, m in groups.items():
        g = sd_quality(sd[m], count[m], readings)
        if truth is not None and mean is not None:
            g["truth"] = truth_errors(mean[m], count[m], truth[m])
        out[name] = g
    return out


def _num(v: float | None) -> float | None:
    return None if v is None or not np.isfinite(v) else float(v)
