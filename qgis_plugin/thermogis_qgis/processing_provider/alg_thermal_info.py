"""Thermal image info: format, size, frames, camera, stored parameters, time and position."""

from __future__ import annotations

import json
import os
from typing import Any

from qgis.core import (
    QgsProcessing,
    QgsProcessingContext,
    QgsProcessingFeedback,
    QgsProcessingOutputNumber,
    QgsProcessingParameterFileDestination,
    QgsProcessingParameterMultipleLayers,
)

from . import guard
from .base import ThermogisAlgorithm

# (label, metadata key) of the per-image line in the log, as ``thermogis thermal info`` shows
FIELDS = (("E", "Emissivity"), ("distance m", "ObjectDistance"),
          ("reflected °C", "ReflectedApparentTemperature"), ("air °C", "AtmosphericTemperature"),
          ("RH %", "RelativeHumidity"))


class Algorithm(ThermogisAlgorithm):
    """thermogis.thermal.read_info (the ``thermogis thermal info`` step)."""

    NAME = "thermalinfo"
    DISPLAY_NAME = "Thermal image info"
    GROUP_ID = "thermal"
    HELP = (
        "Describes radiometric thermal images without converting them: format, size, number of "
        "frames, camera, the radiometric parameters stored in the file (emissivity, distance, "
        "reflected and air temperature, humidity), time and position.<br><br>"
        "<b>Thermal images</b>: FLIR / DJI R-JPEGs, SEQ sequences, 16-bit or float TIFFs.<br>"
        "<b>Metadata (JSON)</b>: optional; every metadata field of every image, as "
        "<tt>thermogis thermal info --json</tt> prints it."
    )

    INPUTS = "INPUTS"
    OUTPUT = "OUTPUT"
    COUNT = "COUNT"
    FRAMES = "FRAMES"

    def initAlgorithm(self, config: dict[str, Any] | None = None) -> None:  # noqa: N802
        """Declare the parameters and outputs."""
        self.addParameter(QgsProcessingParameterMultipleLayers(
            self.INPUTS, "Thermal images", layerType=QgsProcessing.TypeFile))
        self.addParameter(QgsProcessingParameterFileDestination(
            self.OUTPUT, "Metadata (JSON)", fileFilter="JSON (*.json)", optional=True,
            createByDefault=False))
        self.addOutput(QgsProcessingOutputNumber(self.COUNT, "Images described"))
        self.addOutput(QgsProcessingOutputNumber(self.FRAMES, "Frames in all"))

    def check_values(self, parameters: dict[str, Any], context: QgsProcessingContext) -> str | None:
        """Every input must exist; the JSON must not be one of them."""
        files = self.parameterAsFileList(parameters, self.INPUTS, context)
        if not files:
            return "Thermal image info: choose at least one thermal image"
        missing = [f for f in files if not os.path.isfile(f)]
        if missing:
            return f"Thermal image info: '{missing[0]}' does not exist — choose existing files"
        out = self.parameterAsFileOutput(parameters, self.OUTPUT, context)
        if out and not out.lower().endswith(".json"):
            return f"Thermal image info: the metadata file '{out}' must end in .json"
        return None

    def run_step(self, parameters: dict[str, Any], context: QgsProcessingContext,
                 feedback: QgsProcessingFeedback) -> dict[str, Any]:
        """read_info for each file; one log line each; the JSON when asked for."""
        thermal = guard.thermogis("thermal")
        jsonable = guard.thermogis("thermal.convert").jsonable
        atomic = guard.thermogis("atomic")
        files = self.parameterAsFileList(parameters, self.INPUTS, context)
        out = self.parameterAsFileOutput(parameters, self.OUTPUT, context) or None
        if out:
            atomic.check_file(out, files, suffixes=(".json",))  # before the work: fail fast
        infos: dict[str, Any] = {}
        frames = 0
        for i, f in enumerate(files):
            m = thermal.read_info(f)
            infos[f] = jsonable(m)
            frames += int(m.get("frames") or 1)
            feedback.pushInfo(_line(f, m))
            feedback.setProgress(100.0 * (i + 1) / len(files))
            if feedback.isCanceled():
                raise guard.thermogis("errors").Cancelled()
        if out:
            with atomic.atomic_path(out) as tmp, open(tmp, "w", encoding="utf-8") as fh:
                json.dump(infos, fh, indent=1, ensure_ascii=False)
        return {self.OUTPUT: out, self.COUNT: len(files), self.FRAMES: frames}


def _line(path: str, m: dict[str, Any]) -> str:
    """One image's summary: name, format, size, frames, camera, parameters, time, position."""
    s = m.get("summary", {})
    parts = [os.path.basename(path), str(m.get("format")),
             f"{m.get('width')}×{m.get('height')}", f"{m.get('frames')} frame(s)",
             str(s.get("model") or m.get("CameraModel") or "unknown camera")]
    parts += [f"{label} {m[key]:g}" for label, key in FIELDS
              if isinstance(m.get(key), (int, float))]
    if s.get("time"):
        parts.append(str(s["time"]))
    if s.get("latitude") is not None and s.get("longitude") is not None:
        parts.append(f"{s['latitude']:.6f}, {s['longitude']:.6f}")
    return " · ".join(parts)
