"""Voxel thinning that streams exactly: the first point (file order) of every occupied cell.

Cells are cubes of side ``spacing`` on a grid anchored at the CRS origin (cell index
``floor(x / spacing)`` per axis), so they do not depend on how the file is cut into chunks. A
sorted array of the cells already taken (8 bytes per kept point) carries over from chunk to
chunk: a point is kept when its cell is not taken yet, so chunked and whole conversions keep
the same points, and every kept point is an input point (nothing is averaged).
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError

BITS = 21
"""Bits per axis of a cell key (three axes in one int64): ±2^20 cells around the first point."""


class VoxelThinner:
    """Keeps one point per cell across successive chunks (see the module notes)."""

    def __init__(self, spacing: tuple[float, float, float]) -> None:
        self.spacing = np.asarray(spacing, dtype=np.float64)
        if not np.all(self.spacing > 0) or not np.all(np.isfinite(self.spacing)):
            raise InputError(f"the thinning spacing must be > 0, got {spacing}",
                             fix="give --thin a positive number of metres")
        self.origin: np.ndarray | None = None
        self.taken = np.empty(0, dtype=np.int64)

    def keys(self, xyz: np.ndarray) -> np.ndarray:
        """The int64 cell key of each point (N × 3 coordinates)."""
        cells = np.floor(xyz / self.spacing).astype(np.int64)
        if self.origin is None:
            self.origin = cells[0] - (1 << (BITS - 1))
        rel = cells - self.origin
        if rel.min() < 0 or rel.max() >= 1 << BITS:
            raise InputError(f"the cloud spans more than {1 << BITS} cells of the thinning "
                             "spacing along one axis",
                             fix="give --thin a larger spacing, or crop the cloud first")
        return (rel[:, 0] << (2 * BITS)) | (rel[:, 1] << BITS) | rel[:, 2]

    def keep(self, xyz: np.ndarray) -> np.ndarray:
        """Mask of the points of this chunk that are kept (the first in a cell not yet taken)."""
        mask = np.zeros(len(xyz), dtype=bool)
        if not len(xyz):
            return mask
        keys = self.keys(xyz)
        order = np.argsort(keys, kind="stable")  # stable: a cell's first point comes first
        ordered = keys[order]
        starts = np.ones(len(keys), dtype=bool)
        starts[1:] = ordered[1:] != ordered[:-1]
        cells, first = ordered[starts], order[starts]
        pos = np.searchsorted(self.taken, cells)
        taken = (pos < self.taken.size) & (self.taken[np.minimum(pos, self.taken.size - 1)]
                                           == cells) if self.taken.size else np.zeros(
                                               cells.size, dtype=bool)
        mask[first[~taken]] = True
        merged = np.concatenate([self.taken, cells[~taken]])  # disjoint: no duplicate
        merged.sort()
        self.taken = merged
        return mask
