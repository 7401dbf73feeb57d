"""``audit`` on tiles, out of core and resumable (issue 16, item 5).

The cloud is streamed from LAS/LAZ (:func:`thermogis.tiling.las_point_chunks`) into the tiles
of a :class:`~thermogis.tiling.TileGrid` (:mod:`thermogis.tiling`, the one tiling ``fuse`` and
``classify`` use), one :data:`~thermogis.audit.per_building.RECORD` per point (coordinates,
normal, fine class, building number — the cloud's ``building_id`` or the footprint layer's —
and the fused temperature). Then:

1. **Buildings.** One pass over the tiles gathers each building's box and point count
   (:class:`~thermogis.audit.per_building.Extent`).
2. **Per building** (in increasing number). Its context — the points of its box grown by the
   reach of the ground band, edge margin and exclusion distance — is read from the tiles it
   touches, in the input order, and audited by the untiled audit's own kernel
   (:func:`thermogis.audit.per_building.audit_building`): surfaces, temperatures, anomalies.
   Memory holds the largest context plus one tile, and the per-point ids (12 bytes a point).
3. **Assembly** (global, small). Ids are numbered through the buildings, the surfaces are
   screened together with the untiled run's seeded draws, and the outputs are written as the
   untiled audit writes them, ``audited.laz`` streamed in the input order.

So every output equals the untiled audit's (tests/test_audit_tiled.py). Each finished
building is a file in the state folder (``<out>.tiles/``), so an interrupted run continues from
its finished buildings; a state of other parameters is refused.
"""

from __future__ import annotations

import hashlib
import math
import os
import pickle
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from .audit import per_building as pb
from .audit.edges import EDGE_MARGIN, check_margin
from .audit.result import AuditResult, Conditions
from .errors import InputError
from .progress import ProgressCallback, report
from .tiling import (
    Buckets,
    TileGrid,
    TileState,
    check_las,
    check_tile_size,
    chunk_points,
    current_rss,
    las_point_chunks,
    limit_arenas,
    read_header,
    read_params,
    release_memory,
    state_file,
)

#: Bytes the audit holds per point of a building's context (its records and all that the
#: kernel builds on them): 2 550 B measured on the simulated campus sampled at 0.2 m (peak RSS
#: while a building is audited over the RSS before it, per point of its context, 47 000 to
#: 55 000 points), with a margin.
AUDIT_BYTES = 2600
#: Bytes per point held for the whole cloud: the three per-point ids.
RESULT_BYTES = 12
#: How much denser than the cloud's mean a tile may be when its size is chosen.
DENSITY_MARGIN = 2.0


def plan(limit: int | None, baseline: int, n_points: int) -> tuple[int | None, int | None]:
    """The most points of a tile and of a building's context under ``limit`` bytes
    (``baseline``: what the process holds already); refuses a limit that leaves no room."""
    if limit is None:
        return None, None
    held = baseline + RESULT_BYTES * n_points
    free = limit - held
    tile = int(free * 0.25 // pb.RECORD.itemsize)
    context = int(free * 0.9 // AUDIT_BYTES)
    if free <= 0 or context < 10_000:
        raise InputError(
            f"--memory-limit {limit / 1e6:.0f} MB leaves no room for a tile (the process "
            f"holds {held / 1e6:.0f} MB with the cloud's ids)",
            fix=f"give at least {math.ceil((held + 10_000 * AUDIT_BYTES / 0.9) / 1e6)} MB")
    return tile, context


def audit_tiled(cloud_path: str | os.PathLike[str], out_dir: str | os.PathLike[str], *,
                tile_size: float | None, state: str | os.PathLike[str],
                memory_limit: int | None = None, footprints: Any = None,
                conditions: Conditions | None = None, anomaly_options: Any = None,
                method: str | None = None, samples: int = 2000, seed: int = 0,
                edge_margin: float = EDGE_MARGIN, overwrite: bool = False,
                progress: ProgressCallback | None = None) -> AuditResult:
    """:func:`thermogis.audit` of a LAS/LAZ cloud on tiles (module docs); the same outputs.

    ``tile_size`` in CRS units (None: chosen from ``memory_limit`` and the point density);
    ``state`` the folder of finished buildings (created, or resumed when its parameters
    match); ``memory_limit`` bytes the process may hold (None: no limit). The other
    parameters are :func:`thermogis.audit`'s.
    """
    from .atomic import check_folder, output_run

    with output_run() as run:
        if overwrite:
            run.overwrite = True
        margin = check_margin(edge_margin, where="--edge-margin")  # before the work
        path, out = Path(cloud_path), Path(out_dir)
        prints = _footprints(footprints)
        check_folder(out, [path, *([prints.path] if prints and prints.path else [])],
                     names=_outputs())
        return _audit(path, out, tile_size, Path(state), memory_limit, prints,
                      conditions or Conditions(), anomaly_options, method, samples, seed,
                      margin, progress)


def _outputs() -> tuple[str, ...]:
    from .audit.run import OUTPUTS

    return OUTPUTS


def _footprints(footprints: Any) -> Any:
    from .audit.buildings import as_footprints

    return as_footprints(footprints)


def _audit(path: Path, out: Path, tile_size: float | None, state: Path,
           memory_limit: int | None, prints: Any, conditions: Conditions,
           anomaly_options: Any, method: str | None, samples: int, seed: int,
           edge_margin: float, progress: ProgressCallback | None) -> AuditResult:

    from .atomic import check_folder
    from .audit import buildings as bld
    from .audit.run import (
        building_source,
        finish,
        pictures_of,
        require_thermal,
        screening_method,
        write_outputs,
    )
    from .units import crs_units

    check_las(path, "the tiled audit")
    from .errors import require_file

    require_file(path, what="a point-cloud file", fix="check the IN path")
    header = read_header(path)
    crs, names, lo, hi = header.crs, header.names, header.mins, header.maxs
    n_points, vlrs = header.n_points, header.vlrs
    require_thermal(names, path)
    if prints is not None:
        bld.check_crs(prints, crs, path)
    metres = crs_units(crs, path).metres
    if memory_limit is not None:
        limit_arenas()
    import scipy.spatial  # noqa: F401 - what the audit loads, loaded before the baseline

    from . import _fusion  # noqa: F401

    most_tile, most_context = plan(memory_limit, current_rss(), n_points)
    if tile_size is None and (state / "params.json").exists():  # resume: keep its tiles
        tile_size = read_params(state).get("tile_size")
    if tile_size is None:
        if most_tile is None:
            raise InputError("give --tile-size or --memory-limit", fix="e.g. --tile-size 100")
        density = n_points / max(float(np.prod(hi[:2] - lo[:2])), 1e-9)
        tile_size = math.sqrt(most_tile / DENSITY_MARGIN / density)
    size = check_tile_size(tile_size)
    grid = TileGrid((float(np.floor(lo[0])), float(np.floor(lo[1]))), size)
    tiles = TileState(state, _params(path, grid, prints, edge_margin, anomaly_options))
    buckets = Buckets(tiles.folder / "points", grid, pb.RECORD)
    report(progress, 0.0, "splitting the cloud into tiles")
    if not buckets.complete:
        buckets.fill_records(_records(path, crs, names, building_source(prints),
                                      chunk_points(memory_limit, current_rss())))
    report(progress, 0.05, "buildings")
    ext = _extent(tiles, buckets)
    pb.require_envelope(ext, prints is not None, path)
    check_folder(out, [path], names=_outputs() + pictures_of(ext))
    method = screening_method(method)  # before the heavy work
    halo = pb.context_halo(metres, edge_margin, anomaly_options)
    normals = {"normal_x", "normal_y", "normal_z"} <= names or {"nx", "ny", "nz"} <= names
    for i, b in enumerate(ext.ids.tolist()):
        target = _building_file(tiles, b)
        if not target.exists():
            ctx = buckets.read_box(*pb.context_box(ext, i, prints, halo))
            ctx = ctx[np.argsort(ctx["index"], kind="stable")]
            if most_context is not None and len(ctx) > most_context:
                raise InputError(f"building {b} with its surroundings holds {len(ctx)} points, "
                                 f"more than --memory-limit allows ({most_context})",
                                 fix="give a larger --memory-limit")
            ba = pb.audit_building(ctx, b, footprints=prints, metres=metres, normals=normals,
                                   edge_margin=edge_margin, anomaly_options=anomaly_options)
            del ctx
            _save(target, ba)
            release_memory()
        report(progress, 0.1 + 0.6 * (i + 1) / len(ext.ids),
               f"audited building {i + 1}/{len(ext.ids)}")
    result = finish((_light(_load(_building_file(tiles, b))) for b in ext.ids.tolist()),
                    buckets.n_points, crs, conditions, method, samples, seed, edge_margin)

    def write_laz(target: Path, summary: dict[str, Any]) -> None:
        import warnings

        from .audit.run import id_extra_bytes
        from .cloud import write_chunks

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # what LAS cannot keep is listed in the summary
            write_chunks(target, path, summary, chunk_points(memory_limit, current_rss()),
                         extra_bytes=id_extra_bytes(result))

    def points_of(b: int) -> tuple[np.ndarray, np.ndarray]:
        ba = _load(_building_file(tiles, b))
        return ba.xyz, result.surface_id[ba.index]

    write_outputs(out, result, method, source=path, vlrs=vlrs, write_laz=write_laz,
                  points_of=points_of, progress=progress)
    report(progress, 1.0, "done")
    return result


def _params(path: Path, grid: TileGrid, prints: Any, edge_margin: float,
            anomaly_options: Any) -> dict[str, Any]:
    """What the state's buildings depend on (the conditions and the screening do not: they
    are applied at the end)."""
    from .audit.anomalies import AnomalyOptions

    st = os.stat(path)
    params: dict[str, Any] = {
        "cloud": str(path.resolve()), "cloud_bytes": st.st_size, "cloud_mtime": st.st_mtime_ns,
        "tile_size": grid.size, "origin": list(grid.origin), "edge_margin": edge_margin,
        "anomaly_options": asdict(anomaly_options or AnomalyOptions()), "format": 1,
        "footprints": None}
    if prints is not None:
        digest = hashlib.sha256()
        for rings in prints.polygons:
            for ring in rings:
                digest.update(np.ascontiguousarray(ring, np.float64).tobytes())
        digest.update("\0".join(prints.names).encode("utf-8"))
        params["footprints"] = digest.hexdigest()
    return params


def _records(path: Path, crs: Any, names: set[str], building_of: Any, size: int):  # noqa: ANN202
    """The cloud's points as :data:`~thermogis.audit.per_building.RECORD` chunks, read as
    :func:`thermogis.read_cloud` reads them."""
    import laspy

    from .cloud import Cloud, las_xyz

    trios = [t for t in (("normal_x", "normal_y", "normal_z"), ("nx", "ny", "nz"))
             if set(t) <= names]
    trio = trios[-1] if trios else None  # the last, as read_cloud
    header = None
    for chunk in las_point_chunks(path, size):
        if header is None:
            with laspy.open(path) as reader:
                header = reader.header
        las = laspy.LasData(header=header, points=chunk)
        normals = None if trio is None else np.column_stack(
            [np.asarray(las[n], np.float64) for n in trio])
        part = Cloud(xyz=las_xyz(las), crs=crs,
                     classification=np.asarray(las.classification, np.uint8), normals=normals,
                     las=las, path=path)
        yield pb.cloud_records(part, building_of)


def _extent(tiles: TileState, buckets: Buckets) -> pb.Extent:
    """The buildings' boxes, gathered over the tiles once (then kept in the state)."""
    target = tiles.folder / "extent.pkl"
    if target.exists():
        return _load(target)
    ext = pb.Extent.of(buckets.read(k) for k in buckets.tiles())
    _save(target, ext)
    return ext


def _building_file(tiles: TileState, building: int) -> Path:
    return tiles.folder / "buildings" / f"{building}.pkl"


def _save(target: Path, value: Any) -> None:
    """Pickle thermogis's own state atomically (its records are plain dataclasses)."""
    target.parent.mkdir(exist_ok=True)
    with state_file(target) as tmp, open(tmp, "wb") as fh:
        pickle.dump(value, fh, protocol=pickle.HIGHEST_PROTOCOL)


def _load(target: Path) -> Any:
    """What :func:`_save` wrote (the state folder is this run's own, see ``params.json``)."""
    with open(target, "rb") as fh:
        return pickle.load(fh)  # noqa: S301 - thermogis's own state, written by _save


def _light(ba: pb.BuildingAudit) -> pb.BuildingAudit:
    """A building's audit without its coordinates (the assembly holds every building)."""
    ba.xyz = np.zeros((0, 3))
    return ba
