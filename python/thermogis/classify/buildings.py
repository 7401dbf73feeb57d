"""Buildings split at roof steps: one ``building_id`` per roof reachable over roof points.

A block of houses sharing walls is one connected component; where neighbouring roofs stand at
different heights, only a wall joins them. So the roof points of a block are linked over the
neighbour graph among themselves (roof and roof equipment, never through a facade), each large
enough group (``min_building_area`` of footprint) is a building, and every other point of the
block takes the building whose roof lies nearest in plan (0.5 m raster). Houses whose roofs
continue into each other at one height stay one building: geometry cannot see the party wall
under a continuous roof.
"""

from __future__ import annotations

import numpy as np

from ..classes import ROOF, ROOF_EQUIPMENT
from .features import Neighbourhoods, components
from .stats import cell_area

CELL = 0.5


def split_at_roof_steps(local: np.ndarray, nb: Neighbourhoods, building_id: np.ndarray,
                        cls: np.ndarray, link: float, min_area: float) -> np.ndarray:
    """``building_id`` renumbered 1…N by roof groups (by decreasing size; 0 stays 0)."""
    from scipy import ndimage

    in_building = building_id > 0
    if not in_building.any():
        return building_id
    roof = in_building & np.isin(cls, (ROOF, ROOF_EQUIPMENT))
    units = components(local, nb, roof, link)
    u = int(units.max())
    big = cell_area(units, local[:, :2], u, CELL) >= min_area
    big[0] = False
    keep = big[units]
    if not keep.any():
        return building_id
    # Nearest large roof group in plan, within the same block.
    lo = local[in_building, :2].min(axis=0)
    ij = np.floor((local[:, :2] - lo) / CELL).astype(np.int64)
    q = np.flatnonzero(in_building)
    shape = tuple(ij[q].max(axis=0) + 1)
    out = building_id.astype(np.int64).copy()
    for block in np.unique(building_id[keep]):
        grid = np.zeros(shape, np.int64)
        r = np.flatnonzero(keep & (building_id == block))
        grid[ij[r, 0], ij[r, 1]] = units[r]
        _, (ii, jj) = ndimage.distance_transform_edt(grid == 0, return_indices=True)
        m = q[building_id[q] == block]
        out[m] = grid[ii[ij[m, 0], ij[m, 1]], jj[ij[m, 0], ij[m, 1]]] + (1 << 32)
    # Blocks without a large roof group keep one id; renumber everything by size.
    labels, inverse, counts = np.unique(out[in_building], return_inverse=True,
                                        return_counts=True)
    order = np.argsort(-counts, kind="stable")
    rank = np.empty(len(labels), np.int64)
    rank[order] = np.arange(1, len(labels) + 1)
    result = np.zeros(len(building_id), np.uint32)
    result[in_building] = rank[inverse]
    return result
