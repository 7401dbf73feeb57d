"""The reports' figures, drawn with matplotlib (Agg), after Hou (2021): SD histograms stacked by
subgroup, SD density per subgroup with SAV lines (its Fig. 7), SAV and EMD against the threshold
(its Fig. 10), and plan maps of the cloud coloured by SD (its Fig. 9) or by temperature.

Axes are robust: the SD axis ends at the 99.5th percentile (the points beyond are counted in the
figure), map colour bars span the 2nd–98th percentile with extend arrows; maps carry a scale bar,
a grid-north arrow and the CRS.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from typing import Any

import numpy as np

SD_QUANTILE = 99.5
"""The SD axis ends at this percentile of the SD (points seen ≥ 2 times)."""
COLOUR_RANGE = (2.0, 98.0)
"""Percentiles a map's colour bar spans (values beyond: the extend arrows' colours)."""


def _plt():  # type: ignore[no-untyped-def]
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig: Any, path: str | os.PathLike[str]) -> None:
    """Lay out, write (110 dpi) and close a matplotlib figure."""
    from ..atomic import atomic_path

    fig.tight_layout()
    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=110, format="png")
    finally:
        _plt().close(fig)


def _multi(sd: np.ndarray, count: np.ndarray) -> np.ndarray:
    return np.asarray(sd, float)[(np.asarray(count) >= 2) & np.isfinite(sd)]


def sd_axis(sd: np.ndarray, count: np.ndarray, bin_width: float = 0.01) -> tuple[float, int]:
    """The SD axis' upper end (K, :data:`SD_QUANTILE`, whole bins) and the points beyond it."""
    s = _multi(sd, count)
    if s.size == 0:
        return 10 * bin_width, 0
    top = float(np.percentile(s, SD_QUANTILE))
    # the end of the bin that holds the percentile
    top = max((np.floor(top / bin_width + 1e-9) + 1) * bin_width, 10 * bin_width)
    return float(top), int((s >= top).sum())


def _beyond_note(ax: Any, top: float, beyond: int) -> None:
    if beyond:
        ax.text(0.99, 0.97, f"{beyond} points with SD ≥ {top:.2f} K not shown",
                transform=ax.transAxes, ha="right", va="top", fontsize=8)


def stacked_histogram(path: str | os.PathLike[str], sd: np.ndarray, count: np.ndarray,
                      groups: Mapping[str, np.ndarray], title: str = "",
                      bin_width: float = 0.01) -> None:
    """Frequency of the SD (bins of ``bin_width``) stacked by (disjoint) subgroups."""
    plt = _plt()
    top, beyond = sd_axis(sd, count, bin_width)
    edges = np.arange(0.0, top + bin_width / 2, bin_width)
    fig, ax = plt.subplots(figsize=(8, 4))
    data = [_multi(sd[m], count[m]) for m in groups.values()]
    ax.hist(data, bins=edges, stacked=True, label=list(groups), histtype="stepfilled")
    ax.set_xlim(0.0, top)
    _beyond_note(ax, top, beyond)
    ax.set_xlabel("SD of the thermal observations per point (K), points seen ≥ 2 times")
    ax.set_ylabel(f"points per {bin_width:g} K")
    ax.set_title(title)
    ax.legend(fontsize=7)
    _save(fig, path)


def density_with_sav(path: str | os.PathLike[str], sd: np.ndarray, count: np.ndarray,
                     groups: Mapping[str, np.ndarray], title: str = "") -> None:
    """SD density per subgroup, a vertical line at each subgroup's SAV."""
    plt = _plt()
    top, beyond = sd_axis(sd, count)
    edges = np.arange(0.0, top + 0.01, 0.02)
    fig, ax = plt.subplots(figsize=(8, 4))
    for k, (name, m) in enumerate(groups.items()):
        s = _multi(sd[m], count[m])
        if s.size == 0:
            continue
        colour = f"C{k % 10}"
        ax.hist(s, bins=edges, density=True, histtype="step", color=colour, label=name)
        ax.axvline(float(s.mean()), color=colour, ls="--", lw=1)
    ax.set_xlim(0.0, top)
    _beyond_note(ax, top, beyond)
    ax.set_xlabel("SD (K), points seen ≥ 2 times; dashed: SAV (all of the group's points)")
    ax.set_ylabel("density")
    ax.set_title(title)
    ax.legend(fontsize=7)
    _save(fig, path)


def threshold_curves(path: str | os.PathLike[str],
                     curves: Mapping[str, Mapping[float | None, tuple[float, float]]],
                     title: str = "") -> None:
    """SAV and EMD against the threshold, one line per experiment (None drawn as 'none')."""
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for name, byt in curves.items():
        ts = list(byt)
        x = np.arange(len(ts))
        for i, ax in enumerate(axes):
            ax.plot(x, [byt[t][i] for t in ts], "o-", label=name)
            ax.set_xticks(x, ["none" if t is None else f"{t:g}" for t in ts])
            ax.set_xlabel("threshold (m)")
            ax.set_ylabel(("SAV", "EMD")[i] + " (K), points seen ≥ 2 times")
    axes[0].legend(fontsize=7)
    fig.suptitle(title)
    _save(fig, path)


def cloud_by_sd(path: str | os.PathLike[str], xyz: np.ndarray, sd: np.ndarray,
                count: np.ndarray, title: str = "", crs: Any = None) -> None:
    """A plan map of the cloud coloured by SD (grey: seen fewer than two times)."""
    sd = np.where(np.asarray(count) >= 2, np.asarray(sd, float), np.nan)
    plan_map(path, xyz, sd, "SD of the observations (K)", title, crs=crs, cmap="turbo",
             from_zero=True)


def nice_length(span: float) -> float:
    """A round scale-bar length near a fifth of ``span`` (1, 2 or 5 × 10^k m)."""
    raw = max(span / 5.0, 1e-3)
    k = 10.0 ** np.floor(np.log10(raw))
    return float(max(m * k for m in (1.0, 2.0, 5.0) if m * k <= raw))


def crs_label(crs: Any) -> str:
    """'EPSG:25832 — ETRS89 / UTM zone 32N' (or the CRS's name; 'CRS unknown')."""
    if crs is None:
        return "CRS unknown"
    import pyproj

    c = pyproj.CRS.from_user_input(crs)
    code = c.to_epsg()
    return f"EPSG:{code} — {c.name}" if code else c.name


def plan_map(path: str | os.PathLike[str], xyz: np.ndarray, value: np.ndarray, label: str,
             title: str = "", *, crs: Any = None, cmap: str = "inferno",
             from_zero: bool = False, cells: int = 900) -> dict[str, float]:
    """A map seen from above: per cell the value of the highest point (grey: no value), axes in
    CRS coordinates, a scale bar, a grid-north arrow, the CRS, and a colour bar over the 2–98 %
    range of the values (from 0 when ``from_zero``) with extend arrows. Returns the colour
    range, the cell size and the scale bar's length (m)."""
    from mpl_toolkits.axes_grid1.anchored_artists import AnchoredSizeBar

    plt = _plt()
    xyz = np.asarray(xyz, np.float64)
    value = np.asarray(value, np.float64)
    lo_xy, hi_xy = xyz[:, :2].min(axis=0), xyz[:, :2].max(axis=0)
    span = hi_xy - lo_xy
    # cell size: ~4 points per cell on the footprint (few holes), at least span / cells
    cell = max(float(np.sqrt(span[0] * span[1] / max(len(xyz) / 4.0, 1.0))),
               float(span.max()) / cells, 1e-3)
    nx, ny = int(span[0] / cell) + 1, int(span[1] / cell) + 1
    ix = ((xyz[:, 0] - lo_xy[0]) / cell).astype(np.int64)
    iy = ((xyz[:, 1] - lo_xy[1]) / cell).astype(np.int64)
    order = np.argsort(xyz[:, 2], kind="stable")  # low to high: the highest point wins its cell
    img = np.full((ny, nx), np.nan)
    occupied = np.zeros((ny, nx), bool)
    img[iy[order], ix[order]] = value[order]
    occupied[iy, ix] = True
    finite = value[np.isfinite(value)]
    if finite.size:
        vlo, vhi = np.percentile(finite, COLOUR_RANGE)
        if from_zero:
            vlo = 0.0
        if vhi <= vlo:
            vhi = vlo + 1e-6
    else:
        vlo, vhi = 0.0, 1.0
    extent = (lo_xy[0], lo_xy[0] + nx * cell, lo_xy[1], lo_xy[1] + ny * cell)
    fig, ax = plt.subplots(figsize=(9, 7))
    ax.imshow(np.where(occupied & ~np.isfinite(img), 1.0, np.nan), cmap="Greys", vmin=0,
              vmax=4, origin="lower", extent=extent, interpolation="nearest")
    im = ax.imshow(img, cmap=cmap, vmin=vlo, vmax=vhi, origin="lower", extent=extent,
                   interpolation="nearest")
    fig.colorbar(im, ax=ax, label=label, extend="max" if from_zero else "both", shrink=0.8)
    ax.set_aspect("equal")
    ax.ticklabel_format(useOffset=False, style="plain")
    ax.set_xlabel("easting (m)")
    ax.set_ylabel("northing (m)")
    length = nice_length(float(span[0]))
    ax.add_artist(AnchoredSizeBar(ax.transData, length, f"{length:g} m", "lower left",
                                  pad=0.4, frameon=True, size_vertical=cell))
    from matplotlib.patches import Rectangle

    ax.add_patch(Rectangle((0.92, 0.80), 0.06, 0.18, transform=ax.transAxes, facecolor="white",
                           alpha=0.85, lw=0, zorder=5))
    ax.annotate("", xy=(0.95, 0.92), xytext=(0.95, 0.82), xycoords="axes fraction",
                arrowprops={"arrowstyle": "-|>", "color": "black", "lw": 2.0}, zorder=6)
    ax.text(0.95, 0.935, "N", transform=ax.transAxes, ha="center", va="bottom", fontsize=11,
            fontweight="bold", zorder=6)
    ax.text(0.01, 0.99, f"{crs_label(crs)}; arrow: grid north; grey: no value; white: no point",
            transform=ax.transAxes, ha="left", va="top", fontsize=8,
            bbox={"facecolor": "white", "alpha": 0.8, "lw": 0})
    ax.set_title(title)
    _save(fig, path)
    return {"vmin": float(vlo), "vmax": float(vhi), "cell_m": cell, "scale_bar_m": length}
