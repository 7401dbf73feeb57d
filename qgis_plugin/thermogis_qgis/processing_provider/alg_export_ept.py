"""Export EPT: an Entwine Point Tile copy of a LAS/LAZ cloud, which every QGIS build opens."""

from __future__ import annotations

import os
from typing import Any

from qgis.core import (
    QgsProcessingContext,
    QgsProcessingFeedback,
    QgsProcessingOutputNumber,
    QgsProcessingParameterBoolean,
    QgsProcessingParameterFile,
    QgsProcessingParameterFolderDestination,
    QgsProcessingParameterNumber,
)

from . import compat, guard, layers
from .base import ThermogisAlgorithm

CLOUD_FILTER = "Point clouds (*.las *.laz *.LAS *.LAZ)"


class Algorithm(ThermogisAlgorithm):
    """thermogis.ept.write_ept."""

    NAME = "exportept"
    DISPLAY_NAME = "Export point cloud to EPT"
    GROUP_ID = "pointcloud"
    HELP = (
        "Writes an Entwine Point Tile (EPT) copy of a LAS/LAZ point cloud: an octree of binary "
        "tiles with every dimension (thermal_mean and the other thermal extra bytes included) and "
        "the cloud's CRS. QGIS builds without PDAL (Debian 12's QGIS 3.22) open only EPT; the "
        "result is added to the project, coloured by thermal_mean when the cloud has it.<br><br>"
        "<b>Input point cloud</b>: a LAS 1.2–1.4 or LAZ file.<br>"
        "<b>Points per tile</b>: the largest number of points in one octree node.<br>"
        "<b>EPT folder</b>: the folder to create; it holds ept.json."
    )

    INPUT = "INPUT"
    MAX_POINTS = "MAX_POINTS"
    LOAD = "LOAD"
    OUTPUT = "OUTPUT"
    POINTS = "POINTS"
    NODES = "NODES"

    _ept_json = ""
    _name = ""

    def initAlgorithm(self, config: dict[str, Any] | None = None) -> None:  # noqa: N802
        """Declare the parameters and outputs."""
        self.addParameter(QgsProcessingParameterFile(
            self.INPUT, "Input point cloud (LAS/LAZ)", behavior=compat.FILE_FILE,
            fileFilter=CLOUD_FILTER))
        self.addParameter(QgsProcessingParameterNumber(
            self.MAX_POINTS, "Points per tile (octree node)", type=compat.NUMBER_INTEGER,
            defaultValue=100_000, minValue=1))
        self.addParameter(QgsProcessingParameterBoolean(
            self.LOAD, "Add the EPT layer to the project", defaultValue=True))
        self.addParameter(QgsProcessingParameterFolderDestination(self.OUTPUT, "EPT folder"))
        self.addOutput(QgsProcessingOutputNumber(self.POINTS, "Points written"))
        self.addOutput(QgsProcessingOutputNumber(self.NODES, "Tiles written"))

    def check_values(self, parameters: dict[str, Any], context: QgsProcessingContext) -> str | None:
        """The input must be an existing LAS/LAZ file."""
        path = self.parameterAsFile(parameters, self.INPUT, context)
        if not path or not os.path.isfile(path):
            return (f"Export EPT: the input point cloud '{path}' does not exist — choose a .las "
                    "or .laz file")
        if not path.lower().endswith((".las", ".laz")):
            return f"Export EPT: '{path}' is not a LAS/LAZ file — choose a .las or .laz file"
        return None

    def run_step(self, parameters: dict[str, Any], context: QgsProcessingContext,
            feedback: QgsProcessingFeedback) -> dict[str, Any]:
        """Call write_ept."""
        ept = guard.thermogis("ept")
        source = self.parameterAsFile(parameters, self.INPUT, context)
        out = self.parameterAsString(parameters, self.OUTPUT, context)
        summary = ept.write_ept(
            source, out, max_points=self.parameterAsInt(parameters, self.MAX_POINTS, context),
            progress=self.progress(feedback))
        feedback.pushInfo(f"{summary.path}: {summary.points} points in {summary.nodes} tiles "
                          f"(largest {summary.max_node_points}); dimensions: "
                          f"{', '.join(summary.dimensions)}")
        if self.parameterAsBool(parameters, self.LOAD, context):
            self._ept_json = str(summary.path)
            self._name = os.path.splitext(os.path.basename(source))[0]
        return {self.OUTPUT: out, self.POINTS: summary.points,
                self.NODES: summary.nodes}

    def postProcessAlgorithm(  # noqa: N802 - QGIS API
        self, context: QgsProcessingContext, feedback: QgsProcessingFeedback
    ) -> dict[str, Any]:
        """Add the EPT layer (main thread): 3.22 cannot auto-load point clouds."""
        if self._ept_json:
            layers.drop_from_auto_load(context, [os.path.dirname(self._ept_json)])
            layers.add_point_cloud(context, feedback, self._ept_json, self._name)
        return {}
