"""Corrections of the fusion, on the core's single observations (:mod:`thermogis.observations`).

* ``emissivity``: each observation's reading is turned into the temperature of a surface whose
  emissivity falls at grazing angles as a dielectric's does (:mod:`thermogis.directional`: the
  reflected temperature the images were converted with and the surface's refractive index);
  without it an oblique view of a wall warmer than its surroundings reads colder.
* ``drift``: a per-image offset (uncooled microbolometers drift between flat-field corrections,
  REFERENCE.md §4) estimated from the 3D redundancy: each image's offset is the median of its
  observations' differences from the points' consensus (the median of the corrected values of
  each point seen at least twice), iterated to a fixed point; gauge: the median image has
  offset 0 (the absolute level is not observable from redundancy).
* ``cos-weight``: each observation weighs cos θ (θ = incidence angle): grazing views see less of
  the surface per pixel and a lower emissivity (REFERENCE.md §4.5).
* ``median``: the point's value is the (weighted, with ``cos-weight``) median of its
  observations instead of the mean; the SD stays the spread about the (weighted) mean so that
  SAV and EMD keep the seed's meaning.

Every function returns or takes arrays over the observations; :func:`fuse_observations` packs
per-point statistics into a :class:`thermogis.fusion.FusionResult`.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence

import numpy as np

from . import metrics
from .directional import DirectionalEmissivity
from .errors import InputError
from .fusion import FusionResult
from .observations import Observations

CORRECTIONS: tuple[str, ...] = ("emissivity", "drift", "cos-weight", "median")
"""The corrections :func:`thermogis.fuse` offers, in the order they are applied."""


def check(names: Sequence[str] | str | None, option: str = "corrections") -> tuple[str, ...]:
    """The corrections named (a sequence or a comma-separated string), in canonical order;
    an unknown name is an :class:`InputError` naming ``option`` and the valid values."""
    if names is None:
        return ()
    items = names.split(",") if isinstance(names, str) else list(names)
    items = [str(n).strip().lower() for n in items if str(n).strip()]
    unknown = [n for n in items if n not in CORRECTIONS]
    if unknown:
        raise InputError(f"{option}: unknown {', '.join(repr(n) for n in unknown)}",
                         fix=f"choose from {', '.join(CORRECTIONS)} (comma-separated)")
    return tuple(n for n in CORRECTIONS if n in items)


def grouped_median(group: np.ndarray, values: np.ndarray, n: int,
                   weights: np.ndarray | None = None) -> np.ndarray:
    """Per group ``0 … n-1``: the (weighted) median of its values (NaN for an empty group).

    Weighted median: the smallest value at which the cumulative weight (values sorted) reaches
    half the group's total; where it lands exactly on half, the mean of that value and the next,
    so that equal weights give the ordinary median. Weights must be > 0.
    """
    out = np.full(n, np.nan)
    if len(values) == 0:
        return out
    order = np.lexsort((values, group))
    g, v = group[order], np.asarray(values, np.float64)[order]
    w = np.ones(len(v)) if weights is None else np.asarray(weights, np.float64)[order]
    total = np.bincount(g, w, n)
    cum = np.cumsum(w)
    first = np.r_[True, g[1:] != g[:-1]]
    base = np.maximum.accumulate(np.where(first, cum - w, 0.0))  # weight before each group
    within = cum - base
    half = 0.5 * total[g]
    # ties within rounding: relative to the group's weight and to the running sum's magnitude
    eps = 1e-9 * total[g] + 1e-13 * cum
    reach = np.flatnonzero(within >= half - eps)
    gr = g[reach]
    k = reach[np.r_[True, gr[1:] != gr[:-1]]]  # first index per group reaching half
    tie = (np.abs(within[k] - half[k]) <= eps[k]) & (k + 1 < len(v))
    tie[tie] &= g[k[tie] + 1] == g[k[tie]]
    hi = np.where(tie, v[np.minimum(k + 1, len(v) - 1)], v[k])
    out[g[k]] = 0.5 * (v[k] + hi)
    return out


class GroupMedians:
    """The unweighted :func:`grouped_median` of many value arrays over one fixed grouping: the
    groups are laid out once, batched by size, so that each call only sorts within groups (an
    (groups × size) array per size) instead of sorting every value by group. The same values
    as :func:`grouped_median`, bit for bit, for finite values."""

    def __init__(self, group: np.ndarray, n: int) -> None:
        group = np.asarray(group, np.int64)
        order = np.argsort(group, kind="stable")
        size = np.bincount(group, minlength=n)
        start = np.cumsum(size) - size
        self.n = n
        self.batches: list[tuple[np.ndarray, np.ndarray]] = []
        for s in np.unique(size[size > 0]):
            members = np.flatnonzero(size == s)
            self.batches.append((members, order[start[members][:, None] + np.arange(s)]))

    def __call__(self, values: np.ndarray) -> np.ndarray:
        """Per group: the median of its ``values`` (NaN for an empty group)."""
        out = np.full(self.n, np.nan)
        v = np.asarray(values, np.float64)
        for members, rows in self.batches:
            x = np.sort(v[rows], axis=1)
            h = rows.shape[1] // 2
            out[members] = x[:, h] if rows.shape[1] % 2 else 0.5 * (x[:, h - 1] + x[:, h])
        return out


def cos_weights(obs: Observations) -> np.ndarray:
    """``cos-weight``: cos θ per observation (1 seen along the normal, 0.5 at 60°)."""
    return obs.cos_incidence


DRIFT_POINTS = 200_000
"""Points seen at least twice that the drift estimate uses at most (a fixed random sample of
them beyond): the offsets are per image, and a few thousand shared points per image fix each
to well under a millikelvin of the all-points estimate, while the iterated medians over every
point of a 10⁷-point cloud would take minutes."""


def drift_offsets(obs: Observations, max_distance: float | None = None, iterations: int = 60,
                  tol: float = 1e-4, max_points: int | None = DRIFT_POINTS) -> np.ndarray:
    """``drift``: robust per-image offsets (K) from the points seen at least twice.

    Iterates ``T_p = median_p(v − o_j)``, ``o_j = median_j(v − T_p)`` (then minus the median
    offset) until no offset moves by more than ``tol``. Images without such observations get 0.
    Beyond ``max_points`` such points, a fixed random sample of them is used (None: all).
    """
    m, n = len(obs.image_ids), obs.n_points
    sel = obs.within(max_distance) & np.isfinite(obs.value)
    count = np.bincount(obs.point[sel], minlength=n)
    shared = count >= 2
    if max_points is not None and shared.sum() > max_points:
        keep = np.flatnonzero(shared)
        shared[:] = False
        shared[np.random.default_rng(0).choice(keep, max_points, replace=False)] = True
    sel &= shared[obs.point]
    p, j = obs.point[sel].astype(np.int64), obs.image[sel].astype(np.int64)
    v = obs.value[sel].astype(np.float64)
    off = np.zeros(m)
    if len(v) == 0:
        return off
    has = np.bincount(j, minlength=m) > 0
    per_point, per_image = GroupMedians(p, n), GroupMedians(j, m)
    for _ in range(iterations):
        t = per_point(v - off[j])
        new = np.nan_to_num(per_image(v - t[p]))
        new[has] -= np.median(new[has])
        done = np.max(np.abs(new - off)) < tol
        off = new
        if done:
            break
    return off


def corrected_values(obs: Observations, offset: np.ndarray) -> np.ndarray:
    """Observation values with the per-image offset removed (float64)."""
    return obs.value.astype(np.float64) - offset[obs.image]


def fuse_observations(obs: Observations, max_distance: float | None = None, *,
                      values: np.ndarray | None = None, weights: np.ndarray | None = None,
                      robust: bool = False, label: str | None = None,
                      corrections: tuple[str, ...] = ()) -> FusionResult:
    """Per-point statistics of the observations within ``max_distance``.

    ``values`` replace the observations' values (e.g. drift-corrected); ``weights`` give the
    weighted mean and weighted population SD (zero drops an observation); ``robust``: the
    point's value is the (weighted) median. ``count`` is the number of observations used.
    """
    v = obs.value.astype(np.float64) if values is None else np.asarray(values, np.float64)
    w = np.ones(len(obs)) if weights is None else np.asarray(weights, np.float64)
    sel = obs.within(max_distance) & (w > 0) & np.isfinite(v)
    n = obs.n_points
    p, vv, ww = obs.point[sel].astype(np.int64), v[sel], w[sel]
    count = np.bincount(p, minlength=n)
    seen = count > 0
    den = np.where(seen, np.bincount(p, ww, n), 1.0)
    mean = np.bincount(p, ww * vv, n) / den
    sd = np.sqrt(np.maximum(np.bincount(p, ww * (vv - mean[p]) ** 2, n) / den, 0.0))
    if robust:
        mean = grouped_median(p, vv, n, ww)
    nan = np.where(seen, 1.0, np.nan)
    mn, mx = np.full(n, np.inf), np.full(n, -np.inf)
    np.minimum.at(mn, p, vv)
    np.maximum.at(mx, p, vv)
    c = np.maximum(count, 1)
    ang = np.bincount(p, obs.angle[sel].astype(np.float64), n) / c
    rng = np.bincount(p, obs.range[sel].astype(np.float64), n) / c
    per_image = np.bincount(obs.image[sel].astype(np.int64), minlength=len(obs.image_ids))
    sd32 = (sd * nan).astype(np.float32)
    # uint32 like the core's counts: the LAS writer clamps thermal_count to 65535 (uint16)
    count = count.astype(np.uint32)
    return FusionResult(
        mean=(mean * nan).astype(np.float32), sd=sd32, count=count,
        min=np.where(seen, mn, np.nan).astype(np.float32),
        max=np.where(seen, mx, np.nan).astype(np.float32),
        angle=(ang * nan).astype(np.float32), range=(rng * nan).astype(np.float32),
        sav=metrics.sav(sd32, count), emd=metrics.emd(sd32, count),
        method=label or obs.method, max_distance=max_distance,
        observations_per_image={i: int(k) for i, k in zip(obs.image_ids, per_image, strict=True)},
        corrections=corrections)


def directional_settings(names: Sequence[str], reflected_temperature: float | None,
                         refractive_index: float = 1.5) -> DirectionalEmissivity | None:
    """The emissivity correction's settings for the corrections ``names``, checked before the
    work (None without the correction); InputError when it lacks the reflected temperature."""
    if "emissivity" not in names:
        if reflected_temperature is not None:
            warnings.warn("the reflected temperature is used by the emissivity correction "
                          "only; add it to the corrections (--correct emissivity,…) or leave "
                          "the temperature out", stacklevel=3)
        return None
    if reflected_temperature is None:
        raise InputError("the emissivity correction needs the reflected temperature the images "
                         "were converted with",
                         fix="give it in °C (--reflected-temperature, e.g. -7; radiometric "
                             "JPEGs record it: thermogis thermal info)")
    return DirectionalEmissivity(float(reflected_temperature), float(refractive_index))


def apply(obs: Observations, names: Sequence[str] | str, max_distance: float | None = None,
          directional: DirectionalEmissivity | None = None) -> FusionResult:
    """The fusion of ``obs`` with the corrections ``names`` (see :data:`CORRECTIONS`);
    ``emissivity`` needs ``directional``, the conversion's settings."""
    chosen = check(names)
    values = None
    if "emissivity" in chosen:
        if directional is None:
            directional = directional_settings(chosen, None)  # raises: no settings
        assert directional is not None
        values = directional.true_temperature(obs.value, obs.cos_incidence)
    if "drift" in chosen:
        base = obs if values is None else obs.with_values(values)
        values = corrected_values(base, drift_offsets(base, max_distance))
    weights = cos_weights(obs) if "cos-weight" in chosen else None
    return fuse_observations(obs, max_distance, values=values, weights=weights,
                             robust="median" in chosen, corrections=chosen)
