"""Cloud info: points, CRS, bounds, dimensions and thermal ranges of a LAS/LAZ or EPT cloud."""

from __future__ import annotations

import os
from typing import Any

from qgis.core import (
    QgsProcessingContext,
    QgsProcessingFeedback,
    QgsProcessingOutputNumber,
    QgsProcessingOutputString,
    QgsProcessingParameterBoolean,
    QgsProcessingParameterFile,
)

from . import compat, guard
from .base import ThermogisAlgorithm


class Algorithm(ThermogisAlgorithm):
    """thermogis.cloudinfo.cloud_info."""

    NAME = "cloudinfo"
    DISPLAY_NAME = "Point cloud info"
    GROUP_ID = "pointcloud"
    WRITES = False
    HELP = (
        "Describes a point cloud without changing it: number of points, CRS, bounds, the "
        "dimensions (thermal extra bytes included) and, for fused clouds, the range of the thermal "
        "attributes and how many points were observed.<br><br>"
        "<b>Point cloud</b>: a LAS/LAZ file or an EPT dataset's ept.json.<br>"
        "<b>Header only</b>: for a LAS/LAZ without thermal dimensions, read only the header "
        "(fast; does not notice a truncated file)."
    )

    INPUT = "INPUT"
    QUICK = "QUICK"
    POINTS = "POINTS"
    CRS = "CRS"
    DIMENSIONS = "DIMENSIONS"
    OBSERVED = "OBSERVED"
    THERMAL_MIN = "THERMAL_MIN"
    THERMAL_MAX = "THERMAL_MAX"

    def initAlgorithm(self, config: dict[str, Any] | None = None) -> None:  # noqa: N802
        """Declare the parameters and outputs."""
        self.addParameter(QgsProcessingParameterFile(
            self.INPUT, "Point cloud (LAS/LAZ or ept.json)", behavior=compat.FILE_FILE,
            fileFilter="Point clouds (*.las *.laz *.LAS *.LAZ ept.json)"))
        self.addParameter(QgsProcessingParameterBoolean(
            self.QUICK, "Header only (fast)", defaultValue=False))
        self.addOutput(QgsProcessingOutputNumber(self.POINTS, "Points"))
        self.addOutput(QgsProcessingOutputString(self.CRS, "CRS (authority:code)"))
        self.addOutput(QgsProcessingOutputString(self.DIMENSIONS, "Dimensions"))
        self.addOutput(QgsProcessingOutputNumber(self.OBSERVED, "Points with thermal values"))
        self.addOutput(QgsProcessingOutputNumber(self.THERMAL_MIN, "thermal_mean minimum"))
        self.addOutput(QgsProcessingOutputNumber(self.THERMAL_MAX, "thermal_mean maximum"))

    def check_values(self, parameters: dict[str, Any], context: QgsProcessingContext) -> str | None:
        """The input must exist."""
        path = self.parameterAsFile(parameters, self.INPUT, context)
        if not path or not os.path.exists(path):
            return f"Point cloud info: '{path}' does not exist — choose a .las, .laz or " \
                   "ept.json file"
        return None

    def run_step(self, parameters: dict[str, Any], context: QgsProcessingContext,
            feedback: QgsProcessingFeedback) -> dict[str, Any]:
        """Call cloud_info and log its lines."""
        info = guard.thermogis("cloudinfo").cloud_info(
            self.parameterAsFile(parameters, self.INPUT, context),
            quick=self.parameterAsBool(parameters, self.QUICK, context))
        for line in info.lines():
            feedback.pushInfo(line)
        mean = info.thermal.get("thermal_mean", {})
        return {
            self.POINTS: info.points,
            self.CRS: info.crs_authid,
            self.DIMENSIONS: ",".join(info.dimensions),
            self.OBSERVED: info.observed if info.observed is not None else mean.get("count"),
            self.THERMAL_MIN: mean.get("minimum"),
            self.THERMAL_MAX: mean.get("maximum"),
        }
