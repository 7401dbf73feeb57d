"""The ``model`` method: a 2-D segmentation model's labels projected onto the points.

Every RGB view of ``cameras`` is segmented by the model (:mod:`thermogis.segment`, ONNX Runtime);
its per-pixel class probabilities go to the points the view sees with the fusion's visibility
and are combined by probability voting (:func:`thermogis.classify.labels.project_labels`).
Points no view sees keep the geometric classification, which also gives ``building_id``
(a building point the model calls something else than a building part leaves its building).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import replace
from typing import TYPE_CHECKING, Any

import numpy as np

from ..classes import BUILDING_CODES, NO_SURFACE, class_name
from ..errors import InputError
from ..progress import ProgressCallback, scaled
from .geometric import GeometricLabels, GeometricOptions

if TYPE_CHECKING:
    from ..cameras import CameraSet, ImageEntry
    from ..cloud import Cloud
    from .labels import ProbabilityMaps, SegmentationModel


def load_model(model: SegmentationModel | str | os.PathLike[str] | None) -> SegmentationModel:
    """``model`` itself, or the segmentation model in that folder (``None``: the shipped one)."""
    if model is None or isinstance(model, (str, os.PathLike)):
        from ..segment import SegmentationModel as Loaded

        return Loaded.load(model)
    return model


def load_cameras(cameras: CameraSet | str | os.PathLike[str]) -> CameraSet:
    """``cameras`` itself, or the cameras.json at that path."""
    if isinstance(cameras, (str, os.PathLike)):
        from ..cameras import read_cameras

        return read_cameras(cameras)
    return cameras


def surface_probabilities(maps: ProbabilityMaps, classes: Sequence[int]
                          ) -> tuple[ProbabilityMaps, tuple[int, ...]]:
    """The maps without a model's "no surface" channel (sky: no point can be it), the other
    channels renormalised to sum 1 (NaN where the model gave everything to no surface)."""
    keep = [i for i, c in enumerate(classes) if c != NO_SURFACE]
    if len(keep) == len(classes):
        return maps, tuple(classes)

    def surfaces(image: ImageEntry) -> np.ndarray:
        p = np.asarray(maps(image), np.float32)[..., keep]
        total = p.sum(axis=-1, keepdims=True)
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(total > 0, p / total, np.nan).astype(np.float32)

    return surfaces, tuple(int(classes[i]) for i in keep)


def classify_with_model(cloud: Cloud, xyz_m: np.ndarray, progress: ProgressCallback | None,
                        *, cameras: CameraSet | str | os.PathLike[str] | None = None,
                        model: SegmentationModel | str | os.PathLike[str] | None = None,
                        fusion_method: str = "zbuffer", max_distance: float | None = 0.3,
                        weight: str = "cos", registration_distance: float | None = None,
                        options: GeometricOptions | None = None, **tuning: float
                        ) -> tuple[GeometricLabels, dict[str, Any]]:
    """Labels of ``model`` voted onto the points; the geometric method where no view sees one.

    ``fusion_method``, ``max_distance`` (metres) and the fusion's other defaults give the
    visibility; ``weight`` is ``"cos"`` (views square to the surface count more) or
    ``"uniform"``; ``registration_distance`` is the scene distance used to warp thermal onto
    RGB for an ``rgbt`` model (``None``: far field).
    """
    from .api import run_geometric
    from .labels import model_probabilities, project_labels, with_fallback

    if cameras is None:
        raise InputError("the model method needs the survey's cameras (its RGB views)",
                         path=cloud.path, fix="give cameras= (cameras.json or a CameraSet)")
    seg = load_model(model)
    cams = load_cameras(cameras)
    geo, opts = run_geometric(cloud, xyz_m, scaled(progress, 0.0, 0.3), options, **tuning)
    maps, classes = surface_probabilities(
        model_probabilities(seg, cams, distance=registration_distance), seg.classes)
    votes = project_labels(cloud, cams, maps, classes,
                           method=fusion_method,  # type: ignore[arg-type]
                           max_distance=max_distance, weight=weight,  # type: ignore[arg-type]
                           progress=scaled(progress, 0.3, 1.0))
    codes, confidence = with_fallback(votes, geo.classification, geo.confidence)
    building = np.where(np.isin(codes, BUILDING_CODES), geo.building_id, 0).astype(np.uint32)
    changed = codes != geo.classification
    stats = {**geo.stats, "model": {
        "classes": [class_name(c) for c in classes], "channels": seg.channels,
        "fusion_method": fusion_method, "max_distance": max_distance, "weight": weight,
        **votes.summary(),
        "changed_from_geometric": int(changed.sum()),
    }}
    labels = replace(geo, classification=codes, building_id=building, confidence=confidence,
                     stats=stats)
    return labels, {**opts, "model": getattr(seg, "name", str(model)),
                    "fusion_method": fusion_method, "max_distance": max_distance,
                    "weight": weight}
