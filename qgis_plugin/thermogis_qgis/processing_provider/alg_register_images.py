"""Register images: warp thermal images onto their RGB partners (4-band RGB+T TIFFs)."""

from __future__ import annotations

import os
from typing import Any

from qgis.core import (
    QgsProcessingContext,
    QgsProcessingFeedback,
    QgsProcessingOutputNumber,
    QgsProcessingParameterBoolean,
    QgsProcessingParameterEnum,
    QgsProcessingParameterFile,
    QgsProcessingParameterFolderDestination,
    QgsProcessingParameterNumber,
)

from . import compat, guard
from .base import ThermogisAlgorithm

METHODS = ("rig", "homography")


class Algorithm(ThermogisAlgorithm):
    """thermogis.calibration.steps.register_images."""

    NAME = "registerimages"
    DISPLAY_NAME = "Register thermal images onto RGB images"
    GROUP_ID = "calibration"
    HELP = (
        "Warps every thermal image onto its RGB partner with a calibrated rig and writes "
        "&lt;name&gt;.rgbt.tif (four float32 bands: R, G, B and the temperature in °C, NaN where "
        "the thermal camera does not see) and an inspection overlay PNG.<br><br>"
        "<b>Rig</b>: rig.json from 'Calibrate a dual camera (rig)'.<br>"
        "<b>RGB / thermal images</b>: folders (pairs match by name).<br>"
        "<b>Method</b>: rig (through the rig pose, exact at the scene distance) or homography "
        "(exact only at the board's distance).<br>"
        "<b>Scene distance</b>: metres, for the rig method; empty = far field."
    )

    RIG = "RIG"
    RGB = "RGB"
    THERMAL = "THERMAL"
    METHOD = "METHOD"
    DISTANCE = "DISTANCE"
    OVERLAY = "OVERLAY"
    OUTPUT = "OUTPUT"
    COUNT = "COUNT"

    def initAlgorithm(self, config: dict[str, Any] | None = None) -> None:  # noqa: N802
        """Declare the parameters and outputs."""
        self.addParameter(QgsProcessingParameterFile(
            self.RIG, "Rig (rig.json)", behavior=compat.FILE_FILE, fileFilter="JSON (*.json)"))
        self.addParameter(QgsProcessingParameterFile(
            self.RGB, "RGB images (folder)", behavior=compat.FILE_FOLDER))
        self.addParameter(QgsProcessingParameterFile(
            self.THERMAL, "Thermal images (folder)", behavior=compat.FILE_FOLDER))
        self.addParameter(QgsProcessingParameterEnum(
            self.METHOD, "Method", options=list(METHODS), defaultValue=0))
        self.addParameter(QgsProcessingParameterNumber(
            self.DISTANCE, "Scene distance (m)", type=compat.NUMBER_DOUBLE,
            optional=True, minValue=0.01))
        self.addParameter(QgsProcessingParameterBoolean(
            self.OVERLAY, "Write overlay PNGs", defaultValue=True))
        self.addParameter(QgsProcessingParameterFolderDestination(self.OUTPUT, "Output folder"))
        self.addOutput(QgsProcessingOutputNumber(self.COUNT, "Files written"))

    def check_values(self, parameters: dict[str, Any], context: QgsProcessingContext) -> str | None:
        """The rig file and both folders must exist."""
        rig = self.parameterAsFile(parameters, self.RIG, context)
        if not rig or not os.path.isfile(rig):
            return f"Register images: the rig file '{rig}' does not exist — choose the " \
                   "rig.json of 'Calibrate a dual camera'"
        for name in (self.RGB, self.THERMAL):
            path = self.parameterAsFile(parameters, name, context)
            if not path or not os.path.isdir(path):
                return f"Register images: the image folder '{path}' does not exist"
        return None

    def run_step(self, parameters: dict[str, Any], context: QgsProcessingContext,
                 feedback: QgsProcessingFeedback) -> dict[str, Any]:
        """Call register_images."""
        out = self.parameterAsString(parameters, self.OUTPUT, context)
        written, warnings = guard.thermogis("calibration.steps").register_images(
            self.parameterAsFile(parameters, self.RIG, context),
            self.parameterAsFile(parameters, self.RGB, context),
            self.parameterAsFile(parameters, self.THERMAL, context), out,
            method=METHODS[self.parameterAsEnum(parameters, self.METHOD, context)],
            distance=self.optional_double(parameters, self.DISTANCE, context),
            overlay=self.parameterAsBool(parameters, self.OVERLAY, context),
            progress=self.progress(feedback))
        self.warn(feedback, warnings)
        feedback.pushInfo(f"{len(written)} file(s) written to {out}")
        return {self.OUTPUT: out, self.COUNT: len(written)}
