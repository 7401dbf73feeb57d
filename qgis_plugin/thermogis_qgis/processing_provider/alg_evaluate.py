"""Evaluate a fused cloud: the fusion-quality metrics of Hou (2021) (SD histogram, SAV, EMD)."""

from __future__ import annotations

import os
from typing import Any

from qgis.core import (
    QgsProcessingContext,
    QgsProcessingFeedback,
    QgsProcessingOutputFile,
    QgsProcessingOutputNumber,
    QgsProcessingParameterFile,
    QgsProcessingParameterFolderDestination,
    QgsProcessingParameterString,
)

from . import compat, guard
from .base import ThermogisAlgorithm

ALL = "all buildings with surroundings"  # the subgroup of every point (thermogis.evaluate)


class Algorithm(ThermogisAlgorithm):
    """thermogis.evaluate.evaluate."""

    NAME = "evaluate"
    DISPLAY_NAME = "Evaluate a fused cloud"
    GROUP_ID = "evaluation"
    HELP = (
        "The fusion-quality metrics of Hou (2021) for a fused cloud, per subgroup (each "
        "building, all buildings, all with surroundings, the building envelope (roofs, facades "
        "and glazing) and each component of the cloud's classes): the per-point "
        "SD histogram, SAV (mean SD of the points seen at least twice) and EMD against the ideal "
        "histogram; with a simulated survey's truth also bias, MAE, RMSE, coverage and the "
        "classification's accuracy. Writes report.md, report.json, groups.csv and the "
        "figures.<br><br>"
        "<b>Fused cloud</b>: LAS/LAZ from 'Fuse thermal images onto a point cloud'.<br>"
        "<b>Truth</b>: optional; a simulated survey folder (or its truth/points.npz).<br>"
        "<b>Building field</b>: optional per-point field with a building id (< 0: not a "
        "building); default: from the truth, else classes only.<br>"
        "<b>Report folder</b>: where to write the report."
    )

    INPUT = "INPUT"
    TRUTH = "TRUTH"
    GROUPS = "GROUPS"
    OUTPUT = "OUTPUT"
    REPORT = "REPORT"
    POINTS = "POINTS"
    MULTI = "MULTI"
    SAV = "SAV"
    EMD = "EMD"
    RMSE = "RMSE"
    BIAS = "BIAS"

    def initAlgorithm(self, config: dict[str, Any] | None = None) -> None:  # noqa: N802
        """Declare the parameters and outputs."""
        self.addParameter(QgsProcessingParameterFile(
            self.INPUT, "Fused cloud (LAS/LAZ)", behavior=compat.FILE_FILE,
            fileFilter="Point clouds (*.las *.laz *.LAS *.LAZ)"))
        self.addParameter(QgsProcessingParameterFile(
            self.TRUTH, "Truth: simulated survey folder",
            behavior=compat.FILE_FOLDER, optional=True))
        self.addParameter(QgsProcessingParameterString(
            self.GROUPS, "Building id field", optional=True))
        self.addParameter(QgsProcessingParameterFolderDestination(self.OUTPUT, "Report folder"))
        self.addOutput(QgsProcessingOutputFile(self.REPORT, "report.md"))
        self.addOutput(QgsProcessingOutputNumber(self.POINTS, "Points"))
        self.addOutput(QgsProcessingOutputNumber(self.MULTI, "Points seen at least twice"))
        self.addOutput(QgsProcessingOutputNumber(self.SAV, "SAV (K)"))
        self.addOutput(QgsProcessingOutputNumber(self.EMD, "EMD (K)"))
        self.addOutput(QgsProcessingOutputNumber(self.RMSE, "RMSE against the truth (K)"))
        self.addOutput(QgsProcessingOutputNumber(self.BIAS, "Bias against the truth (K)"))

    def check_values(self, parameters: dict[str, Any], context: QgsProcessingContext) -> str | None:
        """The fused cloud (and the truth, when given) must exist."""
        path = self.parameterAsFile(parameters, self.INPUT, context)
        if not path or not os.path.isfile(path):
            return f"Evaluate: the fused cloud '{path}' does not exist — choose the output of " \
                   "'Fuse thermal images onto a point cloud'"
        truth = self.parameterAsFile(parameters, self.TRUTH, context)
        if truth and not os.path.exists(truth):
            return f"Evaluate: the truth '{truth}' does not exist — leave it empty or choose " \
                   "the simulated survey's folder"
        return None

    def run_step(self, parameters: dict[str, Any], context: QgsProcessingContext,
                 feedback: QgsProcessingFeedback) -> dict[str, Any]:
        """Call evaluate."""
        out = self.parameterAsString(parameters, self.OUTPUT, context)
        doc = guard.thermogis("evaluate").evaluate(
            self.parameterAsFile(parameters, self.INPUT, context), out,
            groups_field=self.parameterAsString(parameters, self.GROUPS, context) or None,
            truth=self.parameterAsFile(parameters, self.TRUTH, context) or None,
            progress=self.progress(feedback))
        g = doc["groups"][ALL]
        truth = g.get("truth") or {}
        feedback.pushInfo(f"{g['points']} points, {g['multi']} seen at least twice, SAV "
                          f"{_text(g['sav'])} K, EMD {_text(g['emd'])} K"
                          + (f", RMSE {_text(truth.get('rmse'))} K" if truth else ""))
        return {self.OUTPUT: out, self.REPORT: os.path.join(out, "report.md"),
                self.POINTS: g["points"], self.MULTI: g["multi"], self.SAV: g["sav"],
                self.EMD: g["emd"], self.RMSE: truth.get("rmse"), self.BIAS: truth.get("bias")}


def _text(v: Any) -> str:
    return "—" if v is None else f"{v:.3f}"
