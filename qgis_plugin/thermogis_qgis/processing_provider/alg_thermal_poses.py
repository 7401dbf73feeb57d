"""Thermal poses: each thermal image posed from its paired RGB image through the rig."""

from __future__ import annotations

import os
from typing import Any

from qgis.core import (
    QgsProcessingContext,
    QgsProcessingFeedback,
    QgsProcessingOutputNumber,
    QgsProcessingParameterFile,
    QgsProcessingParameterFileDestination,
    QgsProcessingParameterString,
)

from . import compat, guard
from .base import ThermogisAlgorithm


class Algorithm(ThermogisAlgorithm):
    """thermogis.poses.thermalstep (``poses thermal``; with a rig.json, ``rig-poses``)."""

    NAME = "thermalposes"
    DISPLAY_NAME = "Pose thermal images through the rig"
    GROUP_ID = "georef"
    HELP = (
        "Gives each thermal image the pose of its paired RGB image moved by the rig (the fixed "
        "thermal ⇐ RGB pose of a dual camera) and writes a new cameras.json.<br><br>"
        "<b>Cameras</b>: cameras.json with the posed RGB images (and, without a rig file, the "
        "thermal sensor and its rig entry).<br>"
        "<b>Rig file</b>: optional rig.json from 'Calibrate a dual camera'; images then pair "
        "by file name and the output must lie beside the input cameras.json.<br>"
        "<b>Thermal sensor</b>: the sensor name of the rig entry in cameras.json.<br>"
        "<b>Pairs</b>: CSV with the columns thermal,rgb (file names); without it the thermal "
        "image folder pairs with the RGB images in sorted order (equal counts needed).<br>"
        "<b>Thermal images</b>: the folder of thermal images to add."
    )

    CAMERAS = "CAMERAS"
    RIG = "RIG"
    SENSOR = "SENSOR"
    PAIRS = "PAIRS"
    THERMAL_IMAGES = "THERMAL_IMAGES"
    OUTPUT = "OUTPUT"
    POSED = "POSED"
    UNPOSED = "UNPOSED"

    def initAlgorithm(self, config: dict[str, Any] | None = None) -> None:  # noqa: N802
        """Declare the parameters and outputs."""
        self.addParameter(QgsProcessingParameterFile(
            self.CAMERAS, "Cameras (cameras.json)", behavior=compat.FILE_FILE,
            fileFilter="thermogis cameras (*.json)"))
        self.addParameter(QgsProcessingParameterFile(
            self.RIG, "Rig file (rig.json)", behavior=compat.FILE_FILE,
            fileFilter="JSON (*.json)", optional=True))
        self.addParameter(QgsProcessingParameterString(
            self.SENSOR, "Thermal sensor", defaultValue="thermal"))
        self.addParameter(QgsProcessingParameterFile(
            self.PAIRS, "Pairs (CSV thermal,rgb)", behavior=compat.FILE_FILE,
            fileFilter="CSV (*.csv)", optional=True))
        self.addParameter(QgsProcessingParameterFile(
            self.THERMAL_IMAGES, "Thermal images (folder)", behavior=compat.FILE_FOLDER,
            optional=True))
        self.addParameter(QgsProcessingParameterFileDestination(
            self.OUTPUT, "New cameras.json", fileFilter="thermogis cameras (*.json)"))
        self.addOutput(QgsProcessingOutputNumber(self.POSED, "Thermal images posed"))
        self.addOutput(QgsProcessingOutputNumber(self.UNPOSED, "Without an RGB partner"))

    def check_values(self, parameters: dict[str, Any], context: QgsProcessingContext) -> str | None:
        """Inputs must exist; a pairing must be given; a rig file pairs by name itself."""
        cameras = self.parameterAsFile(parameters, self.CAMERAS, context)
        if not cameras or not os.path.isfile(cameras):
            return f"Thermal poses: the cameras file '{cameras}' does not exist — choose the " \
                   "cameras.json with the RGB poses"
        rig = self.parameterAsFile(parameters, self.RIG, context)
        pairs = self.parameterAsFile(parameters, self.PAIRS, context)
        folder = self.parameterAsFile(parameters, self.THERMAL_IMAGES, context)
        for path, what in ((rig, "rig file"), (pairs, "pairs CSV")):
            if path and not os.path.isfile(path):
                return f"Thermal poses: the {what} '{path}' does not exist"
        if folder and not os.path.isdir(folder):
            return f"Thermal poses: the thermal image folder '{folder}' does not exist"
        if rig and pairs:
            return "Thermal poses: a rig file pairs images by file name — leave the pairs CSV " \
                   "empty, or the rig file to use cameras.json's rig entry"
        if not rig and not pairs and not folder:
            return "Thermal poses: give a pairs CSV or a thermal image folder (or a rig file)"
        return None

    def run_step(self, parameters: dict[str, Any], context: QgsProcessingContext,
                 feedback: QgsProcessingFeedback) -> dict[str, Any]:
        """pose_from_rig_file or pose_from_pairs, then write_cameras."""
        step = guard.thermogis("poses.thermalstep")
        cameras = self.parameterAsFile(parameters, self.CAMERAS, context)
        rig = self.parameterAsFile(parameters, self.RIG, context) or None
        folder = self.parameterAsFile(parameters, self.THERMAL_IMAGES, context) or None
        out = self.parameterAsFileOutput(parameters, self.OUTPUT, context)
        if rig:
            result = step.pose_from_rig_file(cameras, rig, out, thermal_images=folder)
        else:
            result = step.pose_from_pairs(
                cameras, out, sensor=self.parameterAsString(parameters, self.SENSOR, context),
                pairs=self.parameterAsFile(parameters, self.PAIRS, context) or None,
                thermal_images=folder)
        self.warn(feedback, [f"no RGB partner, not posed: {n}" for n in result.unposed])
        guard.thermogis("cameras").write_cameras(out, result.cameras)
        feedback.pushInfo(f"{out}: {result.posed} thermal images posed through the rig "
                          f"({len(result.unposed)} without an RGB partner)")
        return {self.OUTPUT: out, self.POSED: result.posed, self.UNPOSED: len(result.unposed)}
