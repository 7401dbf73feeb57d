"""The seed's figures, drawn with matplotlib (Agg): SD histograms stacked by subgroup, SD density
per subgroup with SAV lines (its Fig. 7), SAV and EMD against the threshold (its Fig. 10), and the
cloud coloured by SD (its Fig. 9)."""

from __future__ import annotations

import os
from collections.abc import Mapping
from typing import Any

import numpy as np

SD_MAX = 2.0
"""Upper end of the SD axis, K (the seed's histograms stop near 2 K)."""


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


def stacked_histogram(path: str | os.PathLike[str], sd: np.ndarray, count: np.ndarray,
                      groups: Mapping[str, np.ndarray], title: str = "",
                      bin_width: float = 0.01) -> None:
    """Frequency of the SD (bins of ``bin_width``) stacked by (disjoint) subgroups."""
    plt = _plt()
    edges = np.arange(0.0, SD_MAX + bin_width, bin_width)
    fig, ax = plt.subplots(figsize=(8, 4))
    data = [_multi(sd[m], count[m]) for m in groups.values()]
    ax.hist(data, bins=edges, stacked=True, label=list(groups), histtype="stepfilled")
    ax.set_xlabel("SD of the thermal observations per point (K)")
    ax.set_ylabel("points per 0.01 K")
    ax.set_title(title)
    ax.legend(fontsize=7)
    _save(fig, path)


def density_with_sav(path: str | os.PathLike[str], sd: np.ndarray, count: np.ndarray,
                     groups: Mapping[str, np.ndarray], title: str = "") -> None:
    """SD density per subgroup, a vertical line at each subgroup's SAV."""
    plt = _plt()
    edges = np.arange(0.0, SD_MAX + 0.02, 0.02)
    fig, ax = plt.subplots(figsize=(8, 4))
    for k, (name, m) in enumerate(groups.items()):
        s = _multi(sd[m], count[m])
        if s.size == 0:
            continue
        colour = f"C{k % 10}"
        ax.hist(s, bins=edges, density=True, histtype="step", color=colour, label=name)
        ax.axvline(float(s.mean()), color=colour, ls="--", lw=1)
    ax.set_xlabel("SD (K); dashed: SAV")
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
            ax.set_ylabel(("SAV", "EMD")[i] + " (K)")
    axes[0].legend(fontsize=7)
    fig.suptitle(title)
    _save(fig, path)


def cloud_by_sd(path: str | os.PathLike[str], xyz: np.ndarray, sd: np.ndarray,
                count: np.ndarray, title: str = "", max_points: int = 200_000) -> None:
    """An oblique view of the cloud coloured by SD (grey: fewer than two observations)."""
    plt = _plt()
    xyz = np.asarray(xyz, float)
    rng = np.random.default_rng(0)
    pick = rng.permutation(len(xyz))[:max_points]
    p, s, c = xyz[pick] - xyz.mean(axis=0), np.asarray(sd)[pick], np.asarray(count)[pick]
    # oblique view from the south, 35° down: screen x = east, screen y = north·sin + up·cos
    a = np.radians(35.0)
    u, v = p[:, 0], p[:, 1] * np.sin(a) + p[:, 2] * np.cos(a)
    depth = p[:, 1] * np.cos(a) - p[:, 2] * np.sin(a)
    order = np.argsort(-depth)
    u, v, s, c = u[order], v[order], s[order], c[order]
    fig, ax = plt.subplots(figsize=(9, 6))
    grey = c < 2
    ax.scatter(u[grey], v[grey], s=1.0, c="0.75", linewidths=0)
    sc = ax.scatter(u[~grey], v[~grey], s=1.0, c=s[~grey], cmap="turbo", vmin=0.0, vmax=1.0,
                    linewidths=0)
    fig.colorbar(sc, ax=ax, label="SD (K)")
    ax.set_aspect("equal")
    ax.set_axis_off()
    ax.set_title(title)
    _save(fig, path)
