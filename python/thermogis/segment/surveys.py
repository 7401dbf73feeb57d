"""Small simulated surveys for training and testing segmentation models.

Each survey varies what a segmentation model must not depend on: the district style (campus,
city) and its layout seed, the season and time of day (outdoor air −10 … +12 °C, which moves
every surface temperature; the sun's direction, which moves the RGB shading), the flight
altitude (40 … 80 m) and the camera angle (0 … 45° off nadir). Overlaps and the cloud density
are low (only the images matter), RGB frames are 256 × 192 pixels (``rgb_scale`` 0.064).
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from ..progress import ProgressCallback, report, scaled
from ..simulate.survey import SurveyConfig, simulate_survey

RGB_SCALE = 0.064
"""4000 × 3000 scaled to 256 × 192 pixels."""


def training_config(index: int, seed: int = 0, rgb_scale: float = RGB_SCALE) -> SurveyConfig:
    """The ``index``-th varied survey configuration of series ``seed`` (deterministic)."""
    rng = np.random.default_rng([seed, 104729, index])
    az, el = math.radians(rng.uniform(0, 360)), math.radians(rng.uniform(10, 60))
    sun = (math.cos(el) * math.sin(az), math.cos(el) * math.cos(az), math.sin(el))
    return SurveyConfig(
        style=("campus", "city")[index % 2], seed=int(rng.integers(0, 10_000)),
        altitude=float(rng.uniform(40, 80)), camera_angle=float(rng.uniform(0, 45)),
        front_overlap=0.3, side_overlap=0.2, spacing=1.0, rgb_scale=rgb_scale,
        outdoor_c=float(rng.uniform(-10, 12)), sun=sun)


def write_training_surveys(out: str | os.PathLike[str], count: int, seed: int = 0,
                           rgb_scale: float = RGB_SCALE, first: int = 0,
                           progress: ProgressCallback | None = None) -> list[Path]:
    """Simulate surveys ``first … first+count-1`` of series ``seed`` into ``out/s<index>``
    (``out`` new or empty). Returns the survey folders."""
    from ..atomic import claim_folder

    root = claim_folder(out)
    paths = []
    for k in range(count):
        i = first + k
        report(progress, k / count, f"survey {k + 1}/{count}")
        p = root / f"s{i:03d}"
        simulate_survey(p, training_config(i, seed, rgb_scale),
                        progress=scaled(progress, k / count, (k + 1) / count))
        paths.append(p)
    report(progress, 1.0, f"{count} surveys written")
    return paths
