"""Per-point statistics from observations: plain, weighted, robust, drift-corrected; the sweep.

All functions take :class:`~thermogis.evaluate.observations.Observations` and a mask of the
observations to use, and return a :class:`thermogis.fusion.FusionResult` so that everything
downstream (evaluation, LAS writing) sees the same thing as after :func:`thermogis.fuse`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from .. import metrics
from ..fusion import FusionResult
from .observations import Observations

THRESHOLDS: tuple[float | None, ...] = (0.1, 0.2, 0.3, 0.4, 0.5, None)
"""The seed's threshold sweep (m); None = no threshold."""


def _result(obs: Observations, sel: np.ndarray, mean: np.ndarray, sd: np.ndarray,
            count: np.ndarray, label: str, max_distance: float | None) -> FusionResult:
    n = obs.n_points
    p = obs.point[sel]
    seen = count > 0
    nan = np.where(seen, 1.0, np.nan)
    mn = np.full(n, np.inf)
    mx = np.full(n, -np.inf)
    np.minimum.at(mn, p, obs.value[sel])
    np.maximum.at(mx, p, obs.value[sel])
    c = np.maximum(count, 1)
    ang = np.bincount(p, np.degrees(np.arccos(np.clip(obs.cos_incidence[sel], 0, 1))), n) / c
    rng = np.bincount(p, obs.range[sel], n) / c
    per_image = np.bincount(obs.image[sel], minlength=len(obs.image_ids))
    sd32 = (sd * nan).astype(np.float32)
    return FusionResult(
        mean=(mean * nan).astype(np.float32), sd=sd32, count=count.astype(np.uint16),
        min=np.where(seen, mn, np.nan).astype(np.float32),
        max=np.where(seen, mx, np.nan).astype(np.float32),
        angle=(ang * nan).astype(np.float32), range=(rng * nan).astype(np.float32),
        sav=metrics.sav(sd32, count), emd=metrics.emd(sd32, count), method=label,
        max_distance=max_distance,
        observations_per_image={i: int(k) for i, k in zip(obs.image_ids, per_image, strict=True)})


def fuse_observations(obs: Observations, max_distance: float | None = 0.3, *,
                      values: np.ndarray | None = None, weights: np.ndarray | None = None,
                      robust: bool = False, label: str = "zbuffer") -> FusionResult:
    """Per-point mean and population SD of the observations within ``max_distance``.

    Parameters
    ----------
    values : replacement values per observation (e.g. drift-corrected); default ``obs.value``
    weights : per-observation weights (weighted mean and weighted population SD); zero drops
    robust : the point's value is the median of its observations instead of the mean (SD stays
        the spread about the mean, so SAV and EMD keep the seed's meaning)
    """
    sel = obs.within(max_distance)
    v = obs.value if values is None else np.asarray(values, np.float64)
    w = np.ones(len(obs)) if weights is None else np.asarray(weights, np.float64)
    sel = sel & (w > 0) & np.isfinite(v)
    n = obs.n_points
    p, vv, ww = obs.point[sel], v[sel], w[sel]
    count = np.bincount(p, minlength=n)
    sw = np.bincount(p, ww, n)
    ok = sw > 0
    den = np.where(ok, sw, 1.0)
    mean = np.bincount(p, ww * vv, n) / den
    var = np.bincount(p, ww * (vv - mean[p]) ** 2, n) / den
    sd = np.sqrt(np.maximum(var, 0.0))
    if robust:
        mean = np.where(count > 0, _median(p, vv, n), np.nan)
    return _result(obs, sel, np.where(count > 0, mean, np.nan), sd, count, label, max_distance)


def _median(p: np.ndarray, v: np.ndarray, n: int) -> np.ndarray:
    order = np.lexsort((v, p))
    ps, vs = p[order], v[order]
    count = np.bincount(ps, minlength=n)
    start = np.concatenate([[0], np.cumsum(count)[:-1]])
    out = np.full(n, np.nan)
    has = count > 0
    lo = start[has] + (count[has] - 1) // 2
    hi = start[has] + count[has] // 2
    out[has] = 0.5 * (vs[lo] + vs[hi])
    return out


def sweep(obs: Observations, thresholds: Sequence[float | None] = THRESHOLDS,
          **kwargs: object) -> dict[float | None, FusionResult]:
    """Fuse once (the observations), evaluate for each threshold: a mask per threshold."""
    return {t: fuse_observations(obs, t, **kwargs) for t in thresholds}  # type: ignore[arg-type]


def drift_offsets(obs: Observations, max_distance: float | None = 0.3, gain: bool = False,
                  iterations: int = 30, tol: float = 1e-5) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares per-image offset (and gain) from the 3D redundancy.

    Model: ``value = gain_j · T_i + offset_j + noise`` for point i seen in image j, solved by
    alternating least squares (block coordinate descent) over the points seen at least twice;
    gauge: mean offset 0 and mean gain 1 (the absolute level is not observable from redundancy).
    Returns ``(offset, gain)`` per image.
    """
    sel = obs.within(max_distance)
    count = np.bincount(obs.point[sel], minlength=obs.n_points)
    sel &= count[obs.point] >= 2
    p, j, v = obs.point[sel], obs.image[sel], obs.value[sel]
    m, n = len(obs.image_ids), obs.n_points
    off, g = np.zeros(m), np.ones(m)
    nj = np.maximum(np.bincount(j, minlength=m), 1)
    prev = math.inf
    for _ in range(iterations):
        t = np.bincount(p, g[j] * (v - off[j]), n) / np.maximum(np.bincount(p, g[j] ** 2, n),
                                                                 1e-12)
        tp = t[p]
        if gain:
            st, sv = np.bincount(j, tp, m), np.bincount(j, v, m)
            stt, stv = np.bincount(j, tp * tp, m), np.bincount(j, tp * v, m)
            den = nj * stt - st * st
            g = np.where(np.abs(den) > 1e-9, (nj * stv - st * sv) / np.where(den == 0, 1, den), 1.0)
            g /= g.mean()
        off = np.bincount(j, v - g[j] * tp, m) / nj
        off -= off.mean()
        r = float(np.mean((v - g[j] * tp - off[j]) ** 2)) if len(v) else 0.0
        if abs(prev - r) < tol * max(r, 1e-12):
            break
        prev = r
    return off, g


def corrected_values(obs: Observations, offset: np.ndarray, gain: np.ndarray) -> np.ndarray:
    """Observation values with the per-image offset and gain removed."""
    return (obs.value - offset[obs.image]) / gain[obs.image]


def corrected_fusion(obs: Observations, max_distance: float | None = 0.3, *, drift: bool = True,
                     incidence_weight: bool = True, robust: bool = True) -> FusionResult:
    """The corrections the study found best, together (issue 7 item 4).

    ``drift``: remove the per-image offsets estimated by :func:`drift_offsets`;
    ``incidence_weight``: weight each observation by the cosine of its incidence angle;
    ``robust``: the point's value is the (weighted observations') median.
    """
    values = None
    if drift:
        off, gain = drift_offsets(obs, max_distance)
        values = corrected_values(obs, off, gain)
    weights = obs.cos_incidence.astype(np.float64) if incidence_weight else None
    return fuse_observations(obs, max_distance, values=values, weights=weights, robust=robust,
                             label="zbuffer+corrections")
