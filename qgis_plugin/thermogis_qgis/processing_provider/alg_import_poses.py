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
        "<b>Bundler image list</b>: list.txt (default: the one beside bundle.out).<br>"
        "<b>OpenSfM tracks</b>: tracks.csv (default: the one beside reconstruction.json).<br>"
        "<b>CRS</b>: projected CRS for georeferenced Metashape chunks (default: the chunk's, "
        "if projected, else UTM); needed when the file's positions are geocentric but it names "
        "no CRS.<br>"
        + positions.HELP + "<br>"
        "<b>Sparse points</b>: optional LAS/LAZ of the suite's sparse points (CRS "
        "coordinates)."
    )

    INPUT = "INPUT"
    FORMAT = "FORMAT"
    IMAGES = "IMAGES"
    LIST = "LIST"
    TRACKS = "TRACKS"
    CRS = "CRS"
    POINTS = "POINTS"
    OUTPUT = "OUTPUT"
    IMAGES_POSED = "IMAGES_POSED"
    SKIPPED = "SKIPPED"
    SPARSE_POINTS = "SPARSE_POINTS"

    _positions: str | None = None

    def initAlgorithm(self, config: dict[str, Any] | None = None) -> None:  # noqa: N802
        """Declare the parameters and outputs."""
        self.addParameter(QgsProcessingParameterFile(
            self.INPUT, "Poses (file or COLMAP folder)", behavior=compat.FILE_FILE))
        self.addParameter(QgsProcessingParameterEnum(
            self.FORMAT, "Format", options=list(NAMES), defaultValue=0))
        self.addParameter(QgsProcessingParameterFile(
            self.IMAGES, "Images folder", behavior=compat.FILE_FOLDER, optional=True))
        self.addParameter(QgsProcessingParameterFile(
            self.LIST, "Bundler image list (list.txt)", behavior=compat.FILE_FILE,
            fileFilter="Text (*.txt)", optional=True))
        self.addParameter(QgsProcessingParameterFile(
            self.TRACKS, "OpenSfM tracks.csv", behavior=compat.FILE_FILE,
            fileFilter="CSV (*.csv)", optional=True))
        self.addParameter(QgsProcessingParameterCrs(self.CRS, "CRS (Metashape)", optional=True))
        self.addParameter(QgsProcessingParameterFileDestination(
            self.OUTPUT, "cameras.json", fileFilter="thermogis cameras (*.json)"))
        positions.add_parameter(self)
        self.addParameter(QgsProcessingParameterFileDestination(
            self.POINTS, "Sparse points (LAS/LAZ)", fileFilter="LAZ (*.laz);;LAS (*.las)",
            optional=True, createByDefault=False))
        self.addOutput(QgsProcessingOutputNumber(self.IMAGES_POSED, "Posed images"))
        self.addOutput(QgsProcessingOutputNumber(self.SKIPPED, "Unregistered images"))
        self.addOutput(QgsProcessingOutputNumber(self.SPARSE_POINTS, "Sparse points written"))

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
        images, list_file, tracks = (self.parameterAsFile(parameters, name, context) or None
                                     for name in (self.IMAGES, self.LIST, self.TRACKS))
        points = self.parameterAsFileOutput(parameters, self.POINTS, context) or None
        inputs = [p for p in (path, images, list_file, tracks) if p]
        atomic = guard.thermogis("atomic")
        atomic.check_file(out, inputs, suffixes=(".json",))  # before the work: fail fast
        if points:
            atomic.check_file(points, inputs, suffixes=(".las", ".laz"))
        model = guard.thermogis("poses.importers").import_poses(
            path, fmt, images, list_file, tracks,
            crs=(crs.authid() or crs.toWkt()) if crs.isValid() else None)
        self.warn(feedback, model.warnings)
        guard.thermogis("poses.model").relative_to_json(model.cameras, out)
        guard.thermogis("cameras").write_cameras(out, model.cameras)
        feedback.pushInfo(f"{out}: {len(model.cameras.images)} posed images, "
                          f"{len(model.cameras.sensors)} sensors")
        n_points = 0
        if points and len(model.points):
            guard.thermogis("poses.sfm").write_points_las(
                points, model.points + model.cameras.offset, model.colors, model.cameras.crs)
            n_points = len(model.points)
            feedback.pushInfo(f"{points}: {n_points} sparse points")
        self._positions = positions.write(self, parameters, context, feedback,
                                          guard.thermogis("cameras").read_cameras(out), {}, None)
        return {self.OUTPUT: out, self.IMAGES_POSED: len(model.cameras.images),
                self.SKIPPED: len(model.skipped), positions.POSITIONS: self._positions,
                self.POINTS: points if n_points else None, self.SPARSE_POINTS: n_points}

    def postProcessAlgorithm(  # noqa: N802 - QGIS API
        self, context: QgsProcessingContext, feedback: QgsProcessingFeedback
    ) -> dict[str, Any]:
        """Add the camera positions layer."""
        positions.add(context, feedback, self._positions, "imported cameras")
        return {}
