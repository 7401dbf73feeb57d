"""Calibrate a camera: intrinsics and distortion from board images (sensor.json + report)."""

from __future__ import annotations

import os
from typing import Any

from qgis.core import (
    QgsProcessingContext,
    QgsProcessingFeedback,
    QgsProcessingOutputFolder,
    QgsProcessingOutputNumber,
    QgsProcessingParameterBoolean,
    QgsProcessingParameterEnum,
    QgsProcessingParameterFile,
    QgsProcessingParameterFileDestination,
    QgsProcessingParameterNumber,
    QgsProcessingParameterString,
)

from . import board, compat, guard
from .base import ThermogisAlgorithm

KINDS = ("decide per image", "visible (RGB)", "thermal")


class Algorithm(ThermogisAlgorithm):
    """thermogis.calibration.steps.calibrate_camera."""

    NAME = "calibrate"
    DISPLAY_NAME = "Calibrate a camera"
    GROUP_ID = "calibration"
    HELP = (
        "Finds a calibration board in every image of a folder and estimates the camera's focal "
        "lengths, principal point and Brown–Conrady distortion (k1 k2 p1 p2 k3, as OpenCV). "
        "Writes sensor.json (one sensor in cameras.json form) and a report folder (JSON, "
        "markdown and PNGs of the detected corners).<br><br>"
        "<b>Board images</b>: a folder of images of the board from one camera.<br>"
        + board.HELP + "<br>"
        "<b>Images are</b>: thermal images are read as temperatures and pre-processed (foil "
        "boards, inverted contrast); 'decide per image' treats non-8-bit images as thermal.<br>"
        "<b>Sensor name</b>: empty = rgb, or thermal for thermal images.<br>"
        "<b>Fewest views</b>: the run fails with fewer usable views.<br>"
        "<b>Hold k3 at 0</b>: for few views or narrow lenses.<br>"
        "<b>Image size</b>: WIDTHxHEIGHT to calibrate for; images of other sizes are left out "
        "(empty = the most common size).<br>"
        "<b>Report folder</b>: new, or holding none of the report's files (empty = "
        "&lt;sensor&gt;.report beside the sensor file).<br>"
        "<b>cameras.json to update</b>: optional; the sensor is written into it in place."
    )

    IMAGES = "IMAGES"
    KIND = "KIND"
    SENSOR_NAME = "SENSOR_NAME"
    MIN_VIEWS = "MIN_VIEWS"
    FIX_K3 = "FIX_K3"
    SIZE = "SIZE"
    REPORT_DIR = "REPORT_DIR"
    CAMERAS = "CAMERAS"
    OUTPUT = "OUTPUT"
    REPORT = "REPORT"
    RMS = "RMS"
    VIEWS_USED = "VIEWS_USED"
    FX = "FX"
    FY = "FY"

    def initAlgorithm(self, config: dict[str, Any] | None = None) -> None:  # noqa: N802
        """Declare the parameters and outputs."""
        self.addParameter(QgsProcessingParameterFile(
            self.IMAGES, "Board images (folder)", behavior=compat.FILE_FOLDER))
        board.add_parameters(self)
        self.addParameter(QgsProcessingParameterEnum(
            self.KIND, "Images are", options=list(KINDS), defaultValue=0))
        self.addParameter(QgsProcessingParameterString(
            self.SENSOR_NAME, "Sensor name", optional=True))
        self.addParameter(QgsProcessingParameterNumber(
            self.MIN_VIEWS, "Fewest usable views", type=compat.NUMBER_INTEGER, defaultValue=5,
            minValue=1))
        self.addParameter(QgsProcessingParameterBoolean(
            self.FIX_K3, "Hold k3 at 0", defaultValue=False))
        self.addParameter(QgsProcessingParameterString(
            self.SIZE, "Image size (WxH)", optional=True))
        self.addParameter(QgsProcessingParameterFile(
            self.REPORT_DIR, "Report folder",
            behavior=compat.FILE_FOLDER, optional=True))
        self.addParameter(QgsProcessingParameterFile(
            self.CAMERAS, "cameras.json to update", behavior=compat.FILE_FILE,
            fileFilter="thermogis cameras (*.json)", optional=True))
        self.addParameter(QgsProcessingParameterFileDestination(
            self.OUTPUT, "Sensor (sensor.json)", fileFilter="JSON (*.json)"))
        self.addOutput(QgsProcessingOutputFolder(self.REPORT, "Report folder"))
        self.addOutput(QgsProcessingOutputNumber(self.RMS, "RMS reprojection error (px)"))
        self.addOutput(QgsProcessingOutputNumber(self.VIEWS_USED, "Views used"))
        self.addOutput(QgsProcessingOutputNumber(self.FX, "fx (px)"))
        self.addOutput(QgsProcessingOutputNumber(self.FY, "fy (px)"))

    def check_values(self, parameters: dict[str, Any], context: QgsProcessingContext) -> str | None:
        """The image folder (and the cameras.json, when given) must exist."""
        images = self.parameterAsFile(parameters, self.IMAGES, context)
        if not images or not os.path.isdir(images):
            return f"Calibrate: the board image folder '{images}' does not exist — choose " \
                   "the folder of board images"
        cameras = self.parameterAsFile(parameters, self.CAMERAS, context)
        if cameras and not os.path.isfile(cameras):
            return f"Calibrate: the cameras file '{cameras}' does not exist — leave it empty " \
                   "or choose an existing cameras.json"
        size = self.parameterAsString(parameters, self.SIZE, context)
        if size and _size(size) is None:
            return f"Calibrate: the image size '{size}' is not WIDTHxHEIGHT — write e.g. 640x512"
        return None

    def run_step(self, parameters: dict[str, Any], context: QgsProcessingContext,
                 feedback: QgsProcessingFeedback) -> dict[str, Any]:
        """Call calibrate_camera."""
        kind = self.parameterAsEnum(parameters, self.KIND, context)
        out = self.parameterAsFileOutput(parameters, self.OUTPUT, context)
        res, written = guard.thermogis("calibration.steps").calibrate_camera(
            self.parameterAsFile(parameters, self.IMAGES, context),
            board.board(self, parameters, context), out,
            name=self.parameterAsString(parameters, self.SENSOR_NAME, context) or None,
            thermal=(None, False, True)[kind],
            min_views=self.parameterAsInt(parameters, self.MIN_VIEWS, context),
            fix_k3=self.parameterAsBool(parameters, self.FIX_K3, context),
            size=_size(self.parameterAsString(parameters, self.SIZE, context)),
            report_dir=self.parameterAsFile(parameters, self.REPORT_DIR, context) or None,
            cameras=self.parameterAsFile(parameters, self.CAMERAS, context) or None,
            progress=self.progress(feedback))
        self.warn(feedback, written.warnings)
        s = res.sensor
        feedback.pushInfo(f"{len(res.used)} of {len(res.views)} views, RMS {res.rms:.3f} px, "
                          f"fx {s.fx:.1f} fy {s.fy:.1f} cx {s.cx:.1f} cy {s.cy:.1f} "
                          f"k1 {s.k1:.4f} → {out}")
        return {self.OUTPUT: out, self.REPORT: str(written.report), self.RMS: float(res.rms),
                self.VIEWS_USED: len(res.used), self.FX: float(s.fx), self.FY: float(s.fy)}


def _size(text: str) -> tuple[int, int] | None:
    """``"640x512"`` (or ``640×512``) as (width, height); None when empty or not that form."""
    try:
        w, h = (int(v) for v in text.lower().replace("×", "x").split("x"))
    except ValueError:
        return None
    return (w, h) if w > 0 and h > 0 else None
