"""Ground and heights above it: a progressive morphological filter in the Rust core.

The filter (Zhang et al. 2003, see ``crates/fusion/src/ground.rs``) opens a raster of the
lowest point per cell with growing windows and keeps as terrain the cells that do not drop by
more than a slope-dependent threshold; a point is ground when it lies less than
``ground_threshold`` above that terrain. ``cloth-simulation-filter`` (PyPI) gives the same
ground on the simulated districts but ran at 0.2–0.9 M points/s alone here, below the whole
classifier's budget; the raster filter runs in a few hundredths of a second per million
points.
"""

from __future__ import annotations

import numpy as np


def heights_above_ground(xyz: np.ndarray, *, cell: float = 1.0, max_window: float = 40.0,
                         slope: float = 0.2, initial_threshold: float = 0.15,
                         max_threshold: float = 2.5) -> np.ndarray:
    """Height of every point (N, 3, local f64 coordinates, metres) above the filtered terrain.

    ``cell``: raster cell; ``max_window``: largest opening window (wider than the widest
    building); ``slope``: terrain rise per metre; ``initial_threshold``/``max_threshold``: the
    elevation thresholds dh0 and dh_max of the filter.
    """
    from .._fusion import ground_heights

    h, _terrain, _cells, _origin = ground_heights(
        np.ascontiguousarray(xyz, dtype=np.float64), cell=cell, max_window=max_window,
        slope=slope, initial_threshold=initial_threshold, max_threshold=max_threshold)
    return h
