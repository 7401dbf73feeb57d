"""Writing a classification into LAS/LAZ: ``classification`` and three extra bytes.

DESIGN.md "LAS / LAZ output": ``component`` (uint8, the fine class, 0 = none), ``building_id``
(uint32, 0 = not a building) and ``class_confidence`` (float32, 0…1) beside every input
dimension (thermal attributes of a fused cloud included); the Classification Lookup VLR and
the run summary VLR are written by :func:`thermogis.cloud.write_cloud`.
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    import laspy

    from ..cloud import Cloud
    from .result import Classification

CLASS_DIMS: tuple[tuple[str, str, str], ...] = (
    ("component", "u1", "fine class code (0 = none)"),
    ("building_id", "u4", "building number (0 = none)"),
    ("class_confidence", "f4", "confidence of the class 0..1"),
)


def class_params() -> list[laspy.ExtraBytesParams]:
    """The class extra bytes' definitions (:data:`CLASS_DIMS`)."""
    import laspy

    return [laspy.ExtraBytesParams(name, typ, description=desc) for name, typ, desc in CLASS_DIMS]


def set_classification(las: laspy.LasData, result: Classification) -> None:
    """Set ``classification`` and the class extra bytes of ``las`` (added when missing)."""
    from ..cloud import add_dims

    have = set(las.point_format.extra_dimension_names)
    missing = [p for p in class_params() if p.name not in have]
    if missing:
        add_dims(las, missing)
    las.classification = np.asarray(result.classification, dtype=np.uint8)
    las["component"] = np.asarray(result.component, dtype=np.uint8)
    las["building_id"] = np.asarray(result.building_id, dtype=np.uint32)
    las["class_confidence"] = np.asarray(result.class_confidence, dtype=np.float32)


def write_classified(path: str | os.PathLike[str], cloud: Cloud, result: Classification, *,
                     summary: dict[str, Any] | None = None) -> None:
    """Write ``cloud`` with ``result`` as LAS 1.4 / LAZ (guarded, atomic: see
    :func:`thermogis.cloud.write_cloud`)."""
    from ..cloud import write_cloud

    write_cloud(path, cloud, classified=result, summary=summary)
