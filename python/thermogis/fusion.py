"""``fuse``, ``fuse_sweep`` and ``observe``: thermal images onto a point cloud (DESIGN.md §3).

The work happens in the Rust core (``thermogis._fusion.Fuser``); this module checks inputs,
streams images in batches (memory O(points + batch)), reports progress and packs the result.
``observe`` / ``iter_observations`` also return the core's single observations (point, image,
value, gap, incidence angle, range) for corrections (:mod:`thermogis.corrections`) and studies.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from . import metrics
from .camera import sensor_array
from .cameras import CameraSet
from .cloud import Cloud
from .errors import InputError
from .images import read_temperature
from .observations import Observations
from .progress import ProgressCallback, report
from .units import METRES, CrsUnits, crs_units

Method = Literal["zbuffer", "ray"]
DEFAULT_BATCH = 8
#: Splat size (side of the square a point covers) in local point spacings. Splats larger than a
#: pixel are oriented (surfels), so large splats close holes without hiding grazing surfaces; on
#: the simulated campus 2 gives an envelope RMSE of 0.41 °C at 99.4 % coverage (with the default
#: incidence limit), against 0.89 °C with 1 and no limit.
DEFAULT_SPLAT_SCALE = 2.0
#: Observations seen more obliquely than this (degrees from the surface normal) are dropped:
#: emissivity falls at grazing views (REFERENCE.md §4.5: exclude incidence above about
#: 60–70°). On the simulated campus: envelope RMSE 0.51 → 0.40 °C, coverage 99.4 → 99.1 %.
DEFAULT_MAX_INCIDENCE = 70.0


@dataclass
class FusionResult:
    """Per-point statistics of the thermal observations (NaN where a point was never seen).

    Arrays are named like the LAS extra bytes without their ``thermal_`` prefix; ``sav`` and
    ``emd`` judge the SD distribution (DESIGN.md "Evaluation").
    """

    mean: np.ndarray
    sd: np.ndarray
    count: np.ndarray
    min: np.ndarray
    max: np.ndarray
    angle: np.ndarray
    range: np.ndarray
    sav: float
    emd: float
    method: str
    max_distance: float | None
    observations_per_image: dict[str, int] = field(default_factory=dict)
    units: CrsUnits = METRES
    """The CRS's length unit the core worked in (lengths here are metres all the same)."""
    corrections: tuple[str, ...] = ()
    directional: dict[str, float] | None = None
    """The emissivity correction's settings (:meth:`DirectionalEmissivity.summary`), if used."""

    @property
    def n_observed(self) -> int:
        """Points with at least one observation."""
        return int((self.count > 0).sum())

    @property
    def n_single(self) -> int:
        """Points with exactly one observation (no spread: left out of SAV and EMD)."""
        return int((self.count == 1).sum())

    def summary(self) -> dict[str, Any]:
        """Numbers for reports and the LAS run summary."""
        seen = self.count > 0
        return {
            "method": self.method,
            "max_distance": self.max_distance,
            "points": int(len(self.count)),
            "observed": self.n_observed,
            "single_observation": self.n_single,
            "sd_points": metrics.sd_points(self.count, self.sd),
            "coverage": float(seen.mean()) if len(seen) else 0.0,
            "observations": int(self.count.sum()),
            "sav": _num(self.sav),
            "emd": _num(self.emd),
            "mean_temperature": _num(float(np.nanmean(self.mean))) if seen.any() else None,
            "images": len(self.observations_per_image),
            "crs_units": self.units.summary(),
            "corrections": list(self.corrections),
            **({"directional_emissivity": self.directional} if self.directional else {}),
        }


def _num(v: float) -> float | None:
    return None if v is None or not math.isfinite(v) else float(v)


def _check_distance(max_distance: float | None) -> float | None:
    if max_distance is None:
        return None
    d = float(max_distance)
    if not (d >= 0 and math.isfinite(d)):
        raise InputError(f"max_distance must be a non-negative number of metres: {max_distance}",
                         fix="give e.g. 0.3, or None for no threshold")
    return d


def fuse(
    cloud: Cloud,
    cameras: CameraSet,
    method: Method = "zbuffer",
    max_distance: float | None = 0.3,
    progress: ProgressCallback | None = None,
    *,
    mesh: tuple[np.ndarray, np.ndarray] | None = None,
    sensors: list[str] | None = None,
    batch_size: int = DEFAULT_BATCH,
    splat_scale: float = DEFAULT_SPLAT_SCALE,
    max_incidence: float | None = DEFAULT_MAX_INCIDENCE,
    max_range: float | None = None,
    corrections: Sequence[str] | str = (),
    reflected_temperature: float | None = None,
    refractive_index: float = 1.5,
) -> FusionResult:
    """Fuse the thermal images of ``cameras`` onto ``cloud``.

    Parameters
    ----------
    cloud, cameras
        The RGB cloud (CRS coordinates) and the posed thermal images; the cloud is moved into the
        cameras' local frame by subtracting ``cameras.offset``.
    method
        ``"zbuffer"`` (default) or ``"ray"`` (the seed's method; uses ``mesh`` when given).
    max_distance
        Largest distance (m) a point may lie behind the surface the camera sees, along its
        line of sight (both methods; see the README's fusion paragraph); ``None`` = none.
        Lengths are metres whatever the CRS's unit (feet are converted; a geographic CRS or
        heights in another unit than the plane are refused: :func:`thermogis.units.crs_units`).
    sensors
        Sensors whose images are fused (default: every sensor not used as a rig base, i.e. the
        thermal ones; all images when there is a single sensor).
    mesh
        ``(vertices (N, 3) in CRS coordinates, triangles (M, 3))`` for the ray method (the
        zbuffer method ignores it, with a warning).
    splat_scale
        Splat size in local point spacings (oriented splats; see ``DEFAULT_SPLAT_SCALE``).
    max_incidence, max_range
        Drop observations seen more obliquely than this many degrees from the normal (default
        70°; ``None`` keeps all, as the seed did) or from farther than this many metres.
    corrections
        Any of ``"emissivity"`` (undo the colder reading of oblique views: directional
        emissivity, :mod:`thermogis.directional`), ``"drift"`` (remove a robust per-image
        offset), ``"cos-weight"`` (weight each observation by the cosine of its incidence angle)
        and ``"median"`` (the point's value is the (weighted) median of its observations); see
        :mod:`thermogis.corrections`. With corrections the observations of all images are kept
        until the end (24 bytes each).
    reflected_temperature, refractive_index
        For ``"emissivity"``: the reflected apparent temperature (°C) the images were converted
        with (required) and the surfaces' refractive index (1.5: masonry, paint).

    Returns
    -------
    FusionResult
        Per point, in the cloud's order: ``mean`` (°C, float32, NaN where never seen), ``sd``
        (K), ``count`` (observations), ``min``, ``max`` (°C), ``angle`` (°) and ``range`` (m);
        and ``sav`` and ``emd`` over the points seen at least twice.

    Examples
    --------
    >>> import thermogis
    >>> cloud = thermogis.read_cloud("cloud.laz")
    >>> cameras = thermogis.read_cameras("cameras.json")
    >>> result = thermogis.fuse(cloud, cameras, method="zbuffer", max_distance=0.3)
    >>> result.mean.shape == (len(cloud.xyz),), result.mean.dtype
    (True, dtype('float32'))
    >>> 0 < result.n_observed <= len(cloud.xyz)
    True
    """
    from . import corrections as corr

    names = corr.check(corrections)
    distance = _check_distance(max_distance)
    directional = corr.directional_settings(names, reflected_temperature, refractive_index)
    opts = dict(mesh=mesh, sensors=sensors, batch_size=batch_size, splat_scale=splat_scale,
                max_incidence=max_incidence, max_range=max_range)
    if not names:
        return _fuse(cloud, cameras, method, [distance], progress, **opts)[0]  # type: ignore[arg-type]
    obs = observe(cloud, cameras, method, distance, progress, **opts)  # type: ignore[arg-type]
    result = corr.apply(obs, names, distance, directional)
    result.units = _units(cloud, cameras)  # observations are in metres already
    result.directional = None if directional is None else directional.summary()
    return result


SWEEP_THRESHOLDS: tuple[float | None, ...] = (0.1, 0.2, 0.3, 0.4, 0.5, None)


def fuse_sweep(
    cloud: Cloud,
    cameras: CameraSet,
    thresholds: Sequence[float | None] = SWEEP_THRESHOLDS,
    method: Method = "zbuffer",
    progress: ProgressCallback | None = None,
    *,
    mesh: tuple[np.ndarray, np.ndarray] | None = None,
    sensors: list[str] | None = None,
    batch_size: int = DEFAULT_BATCH,
    splat_scale: float = DEFAULT_SPLAT_SCALE,
    max_incidence: float | None = DEFAULT_MAX_INCIDENCE,
    max_range: float | None = None,
) -> dict[float | None, FusionResult]:
    """Fuse once and keep the result for several ``max_distance`` thresholds (issue 7's sweep).

    Every observation is projected once; its distance to the surface the camera sees (in both
    methods how far the point lies behind that surface's depth buffer, along its line of
    sight) is compared with every threshold, and it counts for each threshold ≥ that distance
    (and for ``None``). Each result equals ``fuse(..., max_distance=t)`` exactly.

    Memory: the core keeps one set of running statistics (48 bytes) per point per threshold,
    i.e. 288 MB for 1 M points and the six default thresholds, on top of what ``fuse`` needs.
    Only the accumulation is repeated per threshold: with the six defaults the z-buffer kernel
    takes about 1.7× the time of one ``fuse`` (not 6×), and the setup (neighbours, normals)
    is done once.

    Returns
    -------
    dict
        ``{threshold: FusionResult}`` in the order given (``None`` = no threshold);
        the other parameters are those of :func:`fuse`.
    """
    checked = list(dict.fromkeys(_check_distance(t) for t in thresholds))
    if not checked:
        raise InputError("no thresholds to sweep", fix="give e.g. (0.1, 0.2, 0.3, None)")
    results = _fuse(cloud, cameras, method, checked, progress, mesh=mesh, sensors=sensors,
                    batch_size=batch_size, splat_scale=splat_scale,
                    max_incidence=max_incidence, max_range=max_range)
    return dict(zip(checked, results, strict=True))


def _fuse(
    cloud: Cloud,
    cameras: CameraSet,
    method: Method,
    thresholds: list[float | None],
    progress: ProgressCallback | None,
    *,
    mesh: tuple[np.ndarray, np.ndarray] | None,
    sensors: list[str] | None,
    batch_size: int,
    splat_scale: float,
    max_incidence: float | None,
    max_range: float | None,
) -> list[FusionResult]:
    """One pass of the core over all images, statistics kept for each of ``thresholds``."""
    fuser, images, units = _prepare(cloud, cameras, method, thresholds, mesh=mesh,
                                    sensors=sensors, splat_scale=splat_scale,
                                    max_incidence=max_incidence, max_range=max_range,
                                    progress=progress)
    per_image: list[dict[str, int]] = [{} for _ in thresholds]
    for batch, counts, _ in _stream(fuser, cameras, images, batch_size, progress, keep=False):
        for j, per_threshold in enumerate(counts):
            for im, c in zip(batch, per_threshold, strict=True):
                per_image[j][im.id] = int(c)
    results = []
    for j, max_distance in enumerate(thresholds):
        r = fuser.result(j)
        count = r["count"]
        results.append(FusionResult(
            mean=r["mean"], sd=r["sd"], count=count, min=r["min"], max=r["max"],
            angle=r["angle"], range=_to_metres(r["range"], units),
            sav=metrics.sav(r["sd"], count), emd=metrics.emd(r["sd"], count),
            method=method, max_distance=max_distance, observations_per_image=per_image[j],
            units=units,
        ))
    report(progress, 1.0, "done")
    return results


def iter_observations(
    cloud: Cloud,
    cameras: CameraSet,
    method: Method = "zbuffer",
    max_distance: float | None = None,
    progress: ProgressCallback | None = None,
    *,
    mesh: tuple[np.ndarray, np.ndarray] | None = None,
    sensors: list[str] | None = None,
    batch_size: int = DEFAULT_BATCH,
    splat_scale: float = DEFAULT_SPLAT_SCALE,
    max_incidence: float | None = DEFAULT_MAX_INCIDENCE,
    max_range: float | None = None,
) -> Iterator[Observations]:
    """The core's single observations, one :class:`Observations` per batch of images.

    The parameters are those of :func:`fuse`; the records are the observations ``fuse`` with
    them counts (``max_distance`` defaults to ``None`` here: every observation, each with its
    gap, so that any threshold is a mask). Image indices are global: positions in
    ``image_ids``, the fused images in cameras.json order. Memory: O(points + one batch's
    observations).
    """
    distance = _check_distance(max_distance)
    fuser, images, units = _prepare(cloud, cameras, method, [distance], mesh=mesh,
                                    sensors=sensors, splat_scale=splat_scale,
                                    max_incidence=max_incidence, max_range=max_range,
                                    progress=progress)
    ids, times = [im.id for im in images], [im.time for im in images]
    start = 0
    for batch, _, rec in _stream(fuser, cameras, images, batch_size, progress, keep=True):
        assert rec is not None
        image = rec["image"] + np.uint32(start)
        start += len(batch)
        yield Observations(point=rec["point"], image=image, value=rec["value"],
                           gap=_to_metres(rec["gap"], units), angle=rec["angle"],
                           range=_to_metres(rec["range"], units), n_points=len(fuser),
                           image_ids=ids, image_times=times, method=method)
    report(progress, 1.0, "done")


def observe(
    cloud: Cloud,
    cameras: CameraSet,
    method: Method = "zbuffer",
    max_distance: float | None = None,
    progress: ProgressCallback | None = None,
    **kwargs: Any,
) -> Observations:
    """All the observations of :func:`iter_observations` in one set (24 bytes each)."""
    parts = list(iter_observations(cloud, cameras, method, max_distance, progress, **kwargs))
    if not parts:  # pragma: no cover - _prepare refuses a fusion without images
        raise InputError("no images to fuse", fix="add posed thermal images to cameras.json")
    return Observations.concatenate(parts, parts[0].n_points, parts[0].image_ids,
                                    parts[0].image_times, method)


def _prepare(
    cloud: Cloud,
    cameras: CameraSet,
    method: Method,
    thresholds: list[float | None],
    *,
    mesh: tuple[np.ndarray, np.ndarray] | None,
    sensors: list[str] | None,
    splat_scale: float,
    max_incidence: float | None,
    max_range: float | None,
    progress: ProgressCallback | None,
) -> tuple[Any, list, CrsUnits]:
    """Check the inputs; the core's fuser over the cloud, the images to fuse, and the CRS's
    length unit (the core works in it; lengths given and returned here are metres)."""
    from . import _fusion

    units = check_inputs(cloud, cameras, method, mesh)
    images = _selected_images(cameras, sensors)
    local = np.ascontiguousarray(cloud.xyz - cameras.offset, dtype=np.float64)
    normals = None if cloud.normals is None else np.ascontiguousarray(cloud.normals, np.float64)
    mesh_v = mesh_t = None
    if mesh is not None:
        mesh_v = np.ascontiguousarray(np.asarray(mesh[0], np.float64) - cameras.offset)
        mesh_t = np.ascontiguousarray(mesh[1], dtype=np.uint32)
    report(progress, 0.0, "preparing the cloud (neighbours, normals)")
    try:
        fuser = _fusion.Fuser(local, None, normals=normals, mesh_vertices=mesh_v,
                              mesh_triangles=mesh_t, method=method, splat_scale=splat_scale,
                              max_incidence=max_incidence, max_range=units.to_crs(max_range),
                              thresholds=[units.to_crs(t) for t in thresholds])
    except ValueError as e:
        raise InputError(str(e), path=cloud.path) from None
    return fuser, images, units


def check_inputs(cloud: Cloud, cameras: CameraSet, method: Method,
                 mesh: tuple[np.ndarray, np.ndarray] | None) -> CrsUnits:
    """Refuse an unknown method or CRSs that differ (warn of a mesh the method ignores);
    the CRS's length unit. ``cloud`` may hold part of the points (its CRS is what counts)."""
    if method not in ("zbuffer", "ray"):
        raise InputError(f"unknown fusion method {method!r}", fix="use 'zbuffer' or 'ray'")
    if mesh is not None and method == "zbuffer":
        warnings.warn("the mesh is ignored: only the ray method uses one (the zbuffer method's "
                      "visible surface is the cloud's splats); use method 'ray' to fuse with it",
                      stacklevel=4)
    if cloud.crs is not None and cameras.crs:
        import pyproj

        if not cloud.crs.equals(pyproj.CRS.from_user_input(cameras.crs), ignore_axis_order=True):
            raise InputError(
                f"the cloud's CRS ({cloud.crs.to_string()}) differs from the cameras' "
                f"({cameras.crs})", path=cloud.path,
                fix="reproject one of them or fix the crs in cameras.json")
    return _units(cloud, cameras)


def _stream(fuser: Any, cameras: CameraSet, images: list, batch_size: int,
            progress: ProgressCallback | None, keep: bool
            ) -> Iterator[tuple[list, list[list[int]], dict[str, np.ndarray] | None]]:
    """Feed the images to ``fuser`` in batches: per batch its images, the core's counts
    (``[threshold][image]``) and, with ``keep``, the batch's observation records.

    The next batch's frames are read and decoded on a thread pool while the core fuses the
    current one (:func:`prefetched`): memory two batches of images."""
    batch_size = max(1, int(batch_size))
    batches = [images[k:k + batch_size] for k in range(0, len(images), batch_size)]
    done = 0
    for batch, args in prefetched(cameras, batches):
        rec = None
        if keep:
            counts, rec = fuser.add_frames_observed(*args)
        else:
            counts = fuser.add_frames(*args)
        # A camera that sees nothing even with the widest threshold has a bad pose.
        for k, im in enumerate(batch):
            if max(c[k] for c in counts) == 0:
                no_point_warning(cameras, im, stacklevel=5)
        done += len(batch)
        report(progress, 0.05 + 0.9 * done / len(images), f"fused {done}/{len(images)} images")
        yield batch, counts, rec


#: Threads that read and decode frames ahead of the core (file reads and most decoders
#: release the GIL; the core's kernel does too).
READ_THREADS = 2


def prefetched(cameras: CameraSet, batches: list[list]) -> Iterator[tuple[list, tuple]]:
    """``(batch, frame_args(cameras, batch))`` for each batch, the next batch's images read on
    a thread pool while the caller works on the current one (one batch ahead: memory two
    batches). A reading error is raised when its batch is reached."""
    from concurrent.futures import ThreadPoolExecutor

    if not batches:
        return
    with ThreadPoolExecutor(max_workers=READ_THREADS, thread_name_prefix="frames") as pool:
        def submit(batch: list) -> list:
            return [pool.submit(_load, cameras, im) for im in batch]

        ahead = submit(batches[0])
        for j, batch in enumerate(batches):
            current = ahead
            try:
                images = [f.result() for f in current]
            except BaseException:
                for f in current:
                    f.cancel()
                raise
            if j + 1 < len(batches):
                ahead = submit(batches[j + 1])
            yield batch, (images, *_poses(cameras, batch))


def no_point_warning(cameras: CameraSet, image: Any, stacklevel: int) -> None:
    """Warn of a camera that sees nothing even with the widest threshold (a bad pose)."""
    warnings.warn(f"{cameras.image_path(image)}: this camera sees no point of the cloud "
                  "(check its pose)", stacklevel=stacklevel + 1)


def frame_args(cameras: CameraSet, batch: list) -> tuple[list, list, list, list]:
    """The core's ``add_frames`` arguments for a batch of images: temperatures (read now),
    sensors, rotations, translations."""
    return ([_load(cameras, im) for im in batch], *_poses(cameras, batch))


def _poses(cameras: CameraSet, batch: list) -> tuple[list, list, list]:
    """Sensors, rotations and translations of a batch (``frame_args`` without the images)."""
    return ([sensor_array(cameras.sensor_of(im)) for im in batch],
            [np.ascontiguousarray(im.R) for im in batch],
            [np.ascontiguousarray(im.t) for im in batch])


def _units(cloud: Cloud, cameras: CameraSet) -> CrsUnits:
    """The length unit of the cloud's CRS, else of the cameras' (metres when neither has one)."""
    if cloud.crs is not None:
        return crs_units(cloud.crs, cloud.path)
    if cameras.crs:
        import pyproj

        return crs_units(pyproj.CRS.from_user_input(cameras.crs))
    return METRES


def _to_metres(lengths: np.ndarray, units: CrsUnits) -> np.ndarray:
    if units.metres == 1.0:
        return lengths
    return (np.asarray(lengths, np.float64) * units.metres).astype(np.float32)


def _selected_images(cameras: CameraSet, sensors: list[str] | None) -> list:
    if sensors is None:
        bases = {r.from_sensor for r in cameras.rig.values()}
        chosen = [s for s in cameras.sensors if s not in bases] or list(cameras.sensors)
    else:
        unknown = [s for s in sensors if s not in cameras.sensors]
        if unknown:
            raise InputError(f"unknown sensor(s) {', '.join(unknown)}",
                             fix=f"choose from {', '.join(cameras.sensors)}")
        chosen = sensors
    images = [im for im in cameras.images if im.sensor in chosen]
    if not images:
        raise InputError("no images to fuse", fix="add posed thermal images to cameras.json")
    return images


def _load(cameras: CameraSet, image: Any) -> np.ndarray:
    path = cameras.image_path(image)
    a = read_temperature(path, image.frame)
    s = cameras.sensor_of(image)
    if a.shape != (s.height, s.width):
        raise InputError(
            f"image is {a.shape[1]}×{a.shape[0]} but sensor {image.sensor!r} is "
            f"{s.width}×{s.height}", path=path,
            fix="fix the sensor size in cameras.json or give the matching image")
    return np.ascontiguousarray(a, dtype=np.float32)
