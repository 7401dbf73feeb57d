"""Concave outline and area of a planar point set (a Delaunay alpha shape).

Rule: the points, projected onto their plane, are triangulated (``scipy.spatial.Delaunay``);
triangles with an edge longer than ``edge_factor`` × the point spacing ``s`` are cut (they
bridge a gap, a hole or a concave notch rather than the surface). The surface is the union of
the kept triangles plus a strip of ``strip_factor`` × ``s`` along its boundary: the points
sample the surface, the outermost ones lie about half a spacing inside its true edge
(a grid of cell centres lies exactly s/2 inside). The outline is the longest boundary ring of
the kept triangles, ordered counter-clockwise in the plane's (u, v) frame, through the
outermost points.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class Outline:
    """The kept triangles' area and boundary of one planar point set."""

    area: float  # m², union of kept triangles + boundary strip
    triangle_area: float  # m², union of kept triangles alone
    perimeter: float  # m, all boundary rings
    ring: np.ndarray  # (R,) indices of the points on the outer ring, closed (first = last)


def concave_outline(uv: np.ndarray, spacing: float, edge_factor: float = 3.0,
                    strip_factor: float = 0.5) -> Outline:
    """The alpha-shape outline of points ``uv`` (M, 2, metres) with point spacing
    ``spacing`` (see the module docs)."""
    from scipy.spatial import Delaunay, QhullError

    empty = Outline(0.0, 0.0, 0.0, np.zeros(0, np.int64))
    if len(uv) < 3:
        return empty
    try:
        tri = Delaunay(uv).simplices
    except QhullError:  # all points on a line
        return empty
    p = uv[tri]  # (T, 3, 2)
    e = p[:, [1, 2, 0]] - p  # edges a→b, b→c, c→a
    length = np.hypot(e[..., 0], e[..., 1])
    keep = length.max(axis=1) <= edge_factor * spacing
    tri, e = tri[keep], e[keep]
    if len(tri) == 0:
        return empty
    cross = e[:, 0, 0] * e[:, 1, 1] - e[:, 0, 1] * e[:, 1, 0]
    tri = np.where((cross < 0)[:, None], tri[:, [0, 2, 1]], tri)  # counter-clockwise
    tri_area = float(0.5 * np.abs(cross).sum())
    a = tri.reshape(-1)
    b = tri[:, [1, 2, 0]].reshape(-1)
    # A boundary edge a→b has no twin b→a among the kept triangles.
    n = np.int64(len(uv))
    fwd = a.astype(np.int64) * n + b
    bwd = b.astype(np.int64) * n + a
    boundary = ~np.isin(fwd, bwd)
    ba, bb = a[boundary], b[boundary]
    perimeter = float(np.hypot(*(uv[bb] - uv[ba]).T).sum())
    ring = _longest_ring(ba, bb, uv)
    return Outline(area=tri_area + strip_factor * spacing * perimeter, triangle_area=tri_area,
                   perimeter=perimeter, ring=ring)


def _longest_ring(start: np.ndarray, end: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """The boundary ring (edges start→end) with the largest enclosed area, closed."""
    nxt: dict[int, list[int]] = {}
    for s, t in zip(start.tolist(), end.tolist(), strict=True):
        nxt.setdefault(s, []).append(t)
    best, best_area = np.zeros(0, np.int64), -np.inf
    while nxt:
        first = next(iter(nxt))
        ring = [first]
        cur = first
        while True:
            outs = nxt.get(cur)
            if not outs:
                break
            t = outs.pop()
            if not outs:
                del nxt[cur]
            ring.append(t)
            cur = t
            if cur == first:
                break
        if len(ring) < 4 or ring[-1] != first:
            continue
        r = np.asarray(ring, np.int64)
        x, y = uv[r, 0], uv[r, 1]
        area = 0.5 * float(np.sum(x[:-1] * y[1:] - x[1:] * y[:-1]))
        if area > best_area:
            best, best_area = r, area
    return best
