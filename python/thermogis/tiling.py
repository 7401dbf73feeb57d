"""Tiles for out-of-core work on a cloud: a square grid in x/y, the cloud streamed into one
bucket file per tile, points read back by box, and a resumable state folder.

Generic (no fusion in here): ``fuse --tile-size`` (:mod:`thermogis.tiled_fusion`),
``classify --tile-size`` (:mod:`thermogis.tiled_classify`) and ``audit --tile-size``
(:mod:`thermogis.tiled_audit`) use it (issue 16, item 5; their options:
:mod:`thermogis.cli.tiles`). A bucket
holds, per point, its index in the input order, its coordinates (the caller's frame, f64) and
its normal (NaN when the input has none), or the fields of a caller's own record, so memory
stays O(the points of the tiles in use). A COPC or EPT input is not bucketed: its tiles are
read by bounds from its octree (:func:`tile_points`, :mod:`thermogis.tile_sources`).
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import re
import secrets
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from .errors import InputError

#: One bucket record: input index, coordinates, normal.
RECORD = np.dtype([("index", "<i8"), ("xyz", "<f8", 3), ("normal", "<f8", 3)])
CHUNK = 1_000_000
_UNITS = {"": 1, "b": 1, "kb": 10**3, "mb": 10**6, "gb": 10**9, "tb": 10**12,
          "kib": 2**10, "mib": 2**20, "gib": 2**30, "tib": 2**40}


def parse_memory(text: str, option: str = "--memory-limit") -> int:
    """Bytes of ``"4GB"``, ``"500MB"``, ``"2GiB"`` or a plain number of bytes."""
    m = re.fullmatch(r"\s*([0-9]*\.?[0-9]+)\s*([a-zA-Z]*)\s*", str(text))
    if m is None or m.group(2).lower() not in _UNITS or float(m.group(1)) <= 0:
        raise InputError(f"{option} {text!r} is not an amount of memory",
                         fix="give e.g. 4GB, 500MB or 2GiB")
    return int(float(m.group(1)) * _UNITS[m.group(2).lower()])


def check_tile_size(size: float, option: str = "--tile-size") -> float:
    """A finite tile side > 0 (in the cloud's CRS units, metres for a projected CRS)."""
    s = float(size)
    if not (s > 0 and math.isfinite(s)):
        raise InputError(f"{option} must be a positive length in the cloud's CRS units, "
                         f"got {size}", fix="give e.g. 100")
    return s


def check_las(path: Path, what: str) -> None:
    """Refuse a cloud that is not LAS/LAZ: ``what`` (e.g. "tiled fusion") streams the file."""
    if Path(path).suffix.lower() not in (".las", ".laz"):
        raise InputError(f"{what} streams LAS/LAZ clouds", path=path,
                         fix="convert the cloud to LAZ (e.g. thermogis convert) or leave out "
                             "--tile-size")


@dataclass(frozen=True)
class LasHeader:
    """What the tiled steps read from a LAS/LAZ header before the points."""

    crs: Any  # pyproj.CRS or None (absent or unparseable, as read_cloud has it)
    names: set[str]  # the point dimensions
    mins: np.ndarray  # (3,) f64
    maxs: np.ndarray
    n_points: int
    vlrs: list[Any]


def read_header(path: Path) -> LasHeader:
    """The header of the LAS/LAZ file ``path`` (laspy)."""
    import laspy

    with laspy.open(path) as reader:
        header = reader.header
        try:
            crs = header.parse_crs(prefer_wkt=True)
        except Exception:  # noqa: BLE001 - as read_cloud: an unparseable CRS is absent
            crs = None
        return LasHeader(crs, set(header.point_format.dimension_names),
                         np.asarray(header.mins, np.float64),
                         np.asarray(header.maxs, np.float64), int(header.point_count),
                         list(header.vlrs))


@dataclass(frozen=True)
class TileGrid:
    """Square tiles of side ``size`` in x/y from ``origin``; tile ``(i, j)`` covers
    ``origin + [i, i + 1) · size`` in x and ``[j, j + 1) · size`` in y, every z."""

    origin: tuple[float, float]
    size: float

    def keys(self, xy: np.ndarray) -> np.ndarray:
        """Tile ``(i, j)`` of each point (N, 2) as an (N, 2) int64 array."""
        return np.floor((np.asarray(xy)[:, :2] - np.asarray(self.origin)) / self.size
                        ).astype(np.int64)

    def box(self, key: tuple[int, int], halo: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper x/y corners of tile ``key`` grown by ``halo``."""
        lo = np.asarray(self.origin) + np.asarray(key, np.float64) * self.size
        return lo - halo, lo + self.size + halo

    def near(self, key: tuple[int, int], halo: float) -> list[tuple[int, int]]:
        """Tiles meeting tile ``key`` grown by ``halo``."""
        r = math.ceil(halo / self.size)
        i, j = key
        return [(i + a, j + b) for a in range(-r, r + 1) for b in range(-r, r + 1)]


class TilePoints(Protocol):
    """A cloud's points by tile (:class:`Buckets`, or
    :class:`thermogis.tile_sources.NodeTiles` for COPC/EPT): each tile's bounds, the points'
    count, the tiles holding points, a tile's records and a box's."""

    grid: TileGrid
    bounds: dict[tuple[int, int], tuple[np.ndarray, np.ndarray]]
    n_points: int

    def tiles(self) -> list[tuple[int, int]]:
        """The tiles holding points, in x-then-y order."""
        ...

    def read(self, key: tuple[int, int]) -> np.ndarray:
        """The records of tile ``key`` in the input order."""
        ...

    def read_box(self, lo: np.ndarray, hi: np.ndarray, skip: tuple[int, int] | None = None
                 ) -> np.ndarray:
        """The records with lo ≤ x, y < hi, tile ``skip`` left out."""
        ...


def name(key: tuple[int, int]) -> str:
    """File stem of a tile."""
    return f"{key[0]}_{key[1]}"


class Buckets:
    """The points of a cloud split by tile into ``folder/<i>_<j>.bin`` files of ``record``
    (:data:`RECORD` by default; any record with an ``index`` and an ``xyz`` field)."""

    def __init__(self, folder: Path, grid: TileGrid, record: np.dtype = RECORD) -> None:
        self.folder, self.grid, self.record = folder, grid, record
        index = json.loads((folder / "index.json").read_text()) if (folder / "index.json"
                                                                    ).exists() else {}
        self.bounds: dict[tuple[int, int], tuple[np.ndarray, np.ndarray]] = {
            tuple(map(int, k.split("_"))): (np.array(v[0]), np.array(v[1]))  # type: ignore[misc]
            for k, v in index.get("tiles", {}).items()}
        self.n_points: int = index.get("points", 0)

    @property
    def complete(self) -> bool:
        """Whether the whole cloud has been bucketed (index.json written last)."""
        return (self.folder / "index.json").exists()

    def fill_records(self, chunks: Iterator[np.ndarray]) -> None:
        """Stream chunks of records (input order; their ``index`` is set here) into the
        bucket files."""
        self.folder.mkdir(exist_ok=True)
        for f in self.folder.glob("*.bin"):  # an interrupted earlier fill
            f.unlink()
        start = 0
        lo: dict[tuple[int, int], np.ndarray] = {}
        hi: dict[tuple[int, int], np.ndarray] = {}
        for rec in chunks:
            xyz = rec["xyz"]
            rec["index"] = np.arange(start, start + len(xyz))
            start += len(xyz)
            keys = self.grid.keys(xyz)
            order = np.lexsort((keys[:, 1], keys[:, 0]))
            k_sorted = keys[order]
            cut = np.flatnonzero(np.any(np.diff(k_sorted, axis=0) != 0, axis=1)) + 1
            for part in np.split(order, cut):
                key = (int(keys[part[0], 0]), int(keys[part[0], 1]))
                with open(self.folder / f"{name(key)}.bin", "ab") as fh:
                    rec[part].tofile(fh)
                p = xyz[part]
                lo[key] = np.minimum(lo.get(key, p.min(0)), p.min(0))
                hi[key] = np.maximum(hi.get(key, p.max(0)), p.max(0))
        self.bounds = {k: (lo[k], hi[k]) for k in lo}
        self.n_points = start
        index = {"points": start,
                 "tiles": {name(k): [lo[k].tolist(), hi[k].tolist()] for k in sorted(lo)}}
        with state_file(self.folder / "index.json") as tmp:
            tmp.write_text(json.dumps(index))

    def tiles(self) -> list[tuple[int, int]]:
        """The tiles holding points, in x-then-y order."""
        return sorted(self.bounds)

    def read(self, key: tuple[int, int]) -> np.ndarray:
        """The records of tile ``key`` (empty when it has none)."""
        path = self.folder / f"{name(key)}.bin"
        if key not in self.bounds or not path.exists():
            return np.empty(0, self.record)
        return np.fromfile(path, self.record)

    def read_box(self, lo: np.ndarray, hi: np.ndarray, skip: tuple[int, int] | None = None
                 ) -> np.ndarray:
        """The records with lo ≤ x, y < hi (x/y corners), tile ``skip`` left out."""
        keys = self.grid.keys(np.array([lo, hi]))
        parts = []
        for i in range(keys[0, 0], keys[1, 0] + 1):
            for j in range(keys[0, 1], keys[1, 1] + 1):
                if (i, j) == skip or (i, j) not in self.bounds:
                    continue
                r = self.read((i, j))
                xy = r["xyz"][:, :2]
                parts.append(r[np.all((xy >= lo) & (xy < hi), axis=1)])
        return np.concatenate(parts) if parts else np.empty(0, self.record)


def point_records(chunk: Any, offset: np.ndarray) -> np.ndarray:
    """:data:`RECORD` of laspy points (``index`` left to the caller): coordinates minus
    ``offset`` (f64) and the normals when the points have them (NaN else)."""
    from .cloud import las_xyz

    names = set(chunk.point_format.dimension_names)
    trio = next((t for t in (("normal_x", "normal_y", "normal_z"), ("nx", "ny", "nz"))
                 if set(t) <= names), None)
    rec = np.empty(len(chunk), RECORD)
    rec["xyz"] = las_xyz(chunk) - offset
    rec["normal"] = np.nan if trio is None else np.column_stack(
        [np.asarray(chunk[n], np.float64) for n in trio])
    return rec


def tile_points(path: Path, folder: Path, grid: TileGrid, record: np.dtype,
                convert: Callable[[Any], np.ndarray], chunk_size: int = CHUNK,
                offset: np.ndarray | None = None) -> TilePoints:
    """The tiles of the cloud at ``path`` in ``folder``, with ``convert`` making the caller's
    ``record`` of laspy points (coordinates minus ``offset``): a LAS/LAZ streamed once into
    :class:`Buckets`, a COPC or EPT read by bounds (:class:`thermogis.tile_sources.NodeTiles`:
    the tiles' bounds scanned once); both give ``bounds``, ``n_points``, ``tiles()``, ``read``
    and ``read_box``. Done already when ``folder`` holds a finished split or scan (a resumed
    run, a worker)."""
    from .tile_sources import NodeTiles, cache_points, cloud_kind, open_nodes

    if cloud_kind(path) in ("copc", "ept"):
        tiles = NodeTiles(folder, grid, open_nodes(path), record, convert,
                          cache_points(chunk_size), offset)
        if not tiles.complete:
            tiles.scan()
        return tiles
    buckets = Buckets(folder, grid, record)
    if not buckets.complete:
        buckets.fill_records(convert(c) for c in las_point_chunks(path, chunk_size))
    return buckets


def las_point_chunks(path: Path, size: int = CHUNK) -> Iterator[Any]:
    """A LAS/LAZ file's point records (laspy ``ScaleAwarePointRecord``) in input order,
    ``size`` at a time; an unreadable file is a :class:`~thermogis.errors.FormatError`."""
    import laspy

    from .cloud import las_read_errors

    try:
        with laspy.open(path) as reader:
            yield from reader.chunk_iterator(size)
    except las_read_errors() as e:
        from .errors import FormatError

        raise FormatError(f"not a readable LAS/LAZ file ({e})", path=path,
                          fix="check the file (e.g. with lasinfo) or re-export it") from None


@contextlib.contextmanager
def state_file(target: Path) -> Iterator[Path]:
    """A temporary path beside ``target``, renamed onto it on success: state that must
    outlive a failed run (so it is not recorded in the run, unlike
    :func:`thermogis.atomic.atomic_path`), never seen half-written."""
    tmp = target.with_name(f".{target.name}.{secrets.token_hex(4)}.part{target.suffix}")
    try:
        yield tmp
        os.replace(tmp, target)
    finally:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()


def read_params(folder: Path) -> dict[str, Any]:
    """The parameters of the run whose state ``folder`` holds."""
    try:
        params = json.loads((folder / "params.json").read_text())
    except (OSError, ValueError):
        params = None
    if not isinstance(params, dict):
        raise InputError("the tile state's params.json is unreadable", path=folder,
                         fix="remove the folder to start afresh")
    return params


class TileState:
    """A resumable run's folder: ``params.json`` (the run's parameters) and one file per
    finished tile and step (``<step>/<i>_<j>.npz``)."""

    def __init__(self, folder: Path, params: dict[str, Any]) -> None:
        self.folder = folder
        p = folder / "params.json"
        if folder.exists():
            if not p.exists():
                raise InputError("is not a tile state folder (no params.json)", path=folder,
                                 fix="give a new --state folder or remove this one")
            old = read_params(folder)
            if old != json.loads(json.dumps(params)):
                diff = sorted(k for k in set(old) | set(params) if old.get(k) != params.get(k))
                raise InputError(f"the tile state is of a run with other parameters "
                                 f"({', '.join(diff)})", path=folder,
                                 fix="rerun with the same parameters, or remove the folder "
                                     "to start afresh")
        else:
            parent = folder.parent
            if not parent.is_dir():
                raise InputError("the state folder's parent does not exist", path=folder,
                                 fix="create it first or give another --state")
            folder.mkdir()
            with state_file(p) as tmp:
                tmp.write_text(json.dumps(params, indent=1, sort_keys=True))

    def path(self, step: str, key: tuple[int, int]) -> Path:
        """The file of tile ``key``'s ``step``."""
        return self.folder / step / f"{name(key)}.npz"

    def done(self, step: str, key: tuple[int, int]) -> bool:
        """Whether tile ``key`` finished ``step``."""
        return self.path(step, key).exists()

    def save(self, step: str, key: tuple[int, int], **arrays: np.ndarray) -> None:
        """Record tile ``key``'s result of ``step`` (atomically)."""
        target = self.path(step, key)
        target.parent.mkdir(exist_ok=True)
        with state_file(target) as tmp:
            with open(tmp, "wb") as fh:
                np.savez(fh, **arrays)

    def load(self, step: str, key: tuple[int, int]) -> dict[str, np.ndarray]:
        """Tile ``key``'s result of ``step``."""
        with np.load(self.path(step, key)) as z:
            return {k: z[k] for k in z.files}


#: Bytes per point of a chunk streamed from or to LAS/LAZ (the record, its coordinates, the
#: bucket record and laspy's copies), measured on the box scene (tests/test_fusion_tiled.py).
CHUNK_BYTES = 400


def chunk_points(limit: int | None, baseline: int) -> int:
    """Points per LAS/LAZ chunk under ``limit`` bytes (a quarter of what is free)."""
    if limit is None:
        return CHUNK
    return int(min(CHUNK, max(10_000, (limit - baseline) // 4 // CHUNK_BYTES)))


def _libc() -> Any:
    import ctypes
    import ctypes.util

    return ctypes.CDLL(ctypes.util.find_library("c"))


def limit_arenas() -> None:
    """One malloc arena for all threads (glibc ``mallopt(M_ARENA_MAX, 1)``): the core's
    worker threads otherwise keep freed memory in arenas of their own, resident between
    tiles (on the box scene 142 → 133 MiB peak under a 130 MB limit)."""
    try:
        _libc().mallopt(-8, 1)  # M_ARENA_MAX
    except (OSError, AttributeError, TypeError):  # pragma: no cover - not glibc
        pass


def release_memory() -> None:
    """Give the heap's free pages back to the system after a tile (glibc's ``malloc_trim``):
    otherwise freed fusers stay resident and the next tile's peak comes on top of them."""
    try:
        _libc().malloc_trim(0)
    except (OSError, AttributeError, TypeError):  # pragma: no cover - not glibc
        pass


def current_rss() -> int:
    """Resident bytes of this process now (Linux /proc; else the peak so far)."""
    try:
        with open("/proc/self/statm") as fh:
            return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    except OSError:  # pragma: no cover - not Linux
        import resource

        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
