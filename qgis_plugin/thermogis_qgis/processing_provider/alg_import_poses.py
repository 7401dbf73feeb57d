"""Import poses: a suite's camera poses (COLMAP, ContextCapture, Metashape, …) as cameras.json."""

from __future__ import annotations

import os
from typing import Any

from qgis.core import (
    QgsProcessingContext,
    QgsProcessingFeedback,
    QgsProcessingOutputNumber,
    QgsProcessingParameterCrs,
    QgsProcessingParameterEnum,
    QgsProcessingParameterFile,
    QgsProcessingParameterFileDestination,
)

from . import compat, guard, positions
from .base import ThermogisAlgorithm

# The suites of thermogis.poses.importers.FORMATS, in this order (the enum stores indices).
NAMES = ("colmap", "contextcapture", "metashape", "bundler", "opensfm")


class Algorithm(ThermogisAlgorithm):
    """thermogis.poses.import_poses + thermogis.cameras.write_cameras."""

    NAME = "importposes"
    DISPLAY_NAME = "Import camera poses"
    GROUP_ID = "poses"
    HELP = (
        "Converts the camera poses of a photogrammetry suite into thermogis' cameras.json "
        "(OpenCV conventions: world→camera poses, Brown–Conrady distortion), once, so every later "
        "step reads one format.<br><br>"
        "<b>Poses</b>: COLMAP sparse model folder (or cameras.txt/images.txt), ContextCapture "
        "BlocksExchange XML, Metashape cameras XML, Bundler bundle.out, or OpenSfM "
        "reconstruction.json.<br><b>Format</b>: the suite that wrote it.<br>"
        "<b>Images folder</b>: where the images are (optional; paths are kept relative).<br>"
        "<b>CRS</b>: projected CRS for georeferenced Metashape chunks (default: the chunk's, "
        "if projected, else UTM); needed when the file's positions are geocentric but it names "
        "no CRS.<br>"
        + positions.HELP
    )

    INPUT = "INPUT"
    FORMAT = "FORMAT"
    IMAGES = "IMAGES"
    CRS = "CRS"
    OUTPUT = "OUTPUT"
    IMAGES_POSED = "IMAGES_POSED"
    SKIPPED = "SKIPPED"

    _positions: str | None = None

    def initAlgorithm(self, config: dict[str, Any] | None = None) -> None:  # noqa: N802
        """Declare the parameters and outputs."""
        self.addParameter(QgsProcessingParameterFile(
            self.INPUT, "Poses (file or COLMAP folder)", behavior=compat.FILE_FILE))
        self.addParameter(QgsProcessingParameterEnum(
            self.FORMAT, "Format", options=list(NAMES), defaultValue=0))
        self.addParameter(QgsProcessingParameterFile(
            self.IMAGES, "Images folder", behavior=compat.FILE_FOLDER, optional=True))
        self.addParameter(QgsProcessingParameterCrs(self.CRS, "CRS (Metashape)", optional=True))
        self.addParameter(QgsProcessingParameterFileDestination(
            self.OUTPUT, "cameras.json", fileFilter="thermogis cameras (*.json)"))
        positions.add_parameter(self)
        self.addOutput(QgsProcessingOutputNumber(self.IMAGES_POSED, "Posed images"))
        self.addOutput(QgsProcessingOutputNumber(self.SKIPPED, "Unregistered images"))

    def check_values(self, parameters: dict[str, Any], context: QgsProcessingContext) -> str | None:
        """The poses must exist and the output must not overwrite them."""
        path = self.parameterAsFile(parameters, self.INPUT, context)
        if not path or not os.path.exists(path):
            return f"Import poses: '{path}' does not exist — choose the suite's pose file"
        out = self.parameterAsFileOutput(parameters, self.OUTPUT, context)
        if out and os.path.abspath(out) == os.path.abspath(path):
            return "Import poses: cameras.json would overwrite the input — choose another name"
        return None

    def run_step(self, parameters: dict[str, Any], context: QgsProcessingContext,
                 feedback: QgsProcessingFeedback) -> dict[str, Any]:
        """Import with the suite's reader, then write cameras.json."""
        fmt = NAMES[self.parameterAsEnum(parameters, self.FORMAT, context)]
        path = self.parameterAsFile(parameters, self.INPUT, context)
        out = self.parameterAsFileOutput(parameters, self.OUTPUT, context)
        crs = self.parameterAsCrs(parameters, self.CRS, context)
        model = guard.thermogis("poses.importers").import_poses(
            path, fmt, self.parameterAsFile(parameters, self.IMAGES, context) or None,
            crs=(crs.authid() or crs.toWkt()) if crs.isValid() else None)
        self.warn(feedback, model.warnings)
        guard.thermogis("poses.model").relative_to_json(model.cameras, out)
        guard.thermogis("cameras").write_cameras(out, model.cameras)
        feedback.pushInfo(f"{out}: {len(model.cameras.images)} posed images, "
                          f"{len(model.cameras.sensors)} sensors")
        self._positions = positions.write(self, parameters, context, feedback,
                                          guard.thermogis("cameras").read_cameras(out), {}, None)
        return {self.OUTPUT: out, self.IMAGES_POSED: len(model.cameras.images),
                self.SKIPPED: len(model.skipped), positions.POSITIONS: self._positions}

    def postProcessAlgorithm(  # noqa: N802 - QGIS API
        self, context: QgsProcessingContext, feedback: QgsProcessingFeedback
    ) -> dict[str, Any]:
        """Add the camera positions layer."""
        positions.add(context, feedback, self._positions, "imported cameras")
        return {}
