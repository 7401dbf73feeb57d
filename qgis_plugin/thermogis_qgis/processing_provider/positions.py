"""The optional "camera positions" GeoPackage output shared by the pose algorithms."""

from __future__ import annotations

from typing import Any

from qgis.core import (
    QgsProcessingAlgorithm,
    QgsProcessingContext,
    QgsProcessingFeedback,
    QgsProcessingParameterFileDestination,
)

from . import layers

POSITIONS = "POSITIONS"
HELP = ("<b>Camera positions</b>: optional GeoPackage with one PointZ per image (layer "
        "'cameras', in the cameras' CRS) and the step's figures per image, styled by them; it "
        "is added to the project.")


def add_parameter(alg: QgsProcessingAlgorithm) -> None:
    """The optional GeoPackage destination."""
    alg.addParameter(QgsProcessingParameterFileDestination(
        POSITIONS, "Camera positions (GeoPackage)", fileFilter="GeoPackage (*.gpkg)",
        optional=True, createByDefault=False))


def write(alg: QgsProcessingAlgorithm, parameters: dict[str, Any], context: QgsProcessingContext,
          feedback: QgsProcessingFeedback, cameras: Any, values: dict[str, dict[str, Any]],
          style_field: str | None) -> str | None:
    """Write the layer when a destination was given; the path (for postProcessAlgorithm)."""
    path = alg.parameterAsFileOutput(parameters, POSITIONS, context)
    if not path:
        return None
    n = layers.write_camera_positions(path, cameras, values, context, style_field)
    feedback.pushInfo(f"{path}: {n} camera positions"
                      + ("" if cameras.crs else " (no CRS: the cameras are not georeferenced)"))
    return path


def add(context: QgsProcessingContext, feedback: QgsProcessingFeedback, path: str | None,
        name: str) -> None:
    """Add the written layer to the project (from postProcessAlgorithm)."""
    if path:
        layers.add_vector(context, feedback, path, name)
