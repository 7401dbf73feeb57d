"""Check poses: reprojection statistics per image, before fusing."""

from __future__ import annotations

import dataclasses
import math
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

from . import compat, guard, positions
from .alg_import_poses import NAMES as SUITES
from .base import ThermogisAlgorithm

FORMATS = ("cameras",) + SUITES


class Algorithm(ThermogisAlgorithm):
    """thermogis.poses.check.check_poses."""

    NAME = "checkposes"
    DISPLAY_NAME = "Check camera poses"
    GROUP_ID = "posecheck"
    HELP = (
        "Reprojection statistics per image, to see whether poses are right before fusing. A "
        "suite's model (with its 2D observations) gives per image the median / mean / RMS / "
        "90th percentile / largest reprojection error in pixels and the observed points behind "
        "the camera (a flipped pose); a cameras.json with a point cloud gives per image the "
        "share of the cloud inside its frame.<br><br>"
        "<b>Poses</b>: cameras.json, or the suite's file (as in 'Import camera poses').<br>"
        "<b>Format</b>: cameras (needs a cloud) or the suite.<br>"
        "<b>Cloud</b>: LAS/LAZ/PLY in the cameras' CRS (cameras format).<br>"
        "<b>Images folder / Bundler list / tracks</b>: as for the import (Bundler: list.txt "
        "beside bundle.out, OpenSfM: tracks.csv beside the reconstruction by default).<br>"
        "<b>Table</b>: optional CSV, one row per image.<br>"
        + positions.HELP + " Its fields are the table's columns."
    )

    INPUT = "INPUT"
    FORMAT = "FORMAT"
    CLOUD = "CLOUD"
    IMAGES = "IMAGES"
    LIST = "LIST"
    TRACKS = "TRACKS"
    TABLE = "TABLE"
    CHECKED = "CHECKED"
    OBSERVATIONS = "OBSERVATIONS"
    MEDIAN_PX = "MEDIAN_PX"
    RMS_PX = "RMS_PX"
    MIN_IN_FRAME = "MIN_IN_FRAME"

    _positions: str | None = None

    def initAlgorithm(self, config: dict[str, Any] | None = None) -> None:  # noqa: N802
        """Declare the parameters and outputs."""
        self.addParameter(QgsProcessingParameterFile(
            self.INPUT, "Poses (cameras.json or the suite's file)", behavior=compat.FILE_FILE))
        self.addParameter(QgsProcessingParameterEnum(
            self.FORMAT, "Format", options=list(FORMATS), defaultValue=0))
        self.addParameter(QgsProcessingParameterFile(
            self.CLOUD, "Cloud (cameras format)", behavior=compat.FILE_FILE,
            fileFilter="Point clouds (*.las *.laz *.ply *.LAS *.LAZ *.PLY)", optional=True))
        self.addParameter(QgsProcessingParameterFile(
            self.IMAGES, "Images folder", behavior=compat.FILE_FOLDER, optional=True))
        self.addParameter(QgsProcessingParameterFile(
            self.LIST, "Bundler image list (list.txt)", behavior=compat.FILE_FILE,
            fileFilter="Text (*.txt)", optional=True))
        self.addParameter(QgsProcessingParameterFile(
            self.TRACKS, "OpenSfM tracks.csv", behavior=compat.FILE_FILE, optional=True))
        self.addParameter(QgsProcessingParameterFileDestination(
            self.TABLE, "Table (CSV)", fileFilter="CSV (*.csv)", optional=True,
            createByDefault=False))
        positions.add_parameter(self)
        self.addOutput(QgsProcessingOutputNumber(self.CHECKED, "Images checked"))
        self.addOutput(QgsProcessingOutputNumber(self.OBSERVATIONS, "Observations"))
        self.addOutput(QgsProcessingOutputNumber(self.MEDIAN_PX, "Median error (px)"))
        self.addOutput(QgsProcessingOutputNumber(self.RMS_PX, "RMS error (px)"))
        self.addOutput(QgsProcessingOutputNumber(self.MIN_IN_FRAME,
                                                 "Smallest share of the cloud in a frame"))

    def check_values(self, parameters: dict[str, Any], context: QgsProcessingContext) -> str | None:
        """The poses must exist; the cameras format needs an existing cloud."""
        path = self.parameterAsFile(parameters, self.INPUT, context)
        if not path or not os.path.exists(path):
            return f"Check poses: '{path}' does not exist — choose a cameras.json or a " \
                   "suite's pose file"
        if FORMATS[self.parameterAsEnum(parameters, self.FORMAT, context)] == "cameras":
            cloud = self.parameterAsFile(parameters, self.CLOUD, context)
            if not cloud:
                return "Check poses: a cameras.json holds no observations — give a cloud, or " \
                       "choose the suite's format to check its model"
            if not os.path.isfile(cloud):
                return f"Check poses: the cloud '{cloud}' does not exist"
        return None

    def run_step(self, parameters: dict[str, Any], context: QgsProcessingContext,
                 feedback: QgsProcessingFeedback) -> dict[str, Any]:
        """Call check_poses (→ write_table, camera positions)."""
        check = guard.thermogis("poses.check")
        fmt = FORMATS[self.parameterAsEnum(parameters, self.FORMAT, context)]
        result = check.check_poses(
            self.parameterAsFile(parameters, self.INPUT, context), fmt,
            cloud=self.parameterAsFile(parameters, self.CLOUD, context) or None,
            images=self.parameterAsFile(parameters, self.IMAGES, context) or None,
            list_file=self.parameterAsFile(parameters, self.LIST, context) or None,
            tracks=self.parameterAsFile(parameters, self.TRACKS, context) or None,
            progress=self.progress(feedback))
        for r in result.rows:
            feedback.pushInfo("  ".join(f"{k} {_text(getattr(r, k))}" for k in check.FIELDS))
        s = result.summary()
        feedback.pushInfo("overall: " + ", ".join(f"{k} {_text(v)}" for k, v in s.items()))
        table = self.parameterAsFileOutput(parameters, self.TABLE, context)
        if table:
            check.write_table(table, result.rows)
        rows = {r.id: {k: v for k, v in dataclasses.asdict(r).items() if k != "id"}
                for r in result.rows}
        self._positions = positions.write(self, parameters, context, feedback, result.cameras,
                                          rows, "in_frame" if fmt == "cameras" else "rms_px")
        in_frame = [r.in_frame for r in result.rows if math.isfinite(r.in_frame)]
        return {self.TABLE: table or None, positions.POSITIONS: self._positions,
                self.CHECKED: len(result.rows), self.OBSERVATIONS: int(s["observations"]),
                self.MEDIAN_PX: s.get("median_px"), self.RMS_PX: s.get("rms_px"),
                self.MIN_IN_FRAME: min(in_frame) if in_frame else None}

    def postProcessAlgorithm(  # noqa: N802 - QGIS API
        self, context: QgsProcessingContext, feedback: QgsProcessingFeedback
    ) -> dict[str, Any]:
        """Add the camera positions layer."""
        positions.add(context, feedback, self._positions, "checked cameras")
        return {}


def _text(v: Any) -> str:
    return f"{v:.3f}" if isinstance(v, float) else str(v)
