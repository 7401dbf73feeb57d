"""The result of a classification: per-point codes, components, buildings, confidence."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..classes import class_name


@dataclass
class Classification:
    """Per-point classes of a cloud (DESIGN.md "Classes").

    ``classification`` holds the design codes, or the ASPRS-compatible codes when ``asprs``
    is true (building parts → 6, vehicles and ground equipment → 1); ``component`` always holds
    the fine code. ``building_id`` numbers the buildings 1…N (0 = not a building);
    ``class_confidence`` is 0…1.
    """

    classification: np.ndarray  # (N,) uint8
    component: np.ndarray  # (N,) uint8
    building_id: np.ndarray  # (N,) uint32
    class_confidence: np.ndarray  # (N,) float32
    method: str = "geometric"
    asprs: bool = False
    options: dict[str, Any] = field(default_factory=dict)
    details: dict[str, Any] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.classification)

    @property
    def n_buildings(self) -> int:
        """Number of buildings found."""
        return int(self.building_id.max()) if len(self.building_id) else 0

    def counts(self) -> dict[str, int]:
        """Points per fine class, by class name (classes with points only)."""
        codes, n = np.unique(self.component, return_counts=True)
        return {class_name(int(c)): int(k) for c, k in zip(codes, n, strict=True)}

    def summary(self) -> dict[str, Any]:
        """Numbers for reports and the LAS run summary."""
        return {
            "method": self.method,
            "asprs": self.asprs,
            "points": len(self),
            "buildings": self.n_buildings,
            "classes": self.counts(),
            "mean_confidence": float(self.class_confidence.mean()) if len(self) else None,
            "options": dict(self.options),
            **self.details,
        }


