"""Export poses: cameras.json written in another suite's format, to check it there."""

from __future__ import annotations

import os
from typing import Any

from qgis.core import (
    QgsProcessingContext,
    QgsProcessingFeedback,
    QgsProcessingOutputNumber,
    QgsProcessingParameterEnum,
    QgsProcessingParameterFile,
    QgsProcessingParameterFileDestination,
)

from . import compat, guard
from .base import ThermogisAlgorithm

# thermogis.cli.poses.EXPORTS, in this order (the enum stores indices).
FORMATS = ("colmap", "contextcapture", "bundler")


class Algorithm(ThermogisAlgorithm):
    """thermogis.poses.colmap / contextcapture / bundler writers (``poses export``)."""

    NAME = "exportposes"
    DISPLAY_NAME = "Export camera poses"
    GROUP_ID = "posecheck"
    HELP = (
        "Writes a cameras.json in another photogrammetry suite's format, to look at the poses "
        "there. COLMAP and Bundler files get local coordinates (the CRS minus cameras.json's "
        "offset); ContextCapture BlocksExchange XML gets full CRS coordinates and the CRS."
        "<br><br><b>Cameras</b>: the cameras.json to export.<br>"
        "<b>Format</b>: colmap (cameras.txt, images.txt, points3D.txt in the chosen file's "
        "folder), contextcapture (an .xml file) or bundler (bundle.out, with list.txt beside "
        "it).<br><b>Output file</b>: for colmap, any file name in the new or empty folder to "
        "write into."
    )

    CAMERAS = "CAMERAS"
    FORMAT = "FORMAT"
    OUTPUT = "OUTPUT"
    IMAGES = "IMAGES"

    def initAlgorithm(self, config: dict[str, Any] | None = None) -> None:  # noqa: N802
        """Declare the parameters and outputs."""
        self.addParameter(QgsProcessingParameterFile(
            self.CAMERAS, "Cameras (cameras.json)", behavior=compat.FILE_FILE,
            fileFilter="thermogis cameras (*.json)"))
        self.addParameter(QgsProcessingParameterEnum(
            self.FORMAT, "Format", options=list(FORMATS), defaultValue=0))
        self.addParameter(QgsProcessingParameterFileDestination(
            self.OUTPUT, "Output file",
            fileFilter="COLMAP (cameras.txt);;BlocksExchange XML (*.xml);;Bundler (*.out)"))
        self.addOutput(QgsProcessingOutputNumber(self.IMAGES, "Images exported"))

    def check_values(self, parameters: dict[str, Any], context: QgsProcessingContext) -> str | None:
        """The cameras file must exist; the output's suffix must fit the format."""
        cameras = self.parameterAsFile(parameters, self.CAMERAS, context)
        if not cameras or not os.path.isfile(cameras):
            return f"Export poses: the cameras file '{cameras}' does not exist — choose a " \
                   "cameras.json"
        fmt = FORMATS[self.parameterAsEnum(parameters, self.FORMAT, context)]
        out = self.parameterAsFileOutput(parameters, self.OUTPUT, context)
        suffix = {"contextcapture": ".xml", "bundler": ".out"}.get(fmt)
        if out and suffix and not out.lower().endswith(suffix):
            return f"Export poses: the {fmt} output '{out}' must end in {suffix}"
        return None

    def run_step(self, parameters: dict[str, Any], context: QgsProcessingContext,
                 feedback: QgsProcessingFeedback) -> dict[str, Any]:
        """Write the chosen suite's files (the guarded writer checks them first)."""
        tg = guard.thermogis()
        atomic = guard.thermogis("atomic")
        cameras_path = self.parameterAsFile(parameters, self.CAMERAS, context)
        fmt = FORMATS[self.parameterAsEnum(parameters, self.FORMAT, context)]
        out = self.parameterAsFileOutput(parameters, self.OUTPUT, context)
        if fmt == "colmap":
            colmap = guard.thermogis("poses.colmap")
            target = os.path.dirname(out) if out.lower().endswith(".txt") else out
            atomic.check_folder(target, [cameras_path], names=colmap.TEXT_FILES)
        elif fmt == "contextcapture":
            target = out
            atomic.check_file(out, [cameras_path], suffixes=(".xml",))
        else:
            target = out
            atomic.check_file(out, [cameras_path], suffixes=(".out",))
            atomic.check_file(os.path.join(os.path.dirname(out), "list.txt"), [cameras_path])
        cams = tg.read_cameras(cameras_path)
        model = guard.thermogis("poses.model").PoseModel(cams)
        if fmt == "colmap":
            guard.thermogis("poses.colmap").write_text(target, model)
        elif fmt == "contextcapture":
            guard.thermogis("poses.contextcapture").write_contextcapture(target, cams)
        else:
            guard.thermogis("poses.bundler").write_bundler(
                target, os.path.join(os.path.dirname(out), "list.txt"), model)
        feedback.pushInfo(f"{target}: {len(cams.images)} images ({fmt})")
        return {self.OUTPUT: target, self.IMAGES: len(cams.images)}
