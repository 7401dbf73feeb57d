"""The simulated district's true planar surfaces and the scores of segmented ones against them
(tests/test_audit_surfaces.py, benchmarks/bench_audit.py)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from thermogis.classes import FACADE, GLAZING, ROOF


def true_planes(d):
    """The district's envelope faces grouped into planes per building and kind: the plane of
    each face (−1 off the envelope), each plane's area and area-weighted outward normal."""
    v = d.vertices[d.triangles]
    cross = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
    area = 0.5 * np.linalg.norm(cross, axis=1)
    normal = cross / np.maximum(2 * area, 1e-12)[:, None]
    env = np.isin(d.component, (ROOF, FACADE, GLAZING)) & (d.building >= 0) & (area > 0)
    kind = np.where(d.component == ROOF, 0, 1)
    offset = np.einsum("ij,ij->i", normal, v[:, 0])
    key = np.column_stack([d.building, kind, np.round(normal * 100), np.round(offset * 10)])
    _, inv = np.unique(key[env].astype(np.int64), axis=0, return_inverse=True)
    plane = np.full(len(area), -1)
    plane[env] = inv.reshape(-1)
    p_area = np.bincount(plane[env], weights=area[env])
    p_normal = np.column_stack([np.bincount(plane[env], weights=normal[env, a] * area[env])
                                for a in range(3)])
    return plane, p_area, p_normal / np.linalg.norm(p_normal, axis=1, keepdims=True)


def az_diff(a, b):
    """Smallest angle between two azimuths, degrees."""
    return abs((a - b + 180.0) % 360.0 - 180.0)


@dataclass
class SurfaceScores:
    """Segmented surfaces against the true planes of at least ``min_area``."""

    n_true: int = 0
    missing: int = 0  # true planes with under 90 % of their points on one surface set
    wrong_building: int = 0
    area_error: list[float] = field(default_factory=list)  # |found / true − 1|
    tilt_error: list[float] = field(default_factory=list)  # degrees
    azimuth_error: list[float] = field(default_factory=list)  # degrees, tilted planes only
    flat_with_azimuth: int = 0  # true planes under 5° tilt given an azimuth
    matched: set[int] = field(default_factory=set)  # surface ids matched to a true plane


def score_surfaces(d, pc, s, min_area: float = 10.0) -> SurfaceScores:
    """Match each true plane ≥ ``min_area`` to the surface holding most of its points."""
    plane, area, normal = true_planes(d)
    of_point = plane[pc.face]
    out = SurfaceScores()
    for p in np.flatnonzero(area >= min_area):
        out.n_true += 1
        ids = s.surface_id[of_point == p]
        ids = ids[ids > 0]
        if len(ids) <= 0.9 * (of_point == p).sum():
            out.missing += 1
            continue
        f = s.surfaces[np.bincount(ids).argmax() - 1]
        out.matched.add(f.surface_id)
        out.wrong_building += f.building_id != d.building[plane == p][0] + 1
        out.area_error.append(abs(f.area_m2 / area[p] - 1))
        true_tilt = float(np.degrees(np.arccos(abs(normal[p, 2]))))
        out.tilt_error.append(abs(f.tilt_deg - true_tilt))
        if true_tilt >= 5:
            true_az = np.degrees(np.arctan2(normal[p, 0], normal[p, 1])) % 360
            out.azimuth_error.append(az_diff(f.azimuth_deg, true_az))
        else:
            out.flat_with_azimuth += f.azimuth_deg is not None
    return out
