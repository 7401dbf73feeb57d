"""Flight-plan study: flight configurations on simulated districts, compared with the truth."""

from __future__ import annotations

import os
from typing import Any

from qgis.core import (
    QgsProcessingContext,
    QgsProcessingFeedback,
    QgsProcessingOutputFile,
    QgsProcessingOutputNumber,
    QgsProcessingOutputString,
    QgsProcessingParameterBoolean,
    QgsProcessingParameterEnum,
    QgsProcessingParameterFolderDestination,
    QgsProcessingParameterNumber,
    QgsProcessingParameterString,
)

from . import compat, guard
from .alg_demo_survey import PRESETS
from .base import ThermogisAlgorithm


class Algorithm(ThermogisAlgorithm):
    """thermogis.study.run_study."""

    NAME = "study"
    DISPLAY_NAME = "Flight-plan study (simulated)"
    GROUP_ID = "evaluation"
    HELP = (
        "Simulates a survey per flight configuration, fuses it, and compares the "
        "configurations: SAV and EMD over a sweep of distance thresholds, errors against the "
        "true temperatures, coverage and flight time, and a recommendation per district. "
        "Writes report.md, report.json, the figures and (kept) the surveys.<br><br>"
        "<b>Experiments</b>: empty = the five of Hou (2021) (campus 45°/30° grid and Y at "
        "35/60 m, city 45° grid 60 m); else one per line (or separated by ';'), "
        "STYLE:ANGLE:PATTERN:ALTITUDE[:FRONT:SIDE], e.g. campus:45:grid:60:0.8:0.7.<br>"
        "<b>Thresholds</b>: metres, comma-separated; 'none' = no threshold.<br>"
        "<b>Quick</b>: smaller surveys (minutes instead of tens of minutes).<br>"
        "<b>Sensor drift</b>: simulate the thermal camera's drift over the flight.<br>"
        "<b>Error model</b>: default, ideal (no errors) or realistic (every error source of a "
        "real survey at published figures).<br>"
        "<b>Offset draws</b>: all buildings' SAV and RMSE also as the mean over this many draws "
        "of the camera's per-frame offsets, with Hou (2021)'s orderings on them (one survey "
        "has too few frames for one draw to rank experiments); 0 = 64 with the realistic "
        "error model or the error budget, else 1 (the single run only).<br>"
        "<b>Error budget</b>: instead of the study, each error source of the realistic preset "
        "alone, none and all, per experiment (budget.csv, report.md), the rows with offsets "
        "also over the offset draws; the error model and sensor drift settings do not apply."
    )

    EXPERIMENTS = "EXPERIMENTS"
    THRESHOLDS = "THRESHOLDS"
    QUICK = "QUICK"
    SEED = "SEED"
    DRIFT = "DRIFT"
    PRESET = "PRESET"
    OFFSET_DRAWS = "OFFSET_DRAWS"
    BUDGET = "BUDGET"
    OUTPUT = "OUTPUT"
    REPORT = "REPORT"
    COUNT = "COUNT"
    RECOMMENDATION = "RECOMMENDATION"

    def initAlgorithm(self, config: dict[str, Any] | None = None) -> None:  # noqa: N802
        """Declare the parameters and outputs."""
        self.addParameter(QgsProcessingParameterString(
            self.EXPERIMENTS, "Experiments", multiLine=True,
            optional=True))
        self.addParameter(QgsProcessingParameterString(
            self.THRESHOLDS, "Distance thresholds (m)", defaultValue="0.1,0.2,0.3,0.4,0.5,none"))
        self.addParameter(QgsProcessingParameterBoolean(
            self.QUICK, "Quick (smaller surveys)", defaultValue=True))
        self.addParameter(QgsProcessingParameterNumber(
            self.SEED, "Random seed", type=compat.NUMBER_INTEGER, defaultValue=0, minValue=0))
        self.addParameter(QgsProcessingParameterBoolean(
            self.DRIFT, "Simulate sensor drift", defaultValue=True))
        self.addParameter(QgsProcessingParameterEnum(
            self.PRESET, "Error model", options=list(PRESETS), defaultValue=0))
        self.addParameter(QgsProcessingParameterNumber(
            self.OFFSET_DRAWS, "Offset draws (0 = default)",
            type=compat.NUMBER_INTEGER, defaultValue=0, minValue=0))
        self.addParameter(QgsProcessingParameterBoolean(
            self.BUDGET, "Error budget instead of the study", defaultValue=False))
        self.addParameter(QgsProcessingParameterFolderDestination(self.OUTPUT, "Study folder"))
        self.addOutput(QgsProcessingOutputFile(self.REPORT, "report.md"))
        self.addOutput(QgsProcessingOutputNumber(self.COUNT, "Experiments run"))
        self.addOutput(QgsProcessingOutputString(self.RECOMMENDATION, "Recommendation"))

    def _parse(self, parameters: dict[str, Any], context: QgsProcessingContext
               ) -> tuple[tuple[Any, ...], tuple[float | None, ...]]:
        study = guard.thermogis("study")
        experiments = guard.thermogis("study.experiments")
        text = self.parameterAsString(parameters, self.EXPERIMENTS, context) or ""
        lines = [p.strip() for p in text.replace(";", "\n").splitlines() if p.strip()]
        exps = tuple(study.parse_experiment(p) for p in lines) or study.SEED_EXPERIMENTS
        return exps, experiments.parse_thresholds(
            self.parameterAsString(parameters, self.THRESHOLDS, context))

    def check_values(self, parameters: dict[str, Any], context: QgsProcessingContext) -> str | None:
        """Experiments and thresholds must parse."""
        errors = guard.thermogis("errors")
        try:
            self._parse(parameters, context)
        except errors.ThermogisError as e:
            return f"Study: {e.one_line()}"
        return None

    def run_step(self, parameters: dict[str, Any], context: QgsProcessingContext,
                 feedback: QgsProcessingFeedback) -> dict[str, Any]:
        """Call run_study."""
        exps, thresholds = self._parse(parameters, context)
        out = self.parameterAsString(parameters, self.OUTPUT, context)
        draws_of = guard.thermogis("study.draws").default_offset_draws
        if self.parameterAsBool(parameters, self.BUDGET, context):
            doc = guard.thermogis("study.budget").run_budget(
                out, exps, seed=self.parameterAsInt(parameters, self.SEED, context),
                quick=self.parameterAsBool(parameters, self.QUICK, context),
                thresholds=thresholds, progress=self.progress(feedback),
                offset_draws=self.parameterAsInt(parameters, self.OFFSET_DRAWS, context)
                or draws_of("realistic"))
            return {self.OUTPUT: out, self.REPORT: os.path.join(out, "report.md"),
                    self.COUNT: len(doc["experiments"]), self.RECOMMENDATION: ""}
        preset = PRESETS[self.parameterAsEnum(parameters, self.PRESET, context)]
        draws = self.parameterAsInt(parameters, self.OFFSET_DRAWS, context) or draws_of(preset)
        doc = guard.thermogis("study").run_study(
            out, exps, seed=self.parameterAsInt(parameters, self.SEED, context),
            quick=self.parameterAsBool(parameters, self.QUICK, context),
            thresholds=thresholds,
            drift=self.parameterAsBool(parameters, self.DRIFT, context),
            preset=preset, offset_draws=draws, progress=self.progress(feedback))
        lines = [f"{style}: lowest error {d['lowest_error']}; lowest error per flight minute "
                 f"{d['lowest_error_per_minute']}"
                 for style, d in doc["recommendation"]["districts"].items()]
        for line in lines:
            feedback.pushInfo(line)
        return {self.OUTPUT: out, self.REPORT: os.path.join(out, "report.md"),
                self.COUNT: len(doc["experiments"]), self.RECOMMENDATION: "; ".join(lines)}
