"""Per-observation fusion: every (point, image) pair kept with its distance behind the depth buffer.

The Rust core streams observations into per-point statistics and keeps none of them; the threshold
sweep, the drift correction and the robust / weighted means need them. This module projects the
cloud once through the same definitions as the core's z-buffer method (the NumPy reference in
:mod:`thermogis.reference`: splat depth buffer, distance behind it along the pixel ray, bilinear
sampling) and keeps, for each observation, the point, the image, the value, the distance behind
the depth buffer, the incidence cosine and the range. Any threshold is then a mask.

(A core hook exporting the same records from ``crates/fusion`` would make this fast; until then this
is the Python fallback, O(observations) memory.)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from ..cameras import CameraSet
from ..cloud import Cloud
from ..fusion import _load, _selected_images
from ..progress import ProgressCallback, report
from ..reference import _bilinear, _depth_map, _project, spacing_normals


@dataclass
class Observations:
    """Flat arrays, one entry per observation (point seen in an image)."""

    point: np.ndarray  # int64 point index
    image: np.ndarray  # int32 image index (into ``image_ids``)
    value: np.ndarray  # float64 °C
    behind: np.ndarray  # float32 m behind the depth buffer along the ray (0 = on the surface)
    cos_incidence: np.ndarray  # float32
    range: np.ndarray  # float32 camera-to-point distance, m
    n_points: int
    image_ids: list[str]
    image_times: list[str | None]

    def __len__(self) -> int:
        return len(self.point)

    def within(self, max_distance: float | None) -> np.ndarray:
        """Mask of the observations a fusion with ``max_distance`` keeps (None = all)."""
        if max_distance is None:
            return np.ones(len(self.point), bool)
        return self.behind <= max_distance


def observe(cloud: Cloud, cameras: CameraSet, progress: ProgressCallback | None = None,
            sensors: list[str] | None = None) -> Observations:
    """Project ``cloud`` into every thermal image of ``cameras`` once; keep every observation."""
    points = np.ascontiguousarray(cloud.xyz - cameras.offset, dtype=np.float64)
    tree = cKDTree(points)
    spacing, pca = spacing_normals(points, tree)
    normals = pca if cloud.normals is None else np.asarray(cloud.normals, np.float64)
    normals = normals / np.linalg.norm(normals, axis=1, keepdims=True)
    images = _selected_images(cameras, sensors)
    parts: dict[str, list[np.ndarray]] = {k: [] for k in ("p", "i", "v", "b", "c", "r")}
    for k, im in enumerate(images):
        s = cameras.sensor_of(im)
        img = _load(cameras, im)
        u, v, z, x, y = _project(s, im.R, im.t, points)
        front = z > 1e-9
        inside = front & (u >= -0.5) & (v >= -0.5) & (u < s.width - 0.5) & (v < s.height - 0.5)
        idx = np.nonzero(inside)[0]
        depth = _depth_map(s, u, v, z, spacing, front)
        zb = depth[np.floor(v[idx] + 0.5).astype(int), np.floor(u[idx] + 0.5).astype(int)]
        behind = np.maximum(z[idx] - zb, 0) * np.sqrt(1 + x[idx] ** 2 + y[idx] ** 2)
        val = _bilinear(img, u[idx], v[idx]).astype(np.float64)
        ok = np.isfinite(val)
        idx, val, behind = idx[ok], val[ok], behind[ok]
        centre = -im.R.T @ im.t
        ray = centre - points[idx]
        r = np.linalg.norm(ray, axis=1)
        cosang = np.minimum(np.abs(np.einsum("ij,ij->i", normals[idx], ray)) / r, 1.0)
        parts["p"].append(idx)
        parts["i"].append(np.full(len(idx), k, np.int32))
        parts["v"].append(val)
        parts["b"].append(behind.astype(np.float32))
        parts["c"].append(cosang.astype(np.float32))
        parts["r"].append(r.astype(np.float32))
        report(progress, (k + 1) / len(images), f"projected {k + 1}/{len(images)} images")

    def cat(key: str, dtype: type) -> np.ndarray:
        return np.concatenate(parts[key]).astype(dtype) if parts[key] else np.zeros(0, dtype)

    return Observations(point=cat("p", np.int64), image=cat("i", np.int32), value=cat("v", float),
                        behind=cat("b", np.float32), cos_incidence=cat("c", np.float32),
                        range=cat("r", np.float32), n_points=len(points),
                        image_ids=[im.id for im in images],
                        image_times=[im.time for im in images])
