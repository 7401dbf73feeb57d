"""Reference implementation of both fusion methods in plain NumPy/SciPy.

Small and readable rather than fast: the tests use it as an oracle for the Rust core on random
scenes, and ``make bench`` as the baseline. It follows the same definitions (DESIGN.md §3):
spacing = mean distance to the 4 nearest points at other positions, PCA normals over 12
neighbours, square splats of side scale · spacing (in pixels at the point's depth; ≤ 13 px;
oriented along the tangent plane when larger than a pixel), the distance behind the depth buffer
measured along the point's line of sight (both methods; the ray method's pixel goes to the point
nearest its hit whose splat footprint covers it), no projection at or beyond the lens model's
fold, bilinear sampling with a nearest-pixel fallback next to no-data.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from thermogis.cameras import CameraSet, Sensor
from thermogis.fusion import DEFAULT_SPLAT_SCALE, _load, _selected_images

MAX_HALF = 6.5
SURFEL_REACH = 4.0


def distort(s: Sensor, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Brown–Conrady distortion of normalised coordinates (as cv2.projectPoints)."""
    r2 = x * x + y * y
    radial = 1 + r2 * (s.k1 + r2 * (s.k2 + r2 * s.k3))
    xd = x * radial + 2 * s.p1 * x * y + s.p2 * (r2 + 2 * x * x)
    yd = y * radial + s.p1 * (r2 + 2 * y * y) + 2 * s.p2 * x * y
    return xd, yd


def fold_r2(s: Sensor) -> float:
    """The lens model's fold: the first r² where d(r) = r (1 + k1 r² + k2 r⁴ + k3 r⁶) stops
    increasing, i.e. the smallest positive root of 1 + 3 k1 s + 5 k2 s² + 7 k3 s³ (∞ = none).

    Points at or beyond it are no physical rays (the polynomial folds them back into the frame).
    """
    roots = np.roots([7 * s.k3, 5 * s.k2, 3 * s.k1, 1.0]) if (s.k1, s.k2, s.k3) != (0, 0, 0) else []
    real = [r.real for r in roots if abs(r.imag) <= 1e-12 * max(1.0, abs(r)) and r.real > 0]
    return min(real, default=np.inf)


def undistort(s: Sensor, xd: np.ndarray, yd: np.ndarray, iterations: int = 50) -> tuple:
    """Invert :func:`distort` by Newton's method; NaN where it does not converge or lands at
    or beyond the fold (:func:`fold_r2`)."""
    x, y = np.array(xd, np.float64), np.array(yd, np.float64)
    with np.errstate(all="ignore"):
        for _ in range(iterations):
            r2 = x * x + y * y
            radial = 1 + r2 * (s.k1 + r2 * (s.k2 + r2 * s.k3))
            dr = s.k1 + r2 * (2 * s.k2 + 3 * r2 * s.k3)  # d radial / d r²
            ex, ey = distort(s, x, y)
            ex, ey = ex - xd, ey - yd
            j11 = radial + 2 * x * x * dr + 2 * s.p1 * y + 6 * s.p2 * x
            j12 = 2 * x * y * dr + 2 * s.p1 * x + 2 * s.p2 * y
            j22 = radial + 2 * y * y * dr + 6 * s.p1 * y + 2 * s.p2 * x
            det = j11 * j22 - j12 * j12
            x, y = x - (j22 * ex - j12 * ey) / det, y - (j11 * ey - j12 * ex) / det
        ex, ey = distort(s, x, y)
        ok = (np.abs(ex - xd) < 1e-10) & (np.abs(ey - yd) < 1e-10) & (x * x + y * y < fold_r2(s))
    return np.where(ok, x, np.nan), np.where(ok, y, np.nan)


def spacing_normals(points: np.ndarray, tree: cKDTree, k: int = 12) -> tuple:
    """Local spacing and PCA normals, as the core computes them."""
    d, idx = tree.query(points, k=min(k, len(points)))
    # mean of the 4 nearest distances to points at other positions (duplicates skipped)
    distinct = d > 1e-6
    rank = np.cumsum(distinct, axis=1)
    use = distinct & (rank <= 4)
    spacing = (d * use).sum(axis=1) / np.maximum(use.sum(axis=1), 1)
    nb = points[idx]
    centred = nb - nb.mean(axis=1, keepdims=True)
    cov = np.einsum("nki,nkj->nij", centred, centred)
    _, vec = np.linalg.eigh(cov)
    return spacing, vec[:, :, 0]


def _project(s: Sensor, R: np.ndarray, t: np.ndarray, p: np.ndarray):
    """Pixel ``u, v`` (NaN at or behind the camera plane or at or beyond the lens's fold,
    :func:`fold_r2`), depth ``z`` and undistorted normalised ``x, y``."""
    c = p @ R.T + t
    z = c[:, 2]
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        x, y = c[:, 0] / z, c[:, 1] / z
        front = (z > 1e-9) & (x * x + y * y < fold_r2(s))
        xd, yd = distort(s, x, y)
    u = np.where(front, s.fx * xd + s.cx, np.nan)
    v = np.where(front, s.fy * yd + s.cy, np.nan)
    return u, v, z, x, y


def _depth_map(s: Sensor, R: np.ndarray, u: np.ndarray, v: np.ndarray, z: np.ndarray,
               spacing: np.ndarray, normals: np.ndarray, front: np.ndarray,
               splat_scale: float) -> np.ndarray:
    """Square splats; those larger than a pixel oriented along the point's tangent plane.

    A point covers the pixels whose centres lie in (u − h, u + h] × (v − h, v + h], h =
    max(scale · spacing · f / depth / 2, ½) (≤ 6.5 px); the buffer holds inverse depths, which
    are affine in the pixel offsets across an oriented splat, clamped to 1/depth · (1 ± c) with
    c = min(4 h / f, ½). The core computes the same in f32 (from offsets to tile centres), so the
    two agree up to rounding.
    """
    w, h = s.width, s.height
    f = max(s.fx, s.fy)
    front = front & np.isfinite(u) & np.isfinite(v)  # NaN beyond the lens's fold
    inv = np.zeros(h * w, np.float32)
    # The core keeps depth, 1/depth and spacing as f32: round alike so splat sizes agree.
    zs = np.where(front, z, 1.0)
    iz32 = (1.0 / zs).astype(np.float32)
    iz = iz32.astype(np.float64)
    zs = zs.astype(np.float32).astype(np.float64)
    sp = np.asarray(spacing, np.float32).astype(np.float64)
    half = np.clip(splat_scale * f * 0.5 * sp * iz, 0.5, MAX_HALF)
    x0, x1 = np.floor(u - half) + 1, np.floor(u + half)
    y0, y1 = np.floor(v - half) + 1, np.floor(v + half)
    flat = front & (x0 == x1) & (y0 == y1)  # a one-pixel splat keeps the point's depth
    x0, x1 = np.maximum(x0, 0), np.minimum(x1, w - 1)
    y0, y1 = np.maximum(y0, 0), np.minimum(y1, h - 1)
    n_cam = np.asarray(normals, np.float32).astype(np.float64) @ R.T
    with np.errstate(divide="ignore", invalid="ignore"):
        ifx, ify = 1.0 / s.fx, 1.0 / s.fy
        a = n_cam[:, 0] * ((u - s.cx) * ifx) + n_cam[:, 1] * ((v - s.cy) * ify) + n_cam[:, 2]
        t = 1.0 / (zs * a)
        gx, gy, q0 = n_cam[:, 0] * t * ifx, n_cam[:, 1] * t * ify, a * t
    reach = np.minimum(SURFEL_REACH * half / f, 0.5)
    lo, hi = iz * (1.0 - reach), iz * (1.0 + reach)
    edge_on = ~(np.isfinite(gx) & np.isfinite(gy) & np.isfinite(q0))
    q0 = np.where(edge_on, lo, q0)
    gx, gy = np.where(edge_on, 0.0, gx), np.where(edge_on, 0.0, gy)
    cu, cv = np.floor(u), np.floor(v)
    k = int(np.ceil(half[front].max(initial=0.5)))  # x0 ≥ floor(u) − k + 1, x1 ≤ floor(u) + k
    for dy in range(-k, k + 1):
        for dx in range(-k, k + 1):
            x, y = cu + dx, cv + dy
            m = front & (x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)
            xm, ym = x[m], y[m]
            q = (q0[m] + gy[m] * (ym - v[m])) + gx[m] * (xm - u[m])
            q = np.minimum(np.maximum(q, lo[m]), hi[m]).astype(np.float32)
            q = np.where(flat[m], iz32[m], q)
            np.maximum.at(inv, (ym * w + xm).astype(np.int64), q)
    with np.errstate(divide="ignore"):
        depth = np.float32(1.0) / inv
    return depth.astype(np.float64).reshape(h, w)


def _bilinear(img: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    h, w = img.shape
    uc, vc = np.clip(u, 0, w - 1), np.clip(v, 0, h - 1)
    x0, y0 = np.floor(uc).astype(int), np.floor(vc).astype(int)
    x1, y1 = np.minimum(x0 + 1, w - 1), np.minimum(y0 + 1, h - 1)
    fx, fy = (uc - x0).astype(np.float32), (vc - y0).astype(np.float32)
    val = ((img[y0, x0] * (1 - fx) + img[y0, x1] * fx) * (1 - fy)
           + (img[y1, x0] * (1 - fx) + img[y1, x1] * fx) * fy)
    near = img[np.minimum(np.floor(vc + 0.5), h - 1).astype(int),
               np.minimum(np.floor(uc + 0.5), w - 1).astype(int)]
    return np.where(np.isfinite(val), val, near)


def _ray_observations(s: Sensor, R: np.ndarray, centre: np.ndarray, img: np.ndarray,
                      depth: np.ndarray, tree: cKDTree, points: np.ndarray, proj: tuple,
                      spacing: np.ndarray, splat_scale: float) -> tuple:
    """The ray method's observations of one image: (point, value, distance behind the seen
    surface) per pixel that reaches a point.

    Each pixel's ray meets the seen surface (``depth``) at a hit; the pixel goes to the nearest
    of the 8 points nearest to the hit that lies on the image and whose footprint (the splat's
    square, uncapped) covers the pixel; its distance is how far it lies behind ``depth`` at its
    own pixel along its line of sight, as the z-buffer method measures it.
    """
    u, v, z = proj
    h, w = depth.shape
    vv, uu = np.nonzero(np.isfinite(img) & np.isfinite(depth))
    xn, yn = undistort(s, (uu - s.cx) / s.fx, (vv - s.cy) / s.fy)
    ok = np.isfinite(xn)
    vv, uu, xn, yn = vv[ok], uu[ok], xn[ok], yn[ok]
    hit = centre + (np.column_stack([xn, yn, np.ones_like(xn)]) @ R) * depth[vv, uu][:, None]
    _, cand = tree.query(hit, k=min(8, len(points)))
    cand = cand.reshape(len(hit), -1)
    cu, cv, cz = u[cand], v[cand], z[cand]
    sp = np.asarray(spacing, np.float32).astype(np.float64)[cand]
    with np.errstate(invalid="ignore", divide="ignore"):
        half = np.maximum(splat_scale * max(s.fx, s.fy) * 0.5 * sp / cz, 0.5)
        on_image = (cu >= -0.5) & (cv >= -0.5) & (cu < w - 0.5) & (cv < h - 0.5)  # False for NaN
        covers = (on_image & (cu - half < uu[:, None]) & (uu[:, None] <= cu + half)
                  & (cv - half < vv[:, None]) & (vv[:, None] <= cv + half))
    has = covers.any(axis=1)
    rows = np.nonzero(has)[0]
    idx = cand[rows, np.argmax(covers[has], axis=1)]
    zb = depth[np.floor(v[idx] + 0.5).astype(int), np.floor(u[idx] + 0.5).astype(int)]
    behind = np.maximum(z[idx] - zb, 0) * np.linalg.norm(points[idx] - centre, axis=1) / z[idx]
    return idx, img[vv[rows], uu[rows]].astype(np.float64), behind


def _mesh_depth(s: Sensor, R: np.ndarray, t: np.ndarray, mesh: tuple) -> np.ndarray:
    """Camera-z depth of the first mesh hit per pixel (∞ where none): the mesh's depth buffer."""
    vertices, triangles = mesh
    w, h = s.width, s.height
    uu, vv = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
    xn, yn = undistort(s, (uu.ravel() - s.cx) / s.fx, (vv.ravel() - s.cy) / s.fy)
    d = np.column_stack([xn, yn, np.ones_like(xn)]) @ R  # camera z of o + d · λ is λ
    o = -R.T @ t
    best = np.full(len(d), np.inf)
    # Möller–Trumbore ray–triangle intersection, one triangle at a time over all rays
    for tri in np.asarray(triangles):
        a, b, c = (np.asarray(vertices[k], np.float64) for k in tri)
        e1, e2 = b - a, c - a
        pv = np.cross(d, e2)
        det = pv @ e1
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / det
            tv = o - a
            bu = (pv @ tv) * inv
            qv = np.cross(tv, e1)
            bv = (d @ qv) * inv
            lam = (qv @ e2) * inv
            hit = (np.abs(det) > 1e-12) & (bu >= 0) & (bv >= 0) & (bu + bv <= 1) & (lam > 0)
        best = np.where(hit & (lam < best), lam, best)
    return best.astype(np.float32).astype(np.float64).reshape(h, w)


def fuse_reference(points: np.ndarray, cameras: CameraSet, method: str = "zbuffer",
                   max_distance: float | None = 0.3,
                   normals: np.ndarray | None = None,
                   splat_scale: float = DEFAULT_SPLAT_SCALE,
                   mesh: tuple[np.ndarray, np.ndarray] | None = None) -> dict[str, np.ndarray]:
    """Fuse with NumPy; ``points`` (and the ``mesh`` vertices, used by the ray method) are
    local coordinates.

    Returns count, mean, sd, min, max, angle and range per point.
    """
    tree = cKDTree(points)
    spacing, pca = spacing_normals(points, tree)
    if normals is None:
        normals = pca
    normals = normals / np.linalg.norm(normals, axis=1, keepdims=True)
    n = len(points)
    s1, s2 = np.zeros(n), np.zeros(n)
    cnt = np.zeros(n, np.int64)
    mn, mx = np.full(n, np.inf), np.full(n, -np.inf)
    ang, rng = np.zeros(n), np.zeros(n)
    for im in _selected_images(cameras, None):
        s = cameras.sensor_of(im)
        img = _load(cameras, im)
        u, v, z, x, y = _project(s, im.R, im.t, points)
        front = np.isfinite(u)
        centre = -im.R.T @ im.t
        if method == "zbuffer":
            inside = front & (u >= -0.5) & (v >= -0.5) & (u < s.width - 0.5) & (v < s.height - 0.5)
            idx = np.nonzero(inside)[0]
            if max_distance is not None:
                depth = _depth_map(s, im.R, u, v, z, spacing, normals, front, splat_scale)
                zb = depth[np.floor(v[idx] + 0.5).astype(int), np.floor(u[idx] + 0.5).astype(int)]
                behind = np.maximum(z[idx] - zb, 0) * np.sqrt(1 + x[idx] ** 2 + y[idx] ** 2)
                idx = idx[behind <= max_distance]
            val = _bilinear(img, u[idx], v[idx]).astype(np.float64)
            ok = np.isfinite(val)
            idx, val = idx[ok], val[ok]
        else:
            depth = (_depth_map(s, im.R, u, v, z, spacing, normals, front, splat_scale)
                     if mesh is None else _mesh_depth(s, im.R, im.t, mesh))
            idx, val, behind = _ray_observations(s, im.R, centre, img, depth, tree, points,
                                                 (u, v, z), spacing, splat_scale)
            keep = np.ones(len(idx), bool) if max_distance is None else behind <= max_distance
            idx, val = idx[keep], val[keep]
        ray = centre - points[idx]
        r = np.linalg.norm(ray, axis=1)
        cosang = np.minimum(np.abs(np.einsum("ij,ij->i", normals[idx], ray)) / r, 1.0)
        np.add.at(s1, idx, val)
        np.add.at(s2, idx, val * val)
        np.add.at(cnt, idx, 1)
        np.minimum.at(mn, idx, val)
        np.maximum.at(mx, idx, val)
        np.add.at(ang, idx, np.degrees(np.arccos(cosang)))
        np.add.at(rng, idx, r)
    seen = cnt > 0
    c = np.where(seen, cnt, 1)
    mean = s1 / c
    var = np.maximum(s2 / c - mean ** 2, 0)
    nan = np.where(seen, 1.0, np.nan)
    return {"count": cnt, "mean": (mean * nan).astype(np.float32),
            "sd": (np.sqrt(var) * nan).astype(np.float32),
            "min": (np.where(seen, mn, np.nan)).astype(np.float32),
            "max": (np.where(seen, mx, np.nan)).astype(np.float32),
            "angle": (ang / c * nan).astype(np.float32),
            "range": (rng / c * nan).astype(np.float32)}
