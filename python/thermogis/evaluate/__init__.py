"""Fusion quality (DESIGN.md "Evaluation"): the seed's SD metrics per subgroup, ground-truth
errors, the threshold sweep from one projection, corrections (drift, weights, robust mean), the
seed's figures and the report."""

from __future__ import annotations

from .observations import Observations, observe
from .pointstats import (
    THRESHOLDS,
    corrected_fusion,
    corrected_values,
    drift_offsets,
    fuse_observations,
    sweep,
)
from .quality import evaluate_groups, sd_quality, subgroups, truth_errors
from .report import evaluate, evaluate_fused

__all__ = ["THRESHOLDS", "Observations", "corrected_fusion", "corrected_values",
           "drift_offsets", "evaluate", "evaluate_fused", "evaluate_groups", "fuse_observations",
           "observe", "sd_quality", "subgroups", "sweep", "truth_errors"]
