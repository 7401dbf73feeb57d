"""The reports' oblique 3-D pictures of a fused cloud: thermal mean, SD and (when the cloud is
classified) classes, each with a scale bar, a grid-north arrow, the CRS and the robust
(2nd–98th percentile) colour range. Drawn off-screen by :mod:`.render`; without pyvista (or
without an OpenGL it can use) the report gets a one-line note instead of the pictures.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import DependencyError
from ..progress import ProgressCallback, report
from .layers import DEFAULT_RANGE, ViewCloud, build_scene, has_classes

PICTURES = {"thermal_mean": "oblique_thermal_mean.png", "thermal_sd": "oblique_thermal_sd.png",
            "classification": "oblique_classes.png"}
"""Colouring → file name of each picture (the classes picture only for a classified cloud)."""
SIZE = (1280, 960)
TITLES = {"thermal_mean": "fused temperature (thermal_mean), colour range 2–98 %",
          "thermal_sd": "SD of the observations, points seen ≥ 2 times, colour range 2–98 %",
          "classification": "classes"}


def fused_view_cloud(xyz: np.ndarray, mean: np.ndarray, sd: np.ndarray, count: np.ndarray,
                     classification: np.ndarray | None, crs: Any) -> ViewCloud:
    """A fused cloud's arrays as a :class:`ViewCloud` (SD only where ≥ 2 observations)."""
    sd = np.where(np.asarray(count) >= 2, np.asarray(sd, np.float64), np.nan)
    return ViewCloud(np.asarray(xyz, np.float64),
                     {"thermal_mean": np.asarray(mean, np.float64), "thermal_sd": sd,
                      "thermal_count": np.asarray(count)}, classification, crs=crs)


def oblique_pictures(out: str | os.PathLike[str], cloud: ViewCloud, *,
                     size: tuple[int, int] = SIZE,
                     progress: ProgressCallback | None = None) -> tuple[list[str], str | None]:
    """Write the pictures of :data:`PICTURES` that apply into folder ``out``; returns the file
    names written and, when none could be drawn, the note saying why."""
    from . import render

    colours = [c for c in PICTURES if c != "classification" or has_classes(cloud.classification)]
    written: list[str] = []
    try:
        render.pyvista()
        for i, colour in enumerate(colours):
            report(progress, i / len(colours), f"3-D picture {colour}")
            scene = build_scene(cloud, colour, DEFAULT_RANGE)
            render.screenshot(scene, Path(out) / PICTURES[colour], size=size,
                              title=TITLES[colour])
            written.append(PICTURES[colour])
    except DependencyError as e:
        if written:
            raise
        return [], f"3-D pictures not drawn: {e.one_line()}"
    report(progress, 1.0, "3-D pictures done")
    return written, None
