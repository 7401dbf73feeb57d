"""Planar roof and facade surfaces of each building of a classified cloud.

Steps (neighbourhoods and region growing in the Rust core, the rest vectorised NumPy):

1. the envelope points (ROOF → roof; FACADE and GLAZING → facade; ROOF_EQUIPMENT and the
   rest excluded) of every building get k-nearest-neighbour normals (``local_features``)
   unless normals are given;
2. regions grow over smooth points (scattering below ``smooth_scattering``) whose normals
   agree within ``max_angle`` (``connected_components``); a region is split by building and
   kind;
3. each region gets a robust plane: a least-squares fit, then a refit on the points within
   ``inlier_sigmas`` robust sigmas (1.4826 × the median absolute distance, at least
   ``min_tolerance``) of the first plane;
4. regions below ``min_points`` points or ``min_area`` m² are dissolved; adjacent regions of
   one building and kind whose planes agree (normals within ``merge_angle``, each centroid
   within ``merge_distance`` of the other's plane) merge;
5. points left over (edges, folds, dissolved regions) join, in ``snap_rounds`` passes, the
   plane of a neighbour's surface (same building and kind) nearest to them when it passes
   within ``snap_distance``; coplanar regions they connect merge (as in 4);
6. planes are refitted; the outline and area come from :mod:`.outline`; the normal is
   oriented outwards (roofs up; a facade away from its building's roof: the side where
   fewer of the building's roof points lie within ``interior_band`` horizontally, along the
   wall's extent, no more than ``roof_drop`` below the wall's top there (a lower
   neighbour's roof meeting the wall does not count); away from the building's centroid
   when no such roof is near); azimuth
   0 = north = +y, clockwise (``None`` below ``flat_tilt`` degrees of tilt), tilt 0 =
   horizontal, 90 = vertical. Surfaces still below ``min_area`` are dropped.

Coordinates are shifted to a local origin (and scaled to metres by ``metres_per_unit``, see
:mod:`thermogis.units`) before any fit; outlines come back in the input's CRS coordinates.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..classes import FACADE, GLAZING, ROOF
from ..classify.features import Neighbourhoods, components, neighbourhoods
from ..classify.geometric import LINK_FACTOR
from ..classify.stats import per_label_median, per_label_sum
from ..errors import InputError
from .outline import concave_outline

ROOF_KIND, FACADE_KIND = 1, 2
KIND_NAMES = {ROOF_KIND: "roof", FACADE_KIND: "facade"}


@dataclass(frozen=True)
class SurfaceOptions:
    """Tuning of :func:`segment_surfaces` (metres, m², degrees)."""

    k: int = 16
    link_distance: float | None = None
    max_angle: float = 10.0
    smooth_scattering: float = 0.01
    inlier_sigmas: float = 3.0
    min_tolerance: float = 0.02
    min_points: int = 30
    min_area: float = 1.0
    merge_angle: float = 5.0
    merge_distance: float = 0.15
    snap_distance: float = 0.1
    snap_rounds: int = 3
    edge_factor: float = 3.0
    strip_factor: float = 0.5
    flat_tilt: float = 5.0
    interior_band: float = 3.0
    roof_drop: float = 0.5
    metres_per_unit: float = 1.0


@dataclass
class Surface:
    """One planar surface of a building."""

    surface_id: int
    building_id: int
    kind: str  # "roof" | "facade"
    normal: np.ndarray  # (3,) unit, outward
    centroid: np.ndarray  # (3,) CRS coordinates
    area_m2: float
    outline: np.ndarray  # (R, 3) CRS coordinates, closed ring (first = last)
    azimuth_deg: float | None
    tilt_deg: float
    n_points: int
    glazing_share: float


@dataclass
class Surfaces:
    """The surfaces and the surface of every point (0 = none)."""

    surface_id: np.ndarray  # (N,) uint32
    surfaces: list[Surface] = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.surfaces)


def segment_surfaces(xyz: np.ndarray, classification: np.ndarray, building_id: np.ndarray,
                     normals: np.ndarray | None = None,
                     options: SurfaceOptions | None = None) -> Surfaces:
    """Segment each building's roof and facade points into planar surfaces (module docs).

    Parameters
    ----------
    xyz : (N, 3) float64 point coordinates in the CRS (metres, or see ``metres_per_unit``)
    classification : (N,) fine class codes (:mod:`thermogis.classes`)
    building_id : (N,) building of each point, 0 = none
    normals : (N, 3) point normals (sign-free) to grow the regions on; estimated from the
        ``k`` nearest envelope neighbours when ``None``
    options : tuning (:class:`SurfaceOptions`)

    Returns
    -------
    Surfaces
        ``surface_id`` per point (uint32, 1…S, 0 = on no surface) and the :class:`Surface`
        records, ids ordered by building, kind (roofs first) and decreasing area.

    Raises :class:`~thermogis.errors.InputError` for arrays of the wrong shape or length.

    Examples
    --------
    >>> s = segment_surfaces(cloud.xyz, labels.classification, labels.building_id)
    >>> rows = [(f.kind, round(f.area_m2), f.azimuth_deg) for f in s.surfaces]
    """
    o = options or SurfaceOptions()
    xyz = np.asarray(xyz, dtype=np.float64)
    n = len(xyz)
    if xyz.ndim != 2 or xyz.shape[1] != 3:
        raise InputError(f"points have shape {xyz.shape}, not (N, 3)", fix="pass x, y, z")
    if len(classification) != n or len(building_id) != n:
        raise InputError("classification, building_id and the points differ in length",
                         fix="pass one class and one building id per point")
    if not o.metres_per_unit > 0:
        raise InputError(f"metres_per_unit is {o.metres_per_unit}", fix="give a positive unit")
    cls = np.asarray(classification)
    bid = np.asarray(building_id).astype(np.int64)
    kind_all = np.where(cls == ROOF, ROOF_KIND, np.where(np.isin(cls, (FACADE, GLAZING)),
                                                          FACADE_KIND, 0))
    env = np.flatnonzero((kind_all > 0) & (bid > 0))
    out = Surfaces(surface_id=np.zeros(n, np.uint32))
    if len(env) < 3:
        return out
    origin = xyz[env].min(axis=0)
    local = np.ascontiguousarray((xyz[env] - origin) * o.metres_per_unit)
    kind, bld = kind_all[env], bid[env]
    nb = neighbourhoods(local, min(o.k, len(env)))
    if normals is not None:
        given = np.asarray(normals, dtype=np.float64)[env]
        given /= np.maximum(np.linalg.norm(given, axis=1, keepdims=True), 1e-12)
        nb.normal = given.astype(np.float32)
    link = o.link_distance or LINK_FACTOR * float(np.median(nb.radius))
    smooth = nb.scattering < o.smooth_scattering
    if normals is not None:
        smooth[:] = True
    grown = components(local, nb, smooth, link, max_angle=o.max_angle)
    label = _split(grown, bld, kind)
    label = _dissolve_small(local, nb, label, o)
    label = _merge_coplanar(local, nb, label, bld, o)
    label = _snap(local, nb, label, bld, kind, o)
    # Snapped points bridge the bands that stopped the growth (a lower neighbour's roof line
    # across a wall): coplanar regions on either side are adjacent now.
    label = _merge_coplanar(local, nb, label, bld, o)
    surfaces, point_id = _describe(local, nb, label, bld, kind, cls[env], origin, o)
    out.surface_id[env] = point_id
    out.surfaces = surfaces
    return out


def _split(label: np.ndarray, bld: np.ndarray, kind: np.ndarray) -> np.ndarray:
    """Labels 1…R of the distinct (region, building, kind) triples; 0 stays 0."""
    key = (label.astype(np.int64) << 34) | (bld << 2) | kind
    _, inv = np.unique(np.where(label > 0, key, -1), return_inverse=True)
    inv = inv.reshape(-1)
    return np.where(label > 0, inv + (0 if (label == 0).any() else 1), 0).astype(np.int64)


def _compact(label: np.ndarray) -> np.ndarray:
    """Renumber labels to 1…R (0 stays 0)."""
    uniq, inv = np.unique(label, return_inverse=True)
    inv = inv.reshape(-1)
    return np.where(label > 0, inv + (0 if uniq[0] == 0 else 1), 0).astype(np.int64)


def fit_planes(local: np.ndarray, label: np.ndarray, r: int,
               weight: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares plane of each label 0…r: unit normals (r+1, 3) (smallest principal axis
    of the points' covariance) and centroids (r+1, 3); ``weight`` 0/1 selects the points."""
    w = np.ones(len(local)) if weight is None else weight.astype(np.float64)
    cnt = np.maximum(per_label_sum(label, w, r), 1e-12)
    c = np.column_stack([per_label_sum(label, local[:, a] * w, r) / cnt for a in range(3)])
    d = local - c[label]
    m = np.empty((r + 1, 3, 3))
    for a in range(3):
        for b in range(a, 3):
            m[:, a, b] = m[:, b, a] = per_label_sum(label, d[:, a] * d[:, b] * w, r) / cnt
    _, vec = np.linalg.eigh(m)
    return vec[:, :, 0], c


def robust_planes(local: np.ndarray, label: np.ndarray, r: int,
                  o: SurfaceOptions) -> tuple[np.ndarray, np.ndarray]:
    """Planes refitted on the inliers of a first least-squares fit (module docs, step 3)."""
    normal, centre = fit_planes(local, label, r)
    dist = np.abs(np.einsum("ij,ij->i", local - centre[label], normal[label]))
    sigma = 1.4826 * per_label_median(label, dist, r)
    tol = np.maximum(o.inlier_sigmas * np.nan_to_num(sigma), o.min_tolerance)
    return fit_planes(local, label, r, dist <= tol[label])


def _areas(nb: Neighbourhoods, label: np.ndarray, r: int) -> np.ndarray:
    return per_label_sum(label, nb.area, r)


def _dissolve_small(local: np.ndarray, nb: Neighbourhoods, label: np.ndarray,
                    o: SurfaceOptions) -> np.ndarray:
    r = int(label.max())
    small = (np.bincount(label, minlength=r + 1) < o.min_points) | (_areas(nb, label, r)
                                                                      < o.min_area)
    small[0] = True
    return _compact(np.where(small[label], 0, label))


def _merge_coplanar(local: np.ndarray, nb: Neighbourhoods, label: np.ndarray,
                    bld: np.ndarray, o: SurfaceOptions) -> np.ndarray:
    """Union of adjacent regions (one building, one kind) on one plane (step 4)."""
    r = int(label.max())
    if r < 2:
        return label
    normal, centre = robust_planes(local, label, r, o)
    nbr = nb.neighbours.astype(np.int64)
    a = np.repeat(label, nb.k)
    b = label[nbr.reshape(-1)]
    pair = (a > 0) & (b > 0) & (a != b)
    pair &= (bld[np.repeat(np.arange(len(label)), nb.k)] == bld[nbr.reshape(-1)])
    if not pair.any():
        return label
    pairs = np.unique(np.column_stack([np.minimum(a, b), np.maximum(a, b)])[pair], axis=0)
    i, j = pairs[:, 0], pairs[:, 1]
    cos = np.abs(np.einsum("ij,ij->i", normal[i], normal[j]))
    di = np.abs(np.einsum("ij,ij->i", centre[i] - centre[j], normal[j]))
    dj = np.abs(np.einsum("ij,ij->i", centre[j] - centre[i], normal[i]))
    ok = (cos >= np.cos(np.radians(o.merge_angle))) & (np.maximum(di, dj) < o.merge_distance)
    parent = np.arange(r + 1)

    def find(x: int) -> int:
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = int(parent[x])
        return x

    for x, y in pairs[ok].tolist():
        fx, fy = find(x), find(y)
        if fx != fy:
            parent[max(fx, fy)] = min(fx, fy)
    root = np.array([find(x) for x in range(r + 1)])
    return _compact(root[label])


def _snap(local: np.ndarray, nb: Neighbourhoods, label: np.ndarray, bld: np.ndarray,
          kind: np.ndarray, o: SurfaceOptions) -> np.ndarray:
    """Left-over points join the nearest neighbouring surface plane (step 5)."""
    label = label.copy()
    r = int(label.max())
    if r == 0:
        return label
    normal, centre = robust_planes(local, label, r, o)
    seg_bld = np.zeros(r + 1, np.int64)
    seg_kind = np.zeros(r + 1, np.int64)
    seg_bld[label] = bld
    seg_kind[label] = kind
    for _ in range(o.snap_rounds):
        idx = np.flatnonzero(label == 0)
        if len(idx) == 0:
            break
        cand = label[nb.neighbours[idx].astype(np.int64)]  # (M, k)
        d = np.abs(np.einsum("mkj,mkj->mk", local[idx][:, None, :] - centre[cand],
                             normal[cand]))
        bad = (cand == 0) | (seg_bld[cand] != bld[idx, None]) | (seg_kind[cand] != kind[idx,
                                                                                      None])
        d[bad] = np.inf
        best = np.argmin(d, axis=1)
        rows = np.arange(len(idx))
        hit = d[rows, best] < o.snap_distance
        if not hit.any():
            break
        label[idx[hit]] = cand[rows, best][hit]
    return label


def _describe(local: np.ndarray, nb: Neighbourhoods, label: np.ndarray, bld: np.ndarray,
              kind: np.ndarray, cls: np.ndarray, origin: np.ndarray,
              o: SurfaceOptions) -> tuple[list[Surface], np.ndarray]:
    """The surface records (ids 1…S by building, kind, decreasing area) and point ids."""
    r = int(label.max())
    point_id = np.zeros(len(label), np.uint32)
    if r == 0:
        return [], point_id
    normal, centre = robust_planes(local, label, r, o)
    # Building centroids (local metres) over all their envelope points.
    ub, binv = np.unique(bld, return_inverse=True)
    bcnt = np.bincount(binv).astype(np.float64)
    bcen = np.column_stack([np.bincount(binv, weights=local[:, a]) / bcnt for a in range(3)])
    roof_idx = np.flatnonzero(kind == ROOF_KIND)
    roof_of = {int(b): roof_idx[bld[roof_idx] == b] for b in np.unique(bld[roof_idx])}
    order = np.argsort(label, kind="stable")
    bounds = np.searchsorted(label[order], np.arange(r + 2))
    spacing_all = np.sqrt(nb.area)
    records = []
    for s in range(1, r + 1):
        members = order[bounds[s]:bounds[s + 1]]
        if len(members) < 3:
            continue
        nrm = normal[s].copy()
        b = int(bld[members[0]])
        k = int(kind[members[0]])
        if k == ROOF_KIND:
            if nrm[2] < 0:
                nrm = -nrm
        elif _faces_inwards(local, nrm, members, roof_of.get(b), o.interior_band,
                            o.roof_drop, centre[s, :2] - bcen[np.searchsorted(ub, b), :2]):
            nrm = -nrm
        e1 = np.cross([0.0, 0.0, 1.0], nrm) if abs(nrm[2]) < 0.9 else np.cross([0.0, 1.0, 0.0],
                                                                                  nrm)
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(nrm, e1)
        rel = local[members] - centre[s]
        uv = np.column_stack([rel @ e1, rel @ e2])
        spacing = float(np.median(spacing_all[members]))
        ol = concave_outline(uv, spacing, o.edge_factor, o.strip_factor)
        if ol.area < o.min_area or len(ol.ring) < 4:
            continue
        ring_local = centre[s] + uv[ol.ring, :1] * e1 + uv[ol.ring, 1:] * e2
        tilt = float(np.degrees(np.arccos(np.clip(abs(nrm[2]), 0.0, 1.0))))
        az = None if tilt < o.flat_tilt else float(np.degrees(np.arctan2(nrm[0], nrm[1]))
                                                    % 360.0)
        glazing = 0.0 if k == ROOF_KIND else float(np.mean(cls[members] == GLAZING))
        records.append((b, k, -ol.area, members, Surface(
            surface_id=0, building_id=b, kind=KIND_NAMES[k], normal=nrm,
            centroid=centre[s] / o.metres_per_unit + origin, area_m2=float(ol.area),
            outline=ring_local / o.metres_per_unit + origin, azimuth_deg=az, tilt_deg=tilt,
            n_points=len(members), glazing_share=glazing)))
    records.sort(key=lambda t: (t[0], t[1], t[2]))
    surfaces = []
    for i, (_, _, _, members, surf) in enumerate(records, start=1):
        surf.surface_id = i
        point_id[members] = i
        surfaces.append(surf)
    return surfaces, point_id


def _faces_inwards(local: np.ndarray, nrm: np.ndarray, members: np.ndarray,
                   roof: np.ndarray | None, band: float, drop: float,
                   away: np.ndarray) -> bool:
    """Whether a facade normal points into its building: towards the side where most roof
    points near the wall lie (the roof covers the inside), else towards the centroid."""
    h = nrm[:2] / max(float(np.hypot(nrm[0], nrm[1])), 1e-12)
    t = np.array([-h[1], h[0]])
    wall = local[members, :2]
    c = wall.mean(axis=0)
    along = (wall - c) @ t
    if roof is not None and len(roof):
        rel = local[roof, :2] - c
        dn, dt = rel @ h, rel @ t
        # Its own roof rests on the wall's top (or rises from it); a lower neighbour's roof
        # meets the wall below its top. Top: the highest wall point per metre along it.
        lo = along.min()
        bins = np.floor(along - lo).astype(np.int64)
        top = np.full(int(bins.max()) + 1, -np.inf)
        np.maximum.at(top, bins, local[members, 2])
        inside = (dt >= lo) & (dt <= along.max())
        at = np.clip(np.floor(dt - lo).astype(np.int64), 0, len(top) - 1)
        near = inside & (np.abs(dn) < band) & (local[roof, 2] >= top[at] - drop)
        side = int(np.sign(dn[near]).sum())
        if side != 0:
            return side > 0
    return float(h @ away) < 0
