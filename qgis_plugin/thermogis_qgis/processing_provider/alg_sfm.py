"""Structure from motion: camera poses and a sparse cloud from RGB images (pycolmap)."""

from __future__ import annotations

import os
from typing import Any

from qgis.core import (
    QgsProcessingContext,
    QgsProcessingFeedback,
    QgsProcessingOutputFile,
    QgsProcessingOutputNumber,
    QgsProcessingParameterBoolean,
    QgsProcessingParameterCrs,
    QgsProcessingParameterEnum,
    QgsProcessingParameterFile,
    QgsProcessingParameterFolderDestination,
    QgsProcessingParameterNumber,
)

from . import compat, guard, positions
from .base import ThermogisAlgorithm

MATCHERS = ("auto", "exhaustive", "sequential", "spatial")
CAMERA_MODELS = ("SIMPLE_RADIAL", "RADIAL", "OPENCV", "PINHOLE", "SIMPLE_PINHOLE")


class Algorithm(ThermogisAlgorithm):
    """thermogis.poses.sfm.run_sfm."""

    NAME = "sfm"
    DISPLAY_NAME = "Structure from motion (camera poses)"
    GROUP_ID = "poses"
    HELP = (
        "Computes camera poses and a sparse point cloud from a folder of RGB images with "
        "pycolmap (CPU), writes cameras.json, the COLMAP model (sparse/) and sparse.las, and — "
        "with GPS in at least three registered images — georeferences them into a projected "
        "CRS.<br><br>"
        "<b>Images</b>: a folder of RGB images.<br>"
        "<b>Matcher</b>: auto picks exhaustive for small sets, spatial with GPS, else "
        "sequential.<br><b>Camera model</b>: COLMAP's model for the intrinsics.<br>"
        "<b>Largest image size / features</b>: images are scaled down to this size for "
        "feature extraction.<br><b>Georeference</b>: use the images' EXIF GPS; <b>CRS</b>: the "
        "projected CRS (empty = the UTM zone).<br>" + positions.HELP
    )

    IMAGES = "IMAGES"
    MATCHER = "MATCHER"
    CAMERA_MODEL = "CAMERA_MODEL"
    MAX_IMAGE_SIZE = "MAX_IMAGE_SIZE"
    MAX_FEATURES = "MAX_FEATURES"
    GEOREF = "GEOREF"
    CRS = "CRS"
    OUTPUT = "OUTPUT"
    CAMERAS = "CAMERAS"
    SPARSE = "SPARSE"
    REGISTERED = "REGISTERED"
    TOTAL = "TOTAL"

    _positions: str | None = None

    def initAlgorithm(self, config: dict[str, Any] | None = None) -> None:  # noqa: N802
        """Declare the parameters and outputs."""
        self.addParameter(QgsProcessingParameterFile(
            self.IMAGES, "RGB images (folder)", behavior=compat.FILE_FOLDER))
        self.addParameter(QgsProcessingParameterEnum(
            self.MATCHER, "Matcher", options=list(MATCHERS), defaultValue=0))
        self.addParameter(QgsProcessingParameterEnum(
            self.CAMERA_MODEL, "Camera model", options=list(CAMERA_MODELS), defaultValue=0))
        self.addParameter(QgsProcessingParameterNumber(
            self.MAX_IMAGE_SIZE, "Largest image size for features (px)",
            type=compat.NUMBER_INTEGER, defaultValue=3200, minValue=100))
        self.addParameter(QgsProcessingParameterNumber(
            self.MAX_FEATURES, "Features per image", type=compat.NUMBER_INTEGER,
            defaultValue=8192, minValue=100))
        self.addParameter(QgsProcessingParameterBoolean(
            self.GEOREF, "Georeference with the images' GPS", defaultValue=True))
        self.addParameter(QgsProcessingParameterCrs(
            self.CRS, "CRS (empty = UTM zone)", optional=True))
        self.addParameter(QgsProcessingParameterFolderDestination(self.OUTPUT, "Output folder"))
        positions.add_parameter(self)
        self.addOutput(QgsProcessingOutputFile(self.CAMERAS, "Cameras (cameras.json)"))
        self.addOutput(QgsProcessingOutputFile(self.SPARSE, "Sparse cloud (sparse.las)"))
        self.addOutput(QgsProcessingOutputNumber(self.REGISTERED, "Registered images"))
        self.addOutput(QgsProcessingOutputNumber(self.TOTAL, "Images"))

    def check_values(self, parameters: dict[str, Any], context: QgsProcessingContext) -> str | None:
        """The image folder must exist."""
        images = self.parameterAsFile(parameters, self.IMAGES, context)
        if not images or not os.path.isdir(images):
            return f"SfM: the image folder '{images}' does not exist — choose a folder of " \
                   "RGB images"
        return None

    def run_step(self, parameters: dict[str, Any], context: QgsProcessingContext,
                 feedback: QgsProcessingFeedback) -> dict[str, Any]:
        """Call run_sfm."""
        sfm = guard.thermogis("poses.sfm")
        out = self.parameterAsString(parameters, self.OUTPUT, context)
        crs = self.parameterAsCrs(parameters, self.CRS, context)
        options = sfm.SfmOptions(
            matcher=MATCHERS[self.parameterAsEnum(parameters, self.MATCHER, context)],
            camera_model=CAMERA_MODELS[self.parameterAsEnum(parameters, self.CAMERA_MODEL,
                                                            context)],
            max_image_size=self.parameterAsInt(parameters, self.MAX_IMAGE_SIZE, context),
            max_features=self.parameterAsInt(parameters, self.MAX_FEATURES, context))
        r = sfm.run_sfm(self.parameterAsFile(parameters, self.IMAGES, context), out, options,
                        georeference=self.parameterAsBool(parameters, self.GEOREF, context),
                        crs=(crs.authid() or crs.toWkt()) if crs.isValid() else None,
                        progress=self.progress(feedback))
        cams = guard.thermogis("cameras").read_cameras(r.cameras_json)
        feedback.pushInfo(f"{r.cameras_json}: {r.registered} of {r.total} images registered"
                          + (f", CRS {cams.crs}" if cams.crs else ""))
        self._positions = positions.write(self, parameters, context, feedback, cams, {}, None)
        return {self.OUTPUT: out, self.CAMERAS: str(r.cameras_json),
                self.SPARSE: str(r.sparse_las) if r.sparse_las else None,
                self.REGISTERED: r.registered, self.TOTAL: r.total,
                positions.POSITIONS: self._positions}

    def postProcessAlgorithm(  # noqa: N802 - QGIS API
        self, context: QgsProcessingContext, feedback: QgsProcessingFeedback
    ) -> dict[str, Any]:
        """Add the camera positions layer."""
        positions.add(context, feedback, self._positions, "SfM cameras")
        return {}
