"""Per-point neighbourhood features from the Rust core (k nearest neighbours, PCA).

See ``crates/fusion/src/features.rs``: normal (nz ≥ 0), linearity, planarity and scattering
from the covariance eigenvalues, the neighbour ids (kept for components and smoothing) and the
neighbourhood radius (distance to the k-th neighbour).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class Neighbourhoods:
    """The features of every point and its ``k`` nearest neighbours (itself first)."""

    neighbours: np.ndarray  # (N, k) uint32
    radius: np.ndarray  # (N,) float32, m
    normal: np.ndarray  # (N, 3) float32
    linearity: np.ndarray  # (N,) float32
    planarity: np.ndarray  # (N,) float32
    scattering: np.ndarray  # (N,) float32

    @property
    def k(self) -> int:
        """Neighbours per point."""
        return int(self.neighbours.shape[1])

    @property
    def area(self) -> np.ndarray:
        """Surface each point stands for, m² (π r² / k: the disc of its neighbourhood)."""
        return (np.pi * self.radius.astype(np.float64) ** 2 / self.k).astype(np.float64)


def neighbourhoods(xyz: np.ndarray, k: int = 16) -> Neighbourhoods:
    """Features of the points (N, 3, local f64 coordinates) over their ``k`` nearest."""
    from .._fusion import local_features

    d = local_features(np.ascontiguousarray(xyz, dtype=np.float64), k)
    return Neighbourhoods(**d)


def components(xyz: np.ndarray, nb: Neighbourhoods, selected: np.ndarray,
               max_distance: float, max_angle: float | None = None) -> np.ndarray:
    """Connected components (labels 1…C by decreasing size, 0 = not selected) of the
    ``selected`` points over the neighbour graph; with ``max_angle`` (degrees) only points
    whose normals agree are linked (region growing of smooth surfaces)."""
    from .._fusion import connected_components

    normals = None if max_angle is None else nb.normal
    return connected_components(np.ascontiguousarray(xyz, dtype=np.float64), nb.neighbours,
                                np.ascontiguousarray(selected, dtype=bool), float(max_distance),
                                normals=normals, max_angle=max_angle)
