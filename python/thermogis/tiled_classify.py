"""``classify`` tile by tile, out of core and resumable (issue 16, item 5).

The cloud is streamed from LAS/LAZ into the tiles of a :class:`~thermogis.tiling.TileGrid`
(:mod:`thermogis.tiling`, the one tiling ``fuse --tile-size`` uses), or a COPC/EPT cloud's
tiles read by bounds from its octree (:mod:`thermogis.tile_sources`; the input order is then
the source's node order), then classified by the
geometric method (:mod:`thermogis.classify.geometric`) in passes over the tiles:

1. **Ground** (exact). The progressive morphological filter works on a raster of the lowest
   point per cell only, so that raster is streamed from the tiles (one minimum per 1 m cell
   of the whole cloud) and filtered once; every point's height above it equals the untiled
   one bit for bit (:func:`thermogis.classify.ground.heights_on`).
2. **Voxels** (exact). Whether the cloud is thinned to ``feature_spacing`` depends on its
   points per occupied voxel, counted per tile (each voxel once: by the tile of its
   representative, a voxel lying within :data:`VOXEL_HALO` of its tile).
3. **Link distance** (exact, when not given). ``LINK_FACTOR`` × the median over the whole
   cloud of the distance to the ``k``-th neighbour: the distances of each tile's own points,
   from a halo that doubles until every such neighbour lies inside it (as the fusion's
   geometry pass does), gathered before the median.
4. **Classes** (per tile with a halo of ``halo`` m, :data:`HALO` by default). The tile and
   its halo are classified with the whole cloud's heights, voxels, thinning and link
   distance; the tile's own points keep their labels. The k-nearest-neighbour features of
   the tile's points (radius ≈ 0.6 m at 0.3 m spacing with k = 16) are those of the whole
   cloud; what needs whole objects — connected components (links ≤ ``link_distance``, then
   each object's height, area, extent and scattering), surfaces grown over the building
   points and their planes, roof heights, roof-step and colour splits, glazing rectangles —
   sees every object that reaches no farther than ``halo`` beyond the tile whole, and a
   larger one cut at the halo's edge, ``halo`` away from the points that keep its labels.
5. **Buildings** (global). Building numbers are merged across tiles by a union-find over the
   halos: a point of tile B lying in tile A's halo (within ``halo / 2`` of tile A) that is a
   building point in both tiles' runs links A's building to B's. The groups are numbered
   1…B by decreasing size (ties: the earliest point in the input order).

Every tile is classified in the input order of its points (the whole cloud's order of the
same points: sums, ties and component numbers as untiled), and the classifier's 0.5 m rasters
are aligned with the cloud's frame (:func:`thermogis.classify.stats.cell_index`), so stages
1–3, the ground class and the features are identical to the untiled run, and so is all of it
where every object reaches less than the halo beyond the tiles it crosses (the simulated
campus in 4 tiles, 25 m halo: every point). Measured where the objects are larger (the
simulated city's 90 m terraces, 40 m tiles, 20 m halo; ``tests/test_classify_tiled.py``,
``benchmarks/bench_classify.py --tiled``): 99.98 % of points the same class, the same 9
buildings with 99.96 % of their points in the same one; with colours 99.91 % and 14 / 14
buildings; thinned (0.15 m spacing) 99.99 % and 9 / 9. These are self-consistency checks on
the simulator (tiled against untiled), not accuracies.
Each finished tile is a file in the state folder (``<out>.tiles/``), so an interrupted run
continues from its finished tiles; a state of other parameters is refused.
"""

from __future__ import annotations

import functools
import math
import os
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from .classes import to_asprs
from .classify.api import MIN_POINTS, fused_temperature, geometric_options
from .classify.density import THIN_ABOVE, thin_to_spacing
from .classify.features import neighbourhoods
from .classify.geometric import (
    LINK_FACTOR,
    GeometricOptions,
    classify_geometric,
    ground_options,
)
from .classify.ground import heights_on, terrain_raster
from .classify.result import Classification
from .cloud import Cloud, las_xyz
from .errors import InputError
from .progress import ProgressCallback, report
from .tile_sources import cloud_info
from .tiling import (
    TileGrid,
    TilePoints,
    TileState,
    check_tile_size,
    chunk_points,
    current_rss,
    limit_arenas,
    read_params,
    release_memory,
    state_file,
    tile_points,
)

#: Halo (m) around a tile by default: every object up to 20 m beyond its tile is seen whole
#: (the campus's and city's buildings are 12–35 m; a terrace longer than that is cut 20 m
#: from the points that keep its labels).
HALO = 20.0
#: Reach (m) of a tile's voxels of ``feature_spacing`` (a voxel holding a tile point lies
#: within its diagonal of the tile), in ``feature_spacing`` units.
VOXEL_HALO = 2.0
#: One bucket record: input index, coordinates (CRS, f64), colour, fused temperature (°C).
RECORD = np.dtype([("index", "<i8"), ("xyz", "<f8", 3), ("rgb", "<u2", 3),
                   ("thermal", "<f4")])
#: Bytes the classifier holds per point of a tile with its halo (features, neighbour ids,
#: components, the tile's records): 430 B measured as the peak RSS over the read cloud per
#: point of the simulated city (0.3 m spacing, not thinned), with a margin.
CLASSIFY_BYTES = 600
#: How much denser than the cloud's mean a tile with its halo may be (streets and yards
#: are sparser than roofs and walls) when the tile size is chosen from the memory limit.
DENSITY_MARGIN = 2.0
#: Bytes per point of the assembled result (class, fine class, building number, confidence,
#: the building's node in the merge).
RESULT_BYTES = 18
#: Bytes per cell of the ground raster, counted in crates/fusion/src/ground.rs (six f64
#: rasters at once: minimum, surface, erosion, its transposes, terrain) and the streamed minimum.
CELL_BYTES = 48


@dataclass(frozen=True)
class Frame:
    """The whole cloud's local frame: ``local = (xyz - origin) · metres`` (as
    :func:`thermogis.classify` has it)."""

    origin: np.ndarray
    metres: float

    def local(self, rec: np.ndarray) -> np.ndarray:
        """The records' coordinates in the frame (metres, ≥ 0)."""
        xyz = rec["xyz"] - self.origin
        if self.metres != 1.0:
            xyz *= self.metres
        return np.ascontiguousarray(xyz)


def plan_points(limit: int | None, baseline: int, n_points: int, cells: int) -> int | None:
    """The most points of a tile with its halo under ``limit`` bytes (``baseline``: what the
    process holds already; ``n_points``: the cloud's, whose results are kept; ``cells``: the
    ground raster's). Refuses a limit that leaves no room for a tile."""
    if limit is None:
        return None
    held = baseline + RESULT_BYTES * n_points + CELL_BYTES * cells
    most = int((limit - held) * 0.7 // CLASSIFY_BYTES)
    if most < 10 * MIN_POINTS:
        raise InputError(
            f"--memory-limit {limit / 1e6:.0f} MB leaves no room for a tile (the process "
            f"holds {held / 1e6:.0f} MB with the cloud's results and ground raster)",
            fix=f"give at least {math.ceil(held / 1e6) + 50} MB")
    return most


def classify_tiled(cloud_path: str | os.PathLike[str], *, tile_size: float | None,
                   state: str | os.PathLike[str], memory_limit: int | None = None,
                   halo: float = HALO, asprs: bool = False,
                   progress: ProgressCallback | None = None,
                   options: GeometricOptions | None = None, **tuning: float) -> Classification:
    """:func:`thermogis.classify` (geometric) of a LAS/LAZ, COPC or EPT cloud, tile by tile
    (see the module docstring).

    ``tile_size`` in CRS units (None: chosen from ``memory_limit`` and the point density);
    ``state`` the folder of finished tiles (created, or resumed when its parameters match);
    ``memory_limit`` bytes the process may hold (None: no limit); ``halo`` metres around each
    tile. Returns the classification in the input order.
    """
    from .units import crs_units

    path = Path(cloud_path)
    if not (halo > 0 and math.isfinite(halo)):
        raise InputError(f"the halo must be a positive number of metres, got {halo}",
                         fix="give e.g. 20")
    opts = geometric_options(options, **tuning)
    info = cloud_info(path, what="tiled classification")
    crs, names, lo, hi, n_points = info.crs, info.names, info.lo, info.hi, info.n_points
    if n_points < MIN_POINTS:
        raise InputError(f"the cloud has {n_points} points, too few to classify", path=path,
                         fix=f"give a cloud of at least {MIN_POINTS} points")
    units = crs_units(crs, path)
    import scipy.ndimage  # noqa: F401 - what the classifier loads, loaded before the
    import scipy.sparse.csgraph  # noqa: F401 - baseline is measured (about 30 MB)
    import scipy.spatial  # noqa: F401

    from . import _fusion  # noqa: F401

    if memory_limit is not None:
        limit_arenas()
    cells = math.prod(int((hi[a] - lo[a]) * units.metres / opts.ground_cell) + 1
                      for a in (0, 1))
    most = plan_points(memory_limit, current_rss(), n_points, cells)
    if tile_size is None and (Path(state) / "params.json").exists():  # resume: keep its tiles
        tile_size = read_params(Path(state)).get("tile_size")
    reach = halo / units.metres  # CRS units
    if tile_size is None:
        if most is None:
            raise InputError("give --tile-size or --memory-limit", fix="e.g. --tile-size 100")
        density = n_points / max(float(np.prod(hi[:2] - lo[:2])), 1e-9)
        tile_size = math.sqrt(most / DENSITY_MARGIN / density) - 2 * reach
        if tile_size < reach / 2:
            raise InputError(
                f"--memory-limit {memory_limit / 1e6:.0f} MB is too small for a tile with its "
                f"{halo:g} m halo at this density ({density:.0f} points per unit²)",
                fix="give a larger --memory-limit")
    size = check_tile_size(tile_size)
    grid = TileGrid((float(np.floor(lo[0])), float(np.floor(lo[1]))), size)
    params: dict[str, Any] = {
        "cloud": str(path.resolve()), "cloud_bytes": info.stamp[0], "cloud_mtime": info.stamp[1],
        "tile_size": size, "origin": list(grid.origin), "halo": float(halo),
        "options": asdict(opts), "format": 1}
    tiles = TileState(Path(state), params)
    report(progress, 0.0, "splitting the cloud into tiles")
    buckets = tile_points(path, tiles.folder / "points", grid, RECORD,
                          functools.partial(_records, names=names),
                          chunk_points(memory_limit, current_rss()))
    keys = buckets.tiles()
    frame = Frame(np.min([buckets.bounds[k][0] for k in keys], axis=0), units.metres)
    report(progress, 0.05, "ground")
    terrain = _terrain(buckets, tiles, frame, opts)
    voxels = sum(int(_step(tiles, "voxels", k, lambda k: _voxels(buckets, k, frame, opts))
                     ["voxels"]) for k in keys)
    thinned = n_points / max(voxels, 1) >= THIN_ABOVE
    link = opts.link_distance
    if link is None:
        radii = [_step(tiles, "radius", k, lambda k: _radii(buckets, k, frame, opts, thinned)
                       )["radius"] for k in keys]
        link = LINK_FACTOR * float(np.median(np.concatenate(radii)))
    run = replace(opts, link_distance=link)
    for n, key in enumerate(keys):
        if not tiles.done("classified", key):
            tiles.save("classified", key, **_classify_tile(
                buckets, key, frame, terrain, run, thinned, reach, most, names))
            release_memory()
        report(progress, 0.1 + 0.85 * (n + 1) / len(keys),
               f"classified tile {n + 1}/{len(keys)}")
    fine, building_id, confidence = _assemble(tiles, keys, buckets.n_points)
    report(progress, 1.0, "done")
    return Classification(
        classification=to_asprs(fine) if asprs else fine.copy(), component=fine,
        building_id=building_id, class_confidence=confidence, method="geometric", asprs=asprs,
        options=asdict(opts),
        details={"crs_units": units.summary(), "buildings": int(building_id.max()),
                 "link_distance": link, "feature_points": voxels if thinned else n_points,
                 "tiles": len(keys), "tile_size": size, "halo": float(halo)})


def _step(tiles: TileState, step: str, key: tuple[int, int], work: Any
          ) -> dict[str, np.ndarray]:
    """Tile ``key``'s result of ``step``: loaded when finished, else ``work(key)`` saved."""
    if not tiles.done(step, key):
        tiles.save(step, key, **work(key))
    return tiles.load(step, key)


def _records(chunk: Any, names: set[str]) -> np.ndarray:
    """:data:`RECORD` of laspy points (colour 0 and temperature NaN where the cloud has
    none; ``index`` left to the caller)."""
    rec = np.zeros(len(chunk), RECORD)
    rec["xyz"] = las_xyz(chunk)
    if {"red", "green", "blue"} <= names:
        rec["rgb"] = np.column_stack([chunk.red, chunk.green, chunk.blue])
    dims = {n: np.asarray(chunk[n]) for n in ("thermal_mean", "thermal_count") if n in names}
    t = fused_temperature(Cloud(xyz=rec["xyz"], dims=dims))
    rec["thermal"] = np.nan if t is None else t
    return rec


def _terrain(buckets: TilePoints, tiles: TileState, frame: Frame, o: GeometricOptions
             ) -> tuple[np.ndarray, tuple[float, float]]:
    """The whole cloud's filtered terrain, from its lowest point per cell streamed from the
    tiles: the core's raster of the cloud is that of one point per occupied cell at the cell's
    centre and height, with the cloud's extreme points (higher than their cells' lowest) for
    its extent (``terrain`` in ``crates/fusion/src/ground.rs``)."""
    target = tiles.folder / "terrain.npz"
    if target.exists():
        with np.load(target) as z:
            return z["terrain"], (float(z["origin"][0]), float(z["origin"][1]))
    keys = buckets.tiles()
    top = (np.max([buckets.bounds[k][1] for k in keys], axis=0) - frame.origin) * frame.metres
    c = o.ground_cell
    nx, ny = int(top[0] / c) + 1, int(top[1] / c) + 1
    lowest = np.full(nx * ny, np.inf)
    extremes = []
    for key in keys:
        p = frame.local(buckets.read(key))
        col = np.minimum((p[:, 0] / c).astype(np.int64), nx - 1)
        row = np.minimum((p[:, 1] / c).astype(np.int64), ny - 1)
        np.minimum.at(lowest, row * nx + col, p[:, 2])
        extremes.append(p[[p[:, 0].argmin(), p[:, 1].argmin(), p[:, 0].argmax(),
                           p[:, 1].argmax()]])
    cell = np.flatnonzero(np.isfinite(lowest))
    centres = np.column_stack([(cell % nx + 0.5) * c, (cell // nx + 0.5) * c, lowest[cell]])
    ext = np.concatenate(extremes)
    pick = [ext[:, 0].argmin(), ext[:, 1].argmin(), ext[:, 0].argmax(), ext[:, 1].argmax()]
    terrain, origin = terrain_raster(np.concatenate([centres, ext[pick]]),
                                     **ground_options(o))
    with state_file(target) as tmp, open(tmp, "wb") as fh:
        np.savez(fh, terrain=terrain, origin=np.asarray(origin))
    return terrain, origin


def _with_halo(buckets: TilePoints, key: tuple[int, int], reach: float
               ) -> tuple[np.ndarray, np.ndarray]:
    """The records of tile ``key`` and those within ``reach`` (CRS units) of it, in the input
    order (the whole cloud's order of the same points: sums and ties as untiled), and which
    are the tile's own."""
    lo, hi = buckets.grid.box(key, reach)
    own = buckets.read(key)
    pts = np.concatenate([own, buckets.read_box(lo, hi, skip=key)])
    order = np.argsort(pts["index"], kind="stable")
    mine = np.zeros(len(pts), bool)
    mine[:len(own)] = True
    return pts[order], mine[order]


def _voxels(buckets: TilePoints, key: tuple[int, int], frame: Frame, o: GeometricOptions
            ) -> dict[str, np.ndarray]:
    """How many voxels of ``feature_spacing`` have their representative in tile ``key``."""
    pts, own = _with_halo(buckets, key, VOXEL_HALO * o.feature_spacing / frame.metres)
    thin = thin_to_spacing(frame.local(pts), o.feature_spacing, always=True)
    n = int(own.sum() if thin is None else own[thin.representative].sum())
    return {"voxels": np.int64(n)}


def _radii(buckets: TilePoints, key: tuple[int, int], frame: Frame, o: GeometricOptions,
           thinned: bool) -> dict[str, np.ndarray]:
    """The distance to the ``k``-th neighbour of tile ``key``'s points (its voxels'
    representatives when ``thinned``) among the whole cloud's."""
    halo = 2.0
    while True:
        pts, own = _with_halo(buckets, key, halo / frame.metres)
        local = frame.local(pts)
        thin = thin_to_spacing(local, o.feature_spacing, always=thinned)
        rep = np.arange(len(local)) if thin is None else thin.representative
        radius = neighbourhoods(local[rep], int(o.k)).radius
        mine = own[rep]
        lo, hi = buckets.grid.box(key, halo / frame.metres)
        xy = pts["xyz"][rep[mine], :2]
        margin = np.minimum(xy - lo, hi - xy).min(axis=1) * frame.metres
        if len(pts) == buckets.n_points or np.all(
                radius[mine] < margin - VOXEL_HALO * o.feature_spacing):
            return {"radius": radius[mine]}
        halo *= 2


def _classify_tile(buckets: TilePoints, key: tuple[int, int], frame: Frame,
                   terrain: tuple[np.ndarray, tuple[float, float]], o: GeometricOptions,
                   thinned: bool, reach: float, most: int | None, names: set[str]
                   ) -> dict[str, np.ndarray]:
    """Labels of tile ``key``'s points, classified with its halo; and the building numbers
    this run gives the points of other tiles near it (for the merge)."""
    pts, own = _with_halo(buckets, key, reach)
    if most is not None and len(pts) > most:
        raise InputError(f"tile {key} with its halo holds {len(pts)} points, more than "
                         f"--memory-limit allows ({most})",
                         fix="give a smaller --tile-size or a larger --memory-limit")
    local = frame.local(pts)
    h = heights_on(terrain[0], terrain[1], o.ground_cell, local)
    rgb = pts["rgb"] if {"red", "green", "blue"} <= names else None
    thermal = pts["thermal"].astype(np.float64) if "thermal_mean" in names else None
    labels = classify_geometric(local, o, rgb=rgb, thermal=thermal, heights=h,
                                thinned=thinned)
    lo, hi = buckets.grid.box(key, reach / 2)
    xy = pts["xyz"][:, :2]
    near = ~own & np.all((xy >= lo) & (xy < hi), axis=1)
    return {"index": pts["index"][own], "class": labels.classification[own],
            "building": labels.building_id[own], "confidence": labels.confidence[own],
            "near_index": pts["index"][near], "near_building": labels.building_id[near]}


#: Share of the points of a building in a tile's halo (in either tile's run, the smaller of
#: the two) that two buildings must have in common to be one: a few points that the runs
#: give to the other house of a party wall link no houses.
SHARED = 0.5


def _links(mine: np.ndarray, theirs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The pairs of building nodes one building: those of the points of a tile's halo in this
    tile's run (``mine``) and in their own tile's (``theirs``; 0 = no building), linked where
    they share :data:`SHARED` of the smaller one's points there."""
    both = (mine > 0) & (theirs > 0)
    if not both.any():
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    pairs, shared = np.unique(np.column_stack([mine[both], theirs[both]]), axis=0,
                              return_counts=True)
    ours, n_ours = np.unique(mine[mine > 0], return_counts=True)
    other, n_other = np.unique(theirs[theirs > 0], return_counts=True)
    smaller = np.minimum(n_ours[np.searchsorted(ours, pairs[:, 0])],
                         n_other[np.searchsorted(other, pairs[:, 1])])
    ok = shared >= SHARED * smaller
    return pairs[ok, 0], pairs[ok, 1]


def _assemble(tiles: TileState, keys: list[tuple[int, int]], n: int
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The finished tiles' labels in the input order, building numbers merged across tiles
    (see the module docstring, step 5)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    fine = np.zeros(n, np.uint8)
    confidence = np.zeros(n, np.float32)
    node = np.zeros(n, np.int64)  # 0: no building, else offset of the tile + its number
    offsets = []
    total = 0
    for key in keys:
        t = tiles.load("classified", key)
        idx, b = t["index"], t["building"].astype(np.int64)
        fine[idx], confidence[idx] = t["class"], t["confidence"]
        node[idx] = np.where(b > 0, b + total, 0)
        offsets.append(total)
        total += int(max(b.max(initial=0), t["near_building"].max(initial=0)))
    a, z = [], []
    for key, off in zip(keys, offsets, strict=True):
        t = tiles.load("classified", key)
        pair = _links(np.where(t["near_building"] > 0, t["near_building"] + off, 0),
                      node[t["near_index"]])
        a.append(pair[0])
        z.append(pair[1])
    none = [np.zeros(0, np.int64)]
    a_, z_ = np.concatenate(a + none), np.concatenate(z + none)
    graph = coo_matrix((np.ones(len(a_), np.int8), (a_, z_)), shape=(total + 1, total + 1))
    _, group = connected_components(graph, directed=False)
    building = np.zeros(n, np.uint32)
    has = node > 0
    g = group[node[has]]
    # number the groups by decreasing size, ties by their first point in the input order
    size = np.bincount(g, minlength=total + 1)
    first = np.full(total + 1, n, np.int64)
    np.minimum.at(first, g, np.flatnonzero(has))
    used = np.flatnonzero(size)
    order = used[np.lexsort((first[used], -size[used]))]
    number = np.zeros(total + 1, np.uint32)
    number[order] = np.arange(1, len(order) + 1)
    building[has] = number[g]
    return fine, building, confidence
