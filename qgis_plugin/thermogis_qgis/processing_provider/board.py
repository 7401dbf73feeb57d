"""The calibration board parameters shared by the calibration algorithms."""

from __future__ import annotations

from typing import Any

from qgis.core import (
    QgsProcessingAlgorithm,
    QgsProcessingContext,
    QgsProcessingParameterEnum,
    QgsProcessingParameterNumber,
)

from . import compat, guard

PATTERNS = ("chessboard", "circles")
PATTERN, COLS, ROWS, SQUARE = "PATTERN", "COLS", "ROWS", "SQUARE"
HELP = ("<b>Board</b>: chessboard or asymmetric circle grid; <b>columns/rows</b>: inner corners "
        "(or circles) per row and per column; <b>square</b>: square size in metres.")


def add_parameters(alg: QgsProcessingAlgorithm) -> None:
    """Board type, inner corners per row and column, square size."""
    alg.addParameter(QgsProcessingParameterEnum(PATTERN, "Board", options=list(PATTERNS),
                                                defaultValue=0))
    alg.addParameter(QgsProcessingParameterNumber(COLS, "Inner corners per row",
                                                  type=compat.NUMBER_INTEGER, defaultValue=9,
                                                  minValue=2))
    alg.addParameter(QgsProcessingParameterNumber(ROWS, "Inner corners per column",
                                                  type=compat.NUMBER_INTEGER, defaultValue=6,
                                                  minValue=2))
    alg.addParameter(QgsProcessingParameterNumber(SQUARE, "Square size (m)",
                                                  type=compat.NUMBER_DOUBLE, defaultValue=0.04,
                                                  minValue=0.0001))


def board(alg: QgsProcessingAlgorithm, parameters: dict[str, Any],
          context: QgsProcessingContext) -> Any:
    """The thermogis Board of the parameters."""
    return guard.thermogis("calibration.boards").Board(
        PATTERNS[alg.parameterAsEnum(parameters, PATTERN, context)],
        alg.parameterAsInt(parameters, COLS, context),
        alg.parameterAsInt(parameters, ROWS, context),
        alg.parameterAsDouble(parameters, SQUARE, context))
