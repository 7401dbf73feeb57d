"""Camera poses: importers from photogrammetry suites, SfM with pycolmap, georeferencing, checks.

Every importer returns a :class:`~thermogis.poses.model.PoseModel` in our conventions (the
conversions themselves live in :mod:`thermogis.camera.conventions`).
"""

from __future__ import annotations

from .importers import FORMATS, import_poses
from .model import PoseModel

__all__ = ["FORMATS", "PoseModel", "import_poses"]
