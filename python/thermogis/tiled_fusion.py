"""``fuse`` tile by tile, out of core and resumable (issue 16, item 3).

The cloud is streamed from LAS/LAZ into the tiles of a :class:`~thermogis.tiling.TileGrid`
(:mod:`thermogis.tiling`), or a COPC/EPT cloud's tiles read by bounds from its octree
(:mod:`thermogis.tile_sources`; the input order is then the source's node order), then fused
in two passes whose results equal the untiled :func:`thermogis.fuse` (same counts;
means equal up to the normals' last bit):

1. **Geometry.** Each tile's spacing and PCA normals from the core over the tile and a halo;
   the halo grows (×2) until every tile point's 12th neighbour (what the core's estimate
   uses) lies nearer than the halo's edge, so the neighbours are those of the whole cloud.
2. **Fusion.** Per tile, only the images that see one of its points; a core fuser over the
   tile's points plus, as context (results discarded), every point of the cloud whose splat
   can reach a pixel where a tile point is tested: those projecting within
   :data:`REACH_PX` pixels of the tile's pixel box in one of those images (a splat is at most
   ``MAX_HALF`` = 6.5 px wide from its projection; crates/fusion/src/depthmap.rs) and that
   lie no deeper than the tile's deepest point there, by the splat's depth reach (a splat's
   depth is at least ``z / (1 + ρ)``, ``ρ = min(4 · 6.5 / f, 0.5)``: ``SURFEL_REACH``; a
   deeper splat never changes how far a tile point lies behind the nearest one, which is 0
   then). Visibility is not local — a building far from the tile, between it and the camera,
   hides its points — and this context holds every such occluder, with the spacing and
   normals of pass 1.

Each finished tile is a file in the state folder (``<out>.tiles/``), so an interrupted run
continues from its finished tiles; a state of other parameters is refused. The ray method
(a global mesh or the cloud's rays) and corrections (per-image estimates over the whole
cloud) are refused with tiles. With ``scheduler`` or ``workers`` both passes run their tiles as
tasks on a Dask cluster (:func:`tile_task`, :mod:`thermogis.cluster`), with the same result.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from . import metrics
from .camera import sensor_array
from .cameras import CameraSet
from .cloud import Cloud
from .errors import InputError
from .fusion import (
    DEFAULT_BATCH,
    DEFAULT_MAX_INCIDENCE,
    DEFAULT_SPLAT_SCALE,
    FusionResult,
    _check_distance,
    _selected_images,
    _to_metres,
    check_inputs,
    frame_args,
    no_point_warning,
)
from .progress import ProgressCallback, report
from .tile_sources import cloud_info
from .tiling import (
    CHUNK,
    RECORD,
    TileGrid,
    TilePoints,
    TileState,
    check_tile_size,
    chunk_points,
    current_rss,
    limit_arenas,
    name,
    point_records,
    read_params,
    release_memory,
    tile_points,
)

#: Neighbours of the core's spacing and normal estimate (FusionOptions::normal_neighbours).
NEIGHBOURS = 12
#: Pixels around a tile's pixel box within which a point's splat may matter: the largest
#: splat half-width (6.5 px), its f32 projection (< 1e-3 px) and the pixel a point tests.
REACH_PX = 8.5
#: First halo (CRS units) of the geometry pass; it doubles where it is too small.
FIRST_HALO = 1.0
#: Bytes the core holds per point of a fuser (points, SoA, splats, normals, KD-tree, stats),
#: measured on the box scene (tests/test_fusion_tiled.py): about 700 B per point with the
#: default batch of 8 images (peak RSS over the fuser's points).
CORE_BYTES = 800
#: Bytes per point of the assembled result (count and six f32 statistics, the input index).
RESULT_BYTES = 36
#: Bytes per pixel of an image in a batch: the temperatures and the depth buffer (f32 each).
PIXEL_BYTES = 8


@dataclass
class Plan:
    """What the memory limit allows: images per batch, points per fuser and per LAS chunk."""

    batch_size: int
    max_points: int | None
    chunk_size: int = CHUNK


def plan_memory(limit: int | None, cameras: CameraSet, images: list, batch_size: int,
                baseline: int, n_points: int = 0) -> Plan:
    """Images per batch and the largest fuser under ``limit`` bytes (``baseline``: what the
    process holds already, ``n_points``: the cloud's, whose results are kept until the end).
    Refuses a limit below one image batch (one image)."""
    if limit is None:
        return Plan(batch_size, None)
    per_image = max(cameras.sensor_of(im).width * cameras.sensor_of(im).height
                    for im in images) * PIXEL_BYTES
    baseline += RESULT_BYTES * n_points
    free = limit - baseline
    if free < 2 * per_image:
        raise InputError(
            f"--memory-limit {limit / 1e6:.0f} MB is below one image batch (the process "
            f"holds {baseline / 1e6:.0f} MB with the cloud's results, one image needs "
            f"{2 * per_image / 1e6:.1f} MB)",
            fix=f"give at least {math.ceil((baseline + 2 * per_image) / 1e6) + 50} MB")
    batch = max(1, min(batch_size, int(free // 4 // per_image)))
    return Plan(batch, int((free - batch * per_image) * 0.7 // CORE_BYTES),
                chunk_points(limit, baseline))


def fuse_tiled(
    cloud_path: str | os.PathLike[str],
    cameras: CameraSet,
    *,
    tile_size: float | None,
    state: str | os.PathLike[str],
    memory_limit: int | None = None,
    method: str = "zbuffer",
    max_distance: float | None = 0.3,
    progress: ProgressCallback | None = None,
    sensors: list[str] | None = None,
    batch_size: int = DEFAULT_BATCH,
    splat_scale: float = DEFAULT_SPLAT_SCALE,
    max_incidence: float | None = DEFAULT_MAX_INCIDENCE,
    max_range: float | None = None,
    scheduler: str | None = None,
    workers: int | None = None,
) -> FusionResult:
    """:func:`thermogis.fuse` of a LAS/LAZ, COPC or EPT cloud, tile by tile (see the module
    docstring).

    ``tile_size`` in CRS units (None: chosen from ``memory_limit`` and the point density);
    ``state`` the folder of finished tiles (created, or resumed when its parameters match);
    ``memory_limit`` bytes the process may hold (None: no limit; on a cluster, each worker
    process too). ``scheduler`` (a Dask scheduler's address) or ``workers`` (a LocalCluster of
    that many processes) runs the tiles as tasks on a cluster (:mod:`thermogis.cluster`); the
    result is the serial run's. Returns the result in the input order, as ``fuse`` does.
    """
    path = Path(cloud_path)
    if method != "zbuffer":
        raise InputError("tiled fusion needs the zbuffer method (the ray method's surface is "
                         "global)", fix="leave out --tile-size, or use --method zbuffer")
    distance = _check_distance(max_distance)
    info = cloud_info(path, what="tiled fusion")
    crs, n_points = info.crs, info.n_points
    lo, hi = info.lo - cameras.offset, info.hi - cameras.offset
    units = check_inputs(Cloud(xyz=np.zeros((1, 3)), crs=crs, path=path), cameras, "zbuffer",
                         None)
    images = _selected_images(cameras, sensors)
    import scipy.spatial  # noqa: F401 - loaded before the baseline is measured (+~30 MB)

    if memory_limit is not None:
        limit_arenas()
    cluster: Any = contextlib.nullcontext()
    if scheduler is not None or workers is not None:  # before any work: bad input fails fast
        from .cluster import connect

        plan_memory(memory_limit, cameras, images, batch_size, current_rss(), n_points)
        cluster = connect(scheduler, workers, memory_limit)
    with cluster as client:  # the plan on what the process holds with the client
        plan = plan_memory(memory_limit, cameras, images, batch_size, current_rss(), n_points)
        if tile_size is None and (Path(state) / "params.json").exists():  # resume: its tiles
            tile_size = read_params(Path(state)).get("tile_size")
        if tile_size is None:
            if plan.max_points is None:
                raise InputError("give --tile-size or --memory-limit",
                                 fix="e.g. --tile-size 100")
            area = max(float(np.prod(hi[:2] - lo[:2])), 1e-9)
            # a fuser holds its tile and its context: up to 3 tiles' points where oblique
            # views meet a building (the box scene), and the density varies
            tile_size = math.sqrt(plan.max_points / 8 / (n_points / area))
        size = check_tile_size(tile_size)
        grid = TileGrid((float(np.floor(lo[0])), float(np.floor(lo[1]))), size)
        params: dict[str, Any] = {
            "cloud": str(path.resolve()), "cloud_bytes": info.stamp[0],
            "cloud_mtime": info.stamp[1], "images": [im.id for im in images],
            "offset": [float(v) for v in cameras.offset], "tile_size": size,
            "origin": list(grid.origin), "max_distance": distance,
            "splat_scale": float(splat_scale), "max_incidence": max_incidence,
            "max_range": max_range, "format": 1}
        tiles = TileState(Path(state), params)
        report(progress, 0.0, "splitting the cloud into tiles")
        buckets = _points(tiles, params, plan.chunk_size)
        keys = buckets.tiles()
        opts = dict(splat_scale=splat_scale, max_incidence=max_incidence,
                    max_range=units.to_crs(max_range), thresholds=[units.to_crs(distance)])
        fuser_opts = {"cameras": cameras, "images": images, "plan": plan, "opts": opts}
        steps = (("geometry", 0.05, 0.25, "geometry of tile"), ("fused", 0.3, 0.65, "fused tile"))
        for step, start, share, what in steps:
            def done(n: int, start: float = start, share: float = share, what: str = what
                     ) -> None:
                report(progress, start + share * n / len(keys), f"{what} {n}/{len(keys)}")

            if client is None:
                for n, key in enumerate(keys, start=1):
                    run_step(tiles, buckets, step, key, fuser_opts)
                    done(n)
            else:
                _run_on_cluster(client, tiles, step, keys, fuser_opts, done)
    result = _assemble(tiles, keys, buckets.n_points, images, distance, units)
    for im, c in zip(images, result.observations_per_image.values(), strict=True):
        if c == 0:
            no_point_warning(cameras, im, stacklevel=2)
    report(progress, 1.0, "done")
    return result


def run_step(tiles: TileState, buckets: TilePoints, step: str, key: tuple[int, int],
             fuser_opts: dict[str, Any]) -> dict[str, Any]:
    """Tile ``key``'s ``step`` (``geometry`` or ``fused``) unless it is finished, saved in
    the state; returns its summary (the points it holds)."""
    if not tiles.done(step, key):
        if step == "geometry":
            tiles.save(step, key, **_geometry(buckets, key, fuser_opts["plan"]))
        else:
            tiles.save(step, key, **_fuse_tile(buckets, tiles, key, **fuser_opts))
        release_memory()
    return {"tile": name(key)}


def tile_task(key: tuple[int, int], step: str, state: str, params: dict[str, Any],
              fuser_opts: dict[str, Any]) -> dict[str, Any]:
    """:func:`run_step` on a cluster's worker: the state opened from its path (shared
    storage), the frames read from theirs."""
    if fuser_opts["plan"].max_points is not None:
        limit_arenas()
    tiles = TileState(Path(state), params)
    return run_step(tiles, _points(tiles, params, fuser_opts["plan"].chunk_size), step, key,
                    fuser_opts)


def _points(tiles: TileState, params: dict[str, Any], chunk_size: int) -> TilePoints:
    """The tiles' points of the run of ``params`` (split, or scanned, once)."""
    grid = TileGrid(tuple(params["origin"]), params["tile_size"])  # type: ignore[arg-type]
    offset = np.asarray(params["offset"], np.float64)
    return tile_points(Path(params["cloud"]), tiles.folder / "points", grid, RECORD,
                       functools.partial(point_records, offset=offset), chunk_size, offset)


def _run_on_cluster(client: Any, tiles: TileState, step: str, keys: list[tuple[int, int]],
                    fuser_opts: dict[str, Any], done: Any) -> None:
    """``step`` of the unfinished tiles as tasks on the cluster of ``client``."""
    from .cluster import check_shared, run_tiles

    cameras = fuser_opts["cameras"]
    cameras = dataclasses.replace(cameras, root=Path(cameras.root).resolve())
    opts = {**fuser_opts, "cameras": cameras}
    state = tiles.folder.resolve()
    if step == "geometry":
        check_shared(client, [state / "params.json",
                              *(cameras.image_path(im) for im in opts["images"])])
    todo = [k for k in keys if not tiles.done(step, k)]
    finished = len(keys) - len(todo)
    for n in range(1, finished + 1):
        done(n)
    run_tiles(client, tile_task, todo, step, str(state), read_params(state), opts,
              done=lambda n: done(finished + n))


def _too_big(n: int, plan: Plan, what: str) -> None:
    if plan.max_points is not None and n > plan.max_points:
        raise InputError(f"{what} needs {n} points in one fuser, more than --memory-limit "
                         f"allows ({plan.max_points})",
                         fix="give a smaller --tile-size or a larger --memory-limit")


def _geometry(buckets: TilePoints, key: tuple[int, int], plan: Plan) -> dict[str, np.ndarray]:
    """Spacing and normals of tile ``key``'s points as the whole cloud's fuser has them."""
    from scipy.spatial import cKDTree

    from . import _fusion

    own = buckets.read(key)
    halo = FIRST_HALO
    while True:
        lo, hi = buckets.grid.box(key, halo)
        pts = np.concatenate([own, buckets.read_box(lo, hi, skip=key)])
        _too_big(len(pts), plan, f"the geometry of tile {key}")
        xyz = np.ascontiguousarray(pts["xyz"])
        k = min(NEIGHBOURS, len(xyz))
        reach = cKDTree(xyz).query(own["xyz"], k=k)[0].reshape(len(own), -1)[:, -1]
        xy = own["xyz"][:, :2]
        margin = np.minimum(xy - lo, hi - xy).min(axis=1)
        if len(pts) == buckets.n_points or np.all(reach < margin):
            break
        halo *= 2
    normals = pts["normal"]
    given = None if np.isnan(normals).any() else np.ascontiguousarray(normals)
    fu = _fusion.Fuser(xyz, None, normals=given, thresholds=[None])
    # the file's normals are given to the fusion, which normalises them as the untiled one does
    kept = fu.normals() if given is None else given
    return {"spacing": fu.spacing()[:len(own)], "normal": kept[:len(own)],
            "halo": np.float64(halo)}


def _cone_hits(centre: np.ndarray, sphere: tuple[np.ndarray, float], others: np.ndarray,
               radii: np.ndarray, angle: float) -> np.ndarray:
    """Which spheres (``others`` (M, 3), ``radii``) meet the cone from ``centre`` around the
    tile's bounding ``sphere`` widened by ``angle`` radians (a conservative occluder test)."""
    axis = sphere[0] - centre
    d = np.linalg.norm(axis)
    if d <= sphere[1]:
        return np.ones(len(others), bool)
    half = math.asin(sphere[1] / d) + angle
    e = others - centre
    de = np.linalg.norm(e, axis=1)
    inside = de <= radii
    cos = np.clip(e @ axis / np.maximum(de, 1e-300) / d, -1.0, 1.0)
    widen = np.arcsin(np.clip(radii / np.maximum(de, 1e-300), 0.0, 1.0))
    return inside | (np.arccos(cos) <= half + widen)


def _fuse_tile(buckets: TilePoints, tiles: TileState, key: tuple[int, int], *,
               cameras: CameraSet, images: list, plan: Plan, opts: dict[str, Any]
               ) -> dict[str, np.ndarray]:
    """Fuse tile ``key``: its points with their context, the images that see it; in parts
    (halved along x or y until the part and its context fit the memory limit)."""
    own = buckets.read(key)
    return _fuse_part(buckets, tiles, key, own, tiles.load("geometry", key),
                      np.ones(len(own), bool), cameras=cameras, images=images, plan=plan,
                      opts=opts)


def _fuse_part(buckets: TilePoints, tiles: TileState, key: tuple[int, int], own: np.ndarray,
               geo: dict[str, np.ndarray], part: np.ndarray, *, cameras: CameraSet,
               images: list, plan: Plan, opts: dict[str, Any]) -> dict[str, np.ndarray]:
    """Fuse the points ``part`` (mask) of tile ``key`` (records ``own``, geometry ``geo``)."""
    from . import _fusion

    xyz = np.ascontiguousarray(own["xyz"][part])
    lo, hi = xyz.min(axis=0), xyz.max(axis=0)
    sphere = ((lo + hi) / 2, float(np.linalg.norm(hi - lo) / 2))
    keys = buckets.tiles()
    o_lo = np.array([buckets.bounds[k][0] for k in keys]).reshape(-1, 3)
    o_hi = np.array([buckets.bounds[k][1] for k in keys]).reshape(-1, 3)
    o_c, o_r = (o_lo + o_hi) / 2, np.linalg.norm(o_hi - o_lo, axis=1) / 2
    seen: list[int] = []
    boxes: list[tuple[float, float, float, float, float]] = []
    hits: list[np.ndarray] = []  # per image seen, the tiles that may hold its occluders
    for i, im in enumerate(images):
        s = cameras.sensor_of(im)
        uv, z = _fusion.project(sensor_array(s), np.ascontiguousarray(im.R),
                                np.ascontiguousarray(im.t), xyz)
        u, v = uv[:, 0], uv[:, 1]
        ok = np.isfinite(u) & (u >= -2) & (u <= s.width + 1) & (v >= -2) & (v <= s.height + 1)
        if not ok.any():
            continue
        seen.append(i)
        rho = min(4 * 6.5 / max(s.fx, s.fy), 0.5)
        boxes.append((u[ok].min() - REACH_PX, u[ok].max() + REACH_PX,
                      v[ok].min() - REACH_PX, v[ok].max() + REACH_PX,
                      float(z[ok].max()) * (1 + rho) * (1 + 1e-5)))
        centre = -im.R.T @ im.t
        # a lens may stretch a pixel's angle up to 4×: the cone is that much wider
        angle = 4 * REACH_PX / min(s.fx, s.fy)
        # and no deeper than the part's deepest point (by the splat's depth reach)
        in_front = (o_c @ im.R.T + im.t)[:, 2] - o_r <= boxes[-1][4]
        hits.append(_cone_hits(centre, sphere, o_c, o_r, angle) & in_front)
    candidates = np.any(hits, axis=0) if hits else np.zeros(len(keys), bool)
    parts, spacing, normals = [own[part]], [geo["spacing"][part]], [geo["normal"][part]]
    for t in np.flatnonzero(candidates):
        k = keys[t]
        if k == key:  # the rest of this tile
            rec, g = own[~part], {n: geo[n][~part] for n in ("spacing", "normal")}
        else:
            rec, g = buckets.read(k), None
        near = np.zeros(len(rec), bool)
        for i, (u0, u1, v0, v1, deepest), hit in zip(seen, boxes, hits, strict=True):
            if not hit[t]:
                continue
            im = images[i]
            uv, z = _fusion.project(sensor_array(cameras.sensor_of(im)),
                                    np.ascontiguousarray(im.R), np.ascontiguousarray(im.t),
                                    np.ascontiguousarray(rec["xyz"]))
            near |= ((uv[:, 0] >= u0) & (uv[:, 0] <= u1) & (uv[:, 1] >= v0) & (uv[:, 1] <= v1)
                     & (z <= deepest))
        if near.any():
            g = g if g is not None else tiles.load("geometry", k)
            parts.append(rec[near])
            spacing.append(g["spacing"][near])
            normals.append(g["normal"][near])
    n = len(xyz)
    total = n + sum(len(p) for p in parts[1:])
    if plan.max_points is not None and total > plan.max_points and n > 1:
        return _halves(buckets, tiles, key, own, geo, part, cameras=cameras, images=images,
                       plan=plan, opts=opts)
    _too_big(total, plan, f"a point of tile {key} with its context")
    pts = np.concatenate(parts)
    per_image = np.zeros(len(images), np.int64)
    fu = _fusion.Fuser(np.ascontiguousarray(pts["xyz"]), None,
                       normals=np.ascontiguousarray(np.concatenate(normals)),
                       spacing=np.ascontiguousarray(np.concatenate(spacing), np.float32),
                       method="zbuffer", **opts)
    for start in range(0, len(seen), plan.batch_size):
        batch = seen[start:start + plan.batch_size]
        _, rec = fu.add_frames_observed(*frame_args(cameras, [images[i] for i in batch]))
        mine = rec["point"] < n
        np.add.at(per_image, np.asarray(batch)[rec["image"][mine]], 1)
    r = fu.result(0)
    out = {k: r[k][:n] for k in ("count", "mean", "sd", "min", "max", "angle", "range")}
    return {**out, "index": own["index"][part], "per_image": per_image,
            "context": np.int64(total - n), "parts": np.int64(1)}


def _halves(buckets: TilePoints, tiles: TileState, key: tuple[int, int], own: np.ndarray,
            geo: dict[str, np.ndarray], part: np.ndarray, **kw: Any) -> dict[str, np.ndarray]:
    """:func:`_fuse_part` of the two halves of ``part`` (split at the median of its longer
    side in x/y), merged."""
    xy = own["xyz"][:, :2]
    sub = xy[part]
    axis = int(np.argmax(np.ptp(sub, axis=0)))
    order = np.flatnonzero(part)[np.argsort(sub[:, axis], kind="stable")]
    first = np.zeros(len(own), bool)
    first[order[:len(order) // 2]] = True
    a = _fuse_part(buckets, tiles, key, own, geo, first, **kw)
    b = _fuse_part(buckets, tiles, key, own, geo, part & ~first, **kw)
    summed = ("per_image", "context", "parts")
    merged = {k: np.concatenate([a[k], b[k]]) for k in a if k not in summed}
    return {**merged, **{k: a[k] + b[k] for k in summed}}


def _assemble(tiles: TileState, keys: list[tuple[int, int]], n: int, images: list,
              distance: float | None, units: Any) -> FusionResult:
    """The finished tiles' results in the input order."""
    arrays = {k: np.full(n, np.nan, np.float32) for k in ("mean", "sd", "min", "max", "angle",
                                                           "range")}
    count = np.zeros(n, np.uint32)
    per_image = np.zeros(len(images), np.int64)
    for key in keys:
        t = tiles.load("fused", key)
        idx = t["index"]
        count[idx] = t["count"]
        for k in arrays:
            arrays[k][idx] = t[k]
        per_image += t["per_image"]
    arrays["range"] = _to_metres(arrays["range"], units)
    return FusionResult(
        count=count, sav=metrics.sav(arrays["sd"], count), emd=metrics.emd(arrays["sd"], count),
        method="zbuffer", max_distance=distance, units=units,
        observations_per_image={im.id: int(c) for im, c in zip(images, per_image, strict=True)},
        **arrays)


def context_sizes(state: str | os.PathLike[str]) -> dict[str, tuple[int, int]]:
    """Per finished tile of a state folder: how many context points its fusers held, and in
    how many parts it was fused (more than one where the memory limit split it)."""
    out = {}
    for p in sorted((Path(state) / "fused").glob("*.npz")):
        with np.load(p) as z:
            out[p.stem] = (int(z["context"]), int(z["parts"]))
    return out

