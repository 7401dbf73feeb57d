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
    """thermogis.poses.thermal.thermal_poses (``thermogis poses thermal``)."""

    NAME = "thermalposes"
    DISPLAY_NAME = "Pose thermal images through the rig"
    GROUP_ID = "georef"
    HELP = (
        "Gives each thermal image the pose of its paired RGB image moved by the rig (the fixed "
        "thermal ⇐ RGB pose of a dual camera) and writes a new cameras.json.<br><br>"
        "<b>Pairing</b>: a thermal image pairs with the RGB image of the same file name once "
        "the band suffix is removed (DJI_0001_T.JPG ↔ DJI_0001_W.JPG, "
        "…-radiometric.jpg ↔ …-visible.jpg, _thermal ↔ _rgb); a pairs CSV names any other "
        "partners. Images without a partner are listed and left out.<br>"
        "<b>Cameras</b>: cameras.json with the posed RGB images (and, without a rig file, the "
        "thermal sensor and its rig entry).<br>"
        "<b>Rig file</b>: optional rig.json from 'Calibrate a dual camera' (its sensors and "
        "rig entry are copied into the output).<br>"
        "<b>Thermal sensor</b>: the rig entry to use when there are several.<br>"
        "<b>Pairs</b>: CSV with the columns thermal,rgb (file names).<br>"
        "<b>Thermal images</b>: the folder of thermal images to add; thermal images already "
        "in the cameras file are re-posed."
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
            self.SENSOR, "Thermal sensor", optional=True))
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
        """The inputs that are given must exist."""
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
        return None

    def run_step(self, parameters: dict[str, Any], context: QgsProcessingContext,
                 feedback: QgsProcessingFeedback) -> dict[str, Any]:
        """thermal_poses (the CLI's step), then write_cameras."""
        step = guard.thermogis("poses.thermal")
        atomic = guard.thermogis("atomic")
        cameras = self.parameterAsFile(parameters, self.CAMERAS, context)
        rig = self.parameterAsFile(parameters, self.RIG, context) or None
        pairs = self.parameterAsFile(parameters, self.PAIRS, context) or None
        folder = self.parameterAsFile(parameters, self.THERMAL_IMAGES, context) or None
        sensor = self.parameterAsString(parameters, self.SENSOR, context) or None
        out = self.parameterAsFileOutput(parameters, self.OUTPUT, context)
        atomic.check_file(out, [p for p in (cameras, rig, folder, pairs) if p],
                          suffixes=(".json",))
        result = step.thermal_poses(cameras, out, rig=rig, sensor=sensor,
                                    thermal_images=folder, pairs=pairs)
        self.warn(feedback, [f"no RGB partner, not posed: {n}" for n in result.unmatched])
        guard.thermogis("cameras").write_cameras(out, result.cameras)
        feedback.pushInfo(f"{out}: {result.posed} thermal images posed through the rig "
                          f"({len(result.unmatched)} without an RGB partner)")
        return {self.OUTPUT: out, self.POSED: result.posed, self.UNPOSED: len(result.unmatched)}
