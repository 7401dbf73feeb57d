"""Class probabilities of images onto the points each image sees (issue 14 item 4).

Every view's per-pixel class probabilities (H×W×C, e.g. from a segmentation model) go to the
points the view sees, **with the fusion's visibility**: the same core (``thermogis._fusion.Fuser``,
``add_frames_observed``), the same ``method`` (``zbuffer`` or ``ray``), ``max_distance``,
splat size, incidence and range limits as :func:`thermogis.fuse`. A point gets a vote from a
view exactly when ``fuse`` with those parameters gives it an observation from that view (a
probability pixel that is NaN is a no-data pixel, as a NaN temperature is). Each record of
the core names the pixel it came from (the pixel containing the point's projection, or the
pixel whose ray went to the point); that pixel's probability vector is the vote.

Voting (probability voting): per point and class, the weighted mean of the votes' probabilities,

    P(c | point) = Σ_views w_v · p_v(c) / Σ_views w_v,

with ``w_v = 1`` (``weight="uniform"``) or the cosine of the view's incidence angle
(``weight="cos"``: views square to the surface count more). In the ray method a view may send
several pixels to one point; they share the view's weight, so every view votes once. The
winner is the class of largest ``P`` (the first in ``classes`` on a tie) and its
``class_confidence`` is that ``P``: the mean probability of the winner over the views. Points
no view sees keep ``views == 0``, class :data:`thermogis.classes.UNCLASSIFIED` and confidence
0: the caller gives them another classification (the geometric one).

A probability map may be smaller or larger than its sensor's image (a model run at another
resolution): the sensor is scaled to the map's size (focal lengths and principal point; the
distortion is in normalised coordinates and stays).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field, replace
from typing import Any, Literal, Protocol

import numpy as np

from ..camera import sensor_array
from ..cameras import CameraSet, ImageEntry, Sensor
from ..classes import CLASS_NAMES, UNCLASSIFIED
from ..cloud import Cloud
from ..errors import InputError
from ..fusion import DEFAULT_BATCH, DEFAULT_MAX_INCIDENCE, DEFAULT_SPLAT_SCALE, Method, _prepare
from ..progress import ProgressCallback, report

Weight = Literal["uniform", "cos"]
ProbabilityMaps = Callable[[ImageEntry], np.ndarray]
"""A view's class probabilities: H×W×C float (C = ``len(classes)``; NaN = no data)."""


@dataclass
class LabelVotes:
    """Per point (in the cloud's order) the outcome of the probability voting."""

    classes: tuple[int, ...]
    """Class codes of the probability channels, in channel order."""
    probabilities: np.ndarray
    """(N, C) float32: weighted mean probability of each class over the views (0 where unseen)."""
    classification: np.ndarray
    """(N,) uint8: winning class code (``UNCLASSIFIED`` where no view sees the point)."""
    confidence: np.ndarray
    """(N,) float32: the winner's mean probability (the ``class_confidence``; 0 where unseen)."""
    views: np.ndarray
    """(N,) uint32: number of views that voted."""
    method: str = "zbuffer"
    max_distance: float | None = 0.3
    votes_per_image: dict[str, int] = field(default_factory=dict)
    """Image id → number of points it voted for."""

    @property
    def unseen(self) -> np.ndarray:
        """Mask of the points no image saw (they need another classification)."""
        return self.views == 0

    def summary(self) -> dict[str, Any]:
        """Numbers for reports and the LAS run summary."""
        seen = ~self.unseen
        return {
            "method": self.method, "max_distance": self.max_distance,
            "classes": list(self.classes), "points": int(len(self.views)),
            "seen": int(seen.sum()), "images": len(self.votes_per_image),
            "mean_views": float(self.views[seen].mean()) if seen.any() else 0.0,
            "mean_confidence": float(self.confidence[seen].mean()) if seen.any() else None,
        }


def with_fallback(votes: LabelVotes, classification: np.ndarray, confidence: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Class codes and confidences per point: the votes where a view saw the point, the given
    (geometric) ``classification`` and ``confidence`` where none did."""
    c = np.asarray(classification)
    f = np.asarray(confidence, np.float32)
    if c.shape != votes.classification.shape or f.shape != votes.confidence.shape:
        raise ValueError("the fallback classification does not match the points")
    unseen = votes.unseen
    return (np.where(unseen, c, votes.classification).astype(np.uint8),
            np.where(unseen, f, votes.confidence).astype(np.float32))


def check_classes(classes: Sequence[int]) -> tuple[int, ...]:
    """The class codes of the channels, checked (known codes, no repeats, at least one)."""
    codes = tuple(int(c) for c in classes)
    unknown = [c for c in codes if c not in CLASS_NAMES]
    if not codes or unknown or len(set(codes)) != len(codes):
        raise InputError(f"bad class codes for the probability channels: {list(codes)}",
                         fix="give distinct codes of thermogis.classes, one per channel")
    return codes


def scaled_sensor(sensor: Sensor, width: int, height: int) -> Sensor:
    """``sensor`` for an image resampled to ``width`` × ``height`` (same field of view): pixel
    centres at integers, so ``c' = (c + ½) · s − ½``."""
    if (width, height) == (sensor.width, sensor.height):
        return sensor
    sx, sy = width / sensor.width, height / sensor.height
    return replace(sensor, width=width, height=height, fx=sensor.fx * sx, fy=sensor.fy * sy,
                   cx=(sensor.cx + 0.5) * sx - 0.5, cy=(sensor.cy + 0.5) * sy - 0.5)


def label_sensors(cameras: CameraSet) -> list[str]:
    """The sensors whose images are segmented by default: the rig's base (the RGB camera the
    thermal one is mounted to) when there is a rig, else every sensor."""
    bases = [s for s in cameras.sensors if s in {r.from_sensor for r in cameras.rig.values()}]
    return bases or list(cameras.sensors)


def project_labels(
    cloud: Cloud | np.ndarray,
    cameras: CameraSet,
    probabilities: ProbabilityMaps,
    classes: Sequence[int],
    *,
    method: Method = "zbuffer",
    max_distance: float | None = 0.3,
    weight: Weight = "uniform",
    sensors: list[str] | None = None,
    mesh: tuple[np.ndarray, np.ndarray] | None = None,
    batch_size: int = DEFAULT_BATCH,
    splat_scale: float = DEFAULT_SPLAT_SCALE,
    max_incidence: float | None = DEFAULT_MAX_INCIDENCE,
    max_range: float | None = None,
    progress: ProgressCallback | None = None,
) -> LabelVotes:
    """Vote every point's class from the class probabilities of the images that see it.

    Parameters
    ----------
    cloud
        The cloud (CRS coordinates), or its coordinates (N, 3); moved into the cameras' local
        frame by subtracting ``cameras.offset`` as :func:`thermogis.fuse` does.
    cameras
        Posed images (cameras.json); RGB and thermal frames alike.
    probabilities
        ``probabilities(image) -> H×W×C`` class probabilities of one image (float; NaN = no
        data), C = ``len(classes)``; called once per image, ``batch_size`` maps held at a time.
    classes
        Class code of each channel (:mod:`thermogis.classes`).
    method, max_distance, mesh, splat_scale, max_incidence, max_range
        The fusion's visibility parameters (:func:`thermogis.fuse`, same defaults).
    weight
        ``"uniform"`` (each view votes 1) or ``"cos"`` (each view votes the cosine of its
        incidence angle).
    sensors
        Sensors whose images vote (default :func:`label_sensors`).

    Returns
    -------
    LabelVotes
        Per point: class probabilities, winning class, confidence, number of views.
    """
    codes = check_classes(classes)
    if weight not in ("uniform", "cos"):
        raise InputError(f"unknown vote weight {weight!r}", fix="use 'uniform' or 'cos'")
    if not isinstance(cloud, Cloud):
        cloud = Cloud(xyz=np.ascontiguousarray(cloud, dtype=np.float64))
    chosen = label_sensors(cameras) if sensors is None else list(sensors)
    fuser, images, _ = _prepare(cloud, cameras, method, [max_distance], mesh=mesh,
                                    sensors=chosen, splat_scale=splat_scale,
                                    max_incidence=max_incidence, max_range=max_range,
                                    progress=progress)
    n, c = len(fuser), len(codes)
    votes = np.zeros((n, c), np.float64)
    total = np.zeros(n, np.float64)
    views = np.zeros(n, np.uint32)
    per_image: dict[str, int] = {}
    for batch, maps, rec in _records(fuser, cameras, images, probabilities, c, batch_size,
                                     progress):
        point = rec["point"].astype(np.intp)
        image = rec["image"].astype(np.intp)
        p = _gather(maps, image, rec["pixel"], c)
        w = np.ones(len(point)) if weight == "uniform" else np.cos(np.radians(
            rec["angle"].astype(np.float64)))
        nb = len(batch)
        if method == "ray":  # several pixels of one view share its vote
            pairs, inverse, mult = np.unique(point * nb + image, return_inverse=True,
                                             return_counts=True)
            w = w / mult[inverse]
            voted, voter = np.divmod(pairs, nb)
        else:
            voted, voter = point, image
        views += np.bincount(voted, minlength=n).astype(np.uint32)
        total += np.bincount(point, weights=w, minlength=n)
        for k in range(c):
            votes[:, k] += np.bincount(point, weights=w * p[:, k], minlength=n)
        per_image.update(zip((im.id for im in batch),
                             np.bincount(voter, minlength=nb).tolist(), strict=True))
    seen = total > 0
    prob = np.zeros((n, c), np.float32)
    prob[seen] = votes[seen] / total[seen, None]
    win = np.argmax(prob, axis=1)
    classification = np.where(seen, np.asarray(codes)[win], UNCLASSIFIED).astype(np.uint8)
    confidence = np.where(seen, prob[np.arange(n), win], 0.0).astype(np.float32)
    views[~seen] = 0  # a view with zero weight (cos 90°) gave no vote
    report(progress, 1.0, "done")
    return LabelVotes(classes=codes, probabilities=prob, classification=classification,
                      confidence=confidence, views=views, method=method,
                      max_distance=max_distance, votes_per_image=per_image)


class SegmentationModel(Protocol):
    """What :func:`model_probabilities` needs of a 2-D segmentation model."""

    @property
    def classes(self) -> Sequence[int]:
        """Class code of each output channel."""
        ...

    @property
    def channels(self) -> str:
        """``"rgb"`` or ``"rgbt"`` (RGB + thermal registered onto it)."""
        ...

    def predict(self, rgb: np.ndarray, thermal: np.ndarray | None) -> np.ndarray:
        """H×W×3 uint8 RGB (and H×W float32 °C registered onto it) → H×W×C probabilities."""
        ...


def thermal_partner(cameras: CameraSet, image: ImageEntry) -> ImageEntry | None:
    """The thermal image taken with RGB ``image`` (a sensor mounted on ``image``'s by the rig):
    the one with the same time, else the one whose centre is within 0.5 m of its centre."""
    mounted = {r.sensor for r in cameras.rig.values() if r.from_sensor == image.sensor}
    candidates = [im for im in cameras.images if im.sensor in mounted]
    if image.time is not None:
        same = [im for im in candidates if im.time == image.time]
        if same:
            return same[0]
    if not candidates:
        return None
    d = [float(np.linalg.norm(im.center - image.center)) for im in candidates]
    k = int(np.argmin(d))
    return candidates[k] if d[k] <= 0.5 else None


def model_probabilities(model: SegmentationModel, cameras: CameraSet, *,
                        distance: float | None = None) -> ProbabilityMaps:
    """The probability maps of ``model`` for the RGB images of ``cameras`` (for
    :func:`project_labels` with ``classes=model.classes``).

    A ``"rgbt"`` model also gets the thermal image taken with each RGB image
    (:func:`thermal_partner`), warped onto the RGB image through the rig with the scene plane
    at ``distance`` metres (``None`` = far field; :mod:`thermogis.calibration.register`);
    RGB pixels the thermal camera does not see are NaN there.
    """
    from ..calibration.register import registration_maps, warp_thermal
    from ..images import read_temperature

    maps_cache: dict[tuple[str, str], tuple[np.ndarray, np.ndarray]] = {}

    def maps(image: ImageEntry) -> np.ndarray:
        rgb = _read_rgb(cameras, image)
        thermal = None
        if model.channels == "rgbt":
            partner = thermal_partner(cameras, image)
            if partner is None:
                raise InputError(f"no thermal image was taken with RGB image {image.id!r}",
                                 path=cameras.image_path(image),
                                 fix="list the thermal images with the same time, and the rig, "
                                     "in cameras.json, or use an RGB-only model")
            key = (image.sensor, partner.sensor)
            if key not in maps_cache:
                maps_cache[key] = registration_maps(
                    cameras.sensor_of(image), cameras.sensor_of(partner),
                    rig=cameras.rig[partner.sensor], distance=distance)
            t = read_temperature(cameras.image_path(partner), partner.frame)
            thermal = warp_thermal(t, maps_cache[key])
        return model.predict(rgb, thermal)

    return maps


def _read_rgb(cameras: CameraSet, image: ImageEntry) -> np.ndarray:
    """An RGB image as H×W×3 uint8 (RGB order), checked against its sensor's size."""
    import cv2

    path = cameras.image_path(image)
    a = cv2.imread(str(path), cv2.IMREAD_COLOR) if path.is_file() else None
    if a is None:
        raise InputError("cannot read the RGB image" if path.is_file() else "no such image",
                         path=path, fix="check the image path in cameras.json")
    s = cameras.sensor_of(image)
    if a.shape[:2] != (s.height, s.width):
        raise InputError(f"image is {a.shape[1]}×{a.shape[0]} but sensor {image.sensor!r} is "
                         f"{s.width}×{s.height}", path=path,
                         fix="fix the sensor size in cameras.json or give the matching image")
    return np.ascontiguousarray(a[..., ::-1])


def _records(fuser: Any, cameras: CameraSet, images: list[ImageEntry],
             probabilities: ProbabilityMaps, channels: int, batch_size: int,
             progress: ProgressCallback | None
             ) -> Iterator[tuple[list[ImageEntry], list[np.ndarray], dict[str, np.ndarray]]]:
    """Per batch: its images, their probability maps (H×W×C float32) and the core's records."""
    batch_size = max(1, int(batch_size))
    for start in range(0, len(images), batch_size):
        batch = images[start:start + batch_size]
        maps = [_checked_map(probabilities(im), channels, cameras, im) for im in batch]
        # the core's image: 0 where the map has probabilities, NaN (no data) where it has none
        valid = [np.where(np.isnan(m).any(axis=2), np.float32(np.nan), np.float32(0.0))
                 for m in maps]
        sens = [sensor_array(scaled_sensor(cameras.sensor_of(im), m.shape[1], m.shape[0]))
                for im, m in zip(batch, maps, strict=True)]
        poses = ([np.ascontiguousarray(im.R) for im in batch],
                 [np.ascontiguousarray(im.t) for im in batch])
        _, rec = fuser.add_frames_observed(valid, sens, *poses)
        done = start + len(batch)
        report(progress, 0.05 + 0.9 * done / len(images), f"labels of {done}/{len(images)} images")
        yield batch, maps, rec


def _checked_map(a: Any, channels: int, cameras: CameraSet, image: ImageEntry) -> np.ndarray:
    m = np.asarray(a)
    if m.ndim != 3 or m.shape[2] != channels or m.shape[0] < 1 or m.shape[1] < 1:
        raise InputError(f"the class probabilities have shape {m.shape}, not H×W×{channels}",
                         path=cameras.image_path(image),
                         fix="give one probability channel per class code")
    if not np.issubdtype(m.dtype, np.floating):
        raise InputError(f"the class probabilities are {m.dtype}, not floating point",
                         path=cameras.image_path(image), fix="give probabilities in 0 … 1")
    return np.ascontiguousarray(m, dtype=np.float32)


def _gather(maps: list[np.ndarray], image: np.ndarray, pixel: np.ndarray, c: int) -> np.ndarray:
    """The probability vector (M, C) of every record's pixel."""
    out = np.empty((len(image), c), np.float32)
    order = np.argsort(image, kind="stable")
    bounds = np.searchsorted(image[order], np.arange(len(maps) + 1))
    for k, m in enumerate(maps):
        idx = order[bounds[k]:bounds[k + 1]]
        out[idx] = m.reshape(-1, c)[pixel[idx]]
    return out
