"""The seed's fusion-quality metrics of the per-point SD distribution (DESIGN.md "Evaluation").

* SD histogram with 0.01 °C bins over the points with at least two observations;
* SAV, the mean SD over those points (the seed's Eq. 6);
* EMD (Rubner et al. 2000, unequal masses) between the SD histogram and the ideal histogram:
  all mass at SD = 0 plus a smoothing weight on every other bin (the seed's Eqs. 7–12), with
  the ground distance |i − j| · bin between bins; in kelvin, like the SD.

The smoothing. The seed gives every other bin one unit ("add-one"). One unit is a count, so its
share of the histogram's mass shrinks as the number of points N grows, and the same SD
distribution reads EMD 0.003 K with 50 points and 0.29 K with 200 000 (the ideal's smoothing
absorbs a sparse histogram almost for free). The default, ``smoothing="relative"``, gives the
other bins together :data:`SMOOTHING_SHARE` (1 %) of the histogram's mass, evenly: the ideal
then scales with N and EMD is a property of the distribution (with N ≫ the number of bins both
readings agree). ``smoothing="add-one"`` keeps the literal add-one reading.

EMD here is Rubner's: the optimal transport cost divided by the total flow (the smaller mass).
OpenCV's ``cv2.EMD`` finds the same flow but divides by the larger mass; the tests compare both.
Report N (the points seen at least twice) beside every SAV and EMD.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

BIN = 0.01
#: Share of the histogram's mass that the relative smoothing spreads over the ideal's other bins.
SMOOTHING_SHARE = 0.01
Smoothing = Literal["relative", "add-one"]
SMOOTHINGS: tuple[str, ...] = ("relative", "add-one")


def sd_histogram(sd: np.ndarray, count: np.ndarray, bin_width: float = BIN) -> np.ndarray:
    """Counts of SD per bin ``[k·bin, (k+1)·bin)`` over the points seen at least twice."""
    s = np.asarray(sd, dtype=np.float64)[(np.asarray(count) >= 2) & np.isfinite(sd)]
    if s.size == 0:
        return np.zeros(1, dtype=np.int64)
    idx = np.floor(s / bin_width + 1e-9).astype(np.int64)
    return np.bincount(idx, minlength=1)


def sav(sd: np.ndarray, count: np.ndarray) -> float:
    """Mean SD over the points with at least two observations (NaN when there are none)."""
    s = np.asarray(sd, dtype=np.float64)[(np.asarray(count) >= 2) & np.isfinite(sd)]
    return float(s.mean()) if s.size else float("nan")


def sd_points(count: np.ndarray, sd: np.ndarray | None = None) -> int:
    """N of SAV and EMD: the points seen at least twice (with a finite SD when ``sd`` is given)."""
    use = np.asarray(count) >= 2
    if sd is not None:
        use &= np.isfinite(np.asarray(sd))
    return int(use.sum())


def ideal_histogram(n_bins: int, mass: float, smoothing: Smoothing = "relative") -> np.ndarray:
    """The ideal: ``mass`` in bin 0, a smoothing weight on each other bin.

    ``"add-one"``: one unit per bin (add-one, the seed's literal reading); ``"relative"``:
    :data:`SMOOTHING_SHARE` · ``mass`` spread evenly over the other bins.
    """
    if smoothing == "add-one":
        q = np.ones(n_bins, dtype=np.float64)
    elif smoothing == "relative":
        q = np.full(n_bins, SMOOTHING_SHARE * mass / max(n_bins - 1, 1), dtype=np.float64)
    else:
        raise ValueError(f"unknown smoothing {smoothing!r}: use one of {', '.join(SMOOTHINGS)}")
    q[0] = mass
    return q


def emd_1d(p: np.ndarray, q: np.ndarray, bin_width: float = BIN) -> float:
    """Rubner's EMD between two histograms on the same bins, masses possibly unequal.

    The transportation problem on the line of bins, solved exactly: the smaller total mass is
    moved (each bin sends its weight and may receive up to the other histogram's weight) and
    EMD = total cost / total flow. With F_e the net flow from bin e to bin e + 1, bin i keeps
    a_i = p_i + F_(i−1) − F_i ∈ [0, q_i] and the cost is bin · Σ|F_e|; the minimum over the
    walk F is a dynamic programme over convex piecewise-linear functions of integer slopes
    (the "slope trick": each function kept as its two heaps of breakpoints), O(k log k) for
    k bins, where a linear-programming solver took about a second per histogram.
    """
    p = np.asarray(p, dtype=np.float64)
    q = np.asarray(q, dtype=np.float64)
    if p.shape != q.shape or p.ndim != 1:
        raise ValueError("histograms must be 1-D and of the same length")
    if p.sum() > q.sum():
        p, q = q, p  # move the smaller mass: the problem is symmetric
    total = p.sum()
    if total <= 0:
        return float("nan")
    if len(p) == 1:
        return 0.0
    return _line_transport_cost(p.tolist(), q.tolist()) * bin_width / float(total)


def _line_transport_cost(p: list[float], q: list[float]) -> float:
    """min Σ_e |F_e| over the walks F (F_(−1) = F_(k−1) = 0) with steps F_i − F_(i−1) in
    [p_i − q_i, p_i]: the cost, in bins, of moving all of ``p`` into the capacities ``q``.

    h_e(F), the least cost of F_0..F_e with F_e = F, is convex and piecewise linear:
    its minimum value, the breakpoints left of the minimum (a max-heap, each one a slope change
    of 1) and those right of it (a min-heap), each heap with a lazy shift. The start h = δ_0 is
    k + 1 breakpoints at 0 on each side (a slope steeper than any saving: exact). A step's
    window [lo, hi] shifts the left part by lo and the right part by hi; |F| adds a breakpoint
    at 0 to each side (Rockafellar's convex dynamic programming; e.g. the slope trick of
    competitive programming).
    """
    import heapq

    k = len(p)
    left = [0.0] * (k + 1)  # negated breakpoints (max-heap); a list of equal values is a heap
    right = [0.0] * (k + 1)
    shift_l = shift_r = 0.0
    low = 0.0  # the function's minimum value
    for e in range(k - 1):
        shift_l += p[e] - q[e]
        shift_r += p[e]
        # + max(0, F − 0)
        top = -left[0] + shift_l
        if top > 0.0:
            low += top
        moved = -heapq.heappushpop(left, shift_l) + shift_l  # push 0, pop the largest
        heapq.heappush(right, moved - shift_r)
        # + max(0, 0 − F)
        top = right[0] + shift_r
        if top < 0.0:
            low -= top
        moved = heapq.heappushpop(right, -shift_r) + shift_r  # push 0, pop the smallest
        heapq.heappush(left, -(moved - shift_l))
    shift_l += p[-1] - q[-1]  # the last bin's window, then the walk ends at F = 0
    shift_r += p[-1]
    bl = -np.asarray(left) + shift_l
    br = np.asarray(right) + shift_r
    return float(low + np.maximum(bl, 0.0).sum() + np.maximum(-br, 0.0).sum())


def emd(sd: np.ndarray, count: np.ndarray, bin_width: float = BIN, *,
        smoothing: Smoothing = "relative") -> float:
    """EMD (K) between the SD histogram and the ideal histogram (see the module docstring).

    Returns NaN when no point was seen twice. Example: ``emd(np.full(10, 0.035), np.full(10, 2))``
    is 0.0298 K (relative smoothing) and 0.024 K with ``smoothing="add-one"``.
    """
    h = sd_histogram(sd, count, bin_width)
    if h.sum() == 0:
        return float("nan")
    q = ideal_histogram(len(h), float(h.sum()), smoothing)
    return emd_1d(h.astype(np.float64), q, bin_width)


def emd_readings(sd: np.ndarray, count: np.ndarray, bin_width: float = BIN, *,
                 smoothing: Smoothing = "relative") -> dict[str, float]:
    """The EMD of the SD histogram against the ideal under several readings of the seed's Eqs. 7–12.

    * ``rubner`` — the equations as written (the default :func:`emd`): optimal cost / total flow,
      the total flow being the smaller mass;
    * ``larger_mass`` — cost / the larger mass (what ``cv2.EMD`` returns for unequal masses);
    * ``both_masses`` — cost / the sum of both masses (the histogram's plus the ideal's);
      for N points ≫ bins this is ≈ SAV / 2, the ratio found in every row of the seed's tables;
    * ``density`` — both histograms normalised to unit mass first (a plain Wasserstein-1, in
      closed form: the L1 distance of the cumulative histograms times the bin width);
    * ``add_one`` — Rubner's EMD against the seed's literal add-one ideal (depends on N).

    The first four use ``smoothing`` for the ideal.
    """
    h = sd_histogram(sd, count, bin_width).astype(np.float64)
    nan = float("nan")
    if h.sum() == 0:
        return {"rubner": nan, "larger_mass": nan, "both_masses": nan, "density": nan,
                "add_one": nan}
    q = ideal_histogram(len(h), float(h.sum()), smoothing)
    e = emd_1d(h, q, bin_width)
    cost = e * min(h.sum(), q.sum())
    return {"rubner": e, "larger_mass": cost / max(h.sum(), q.sum()),
            "both_masses": cost / (h.sum() + q.sum()),
            "density": float(np.abs(np.cumsum(h / h.sum() - q / q.sum())).sum() * bin_width),
            "add_one": e if smoothing == "add-one" else emd_1d(
                h, ideal_histogram(len(h), float(h.sum()), "add-one"), bin_width)}
