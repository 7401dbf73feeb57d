"""Convert thermal images: radiometric JPEGs/TIFFs to float32 °C TIFFs with JSON sidecars."""

from __future__ import annotations

import os
from typing import Any

from qgis.core import (
    QgsProcessing,
    QgsProcessingContext,
    QgsProcessingFeedback,
    QgsProcessingOutputNumber,
    QgsProcessingParameterEnum,
    QgsProcessingParameterFile,
    QgsProcessingParameterFolderDestination,
    QgsProcessingParameterMultipleLayers,
    QgsProcessingParameterNumber,
)

from . import compat, guard
from .base import ThermogisAlgorithm

MODELS = ("flir", "thermimage")


class Algorithm(ThermogisAlgorithm):
    """thermogis.thermal.convert.convert."""

    NAME = "convertthermal"
    DISPLAY_NAME = "Convert thermal images to °C"
    GROUP_ID = "thermal"
    HELP = (
        "Reads radiometric thermal images (FLIR R-JPEG and SEQ sequences, DJI R-JPEG where a "
        "decoder is installed, 16-bit TIFFs; not FLIR CSQ) and writes for each image, and each "
        "frame of a sequence (&lt;name&gt;_f0000.tiff …), a float32 TIFF of object "
        "temperatures in °C (NaN = no data) and a JSON sidecar with the metadata and the "
        "radiometric parameters used.<br><br>"
        "<b>Thermal images</b>: the files to convert.<br>"
        "<b>Emissivity, distance, reflected (apparent) / air temperature, humidity</b>: "
        "override the values stored in the images (leave empty to keep them).<br>"
        "<b>Parameter table</b>: optional CSV/JSON of survey defaults and per-image values.<br>"
        "<b>Atmosphere model</b>: flir (FLIR Tools) or thermimage (the R package's equations)."
        "<br><b>TIFF scale / offset</b>: for 16-bit TIFFs of cameras thermogis does not know, "
        "°C = scale × count + offset (offset −273.15 by default: counts in kelvin)."
    )

    INPUTS = "INPUTS"
    EMISSIVITY = "EMISSIVITY"
    DISTANCE = "DISTANCE"
    REFLECTED = "REFLECTED_TEMPERATURE"
    AIR = "AIR_TEMPERATURE"
    HUMIDITY = "HUMIDITY"
    PARAMS = "PARAMS"
    MODEL = "MODEL"
    TIFF_SCALE = "TIFF_SCALE"
    TIFF_OFFSET = "TIFF_OFFSET"
    OUTPUT = "OUTPUT"
    COUNT = "COUNT"

    def initAlgorithm(self, config: dict[str, Any] | None = None) -> None:  # noqa: N802
        """Declare the parameters and outputs."""
        self.addParameter(QgsProcessingParameterMultipleLayers(
            self.INPUTS, "Thermal images", layerType=QgsProcessing.TypeFile))
        for name, label, lo, hi in [
            (self.EMISSIVITY, "Emissivity (0–1)", 0.0, 1.0),
            (self.DISTANCE, "Object distance (m)", 0.0, None),
            (self.REFLECTED, "Reflected temperature (°C)", -273.15, None),
            (self.AIR, "Air temperature (°C)", -273.15, None),
            (self.HUMIDITY, "Relative humidity (%)", 0.0, 100.0),
        ]:
            param = QgsProcessingParameterNumber(name, label, type=compat.NUMBER_DOUBLE,
                                                 optional=True, minValue=lo)
            if hi is not None:
                param.setMaximum(hi)
            self.addParameter(param)
        self.addParameter(QgsProcessingParameterFile(
            self.PARAMS, "Parameter table (CSV/JSON)", behavior=compat.FILE_FILE,
            fileFilter="Tables (*.csv *.json)", optional=True))
        self.addParameter(QgsProcessingParameterEnum(
            self.MODEL, "Atmosphere model", options=list(MODELS), defaultValue=0))
        self.addParameter(QgsProcessingParameterNumber(
            self.TIFF_SCALE, "16-bit TIFF scale (°C/count)", type=compat.NUMBER_DOUBLE,
            optional=True))
        self.addParameter(QgsProcessingParameterNumber(
            self.TIFF_OFFSET, "16-bit TIFF offset (°C)",
            type=compat.NUMBER_DOUBLE, optional=True))
        self.addParameter(QgsProcessingParameterFolderDestination(self.OUTPUT, "Output folder"))
        self.addOutput(QgsProcessingOutputNumber(self.COUNT, "Images converted"))

    def check_values(self, parameters: dict[str, Any], context: QgsProcessingContext) -> str | None:
        """Every input must exist."""
        files = self.parameterAsFileList(parameters, self.INPUTS, context)
        if not files:
            return "Convert thermal images: choose at least one thermal image"
        missing = [f for f in files if not os.path.isfile(f)]
        if missing:
            return f"Convert thermal images: '{missing[0]}' does not exist — choose existing files"
        return None

    def run_step(self, parameters: dict[str, Any], context: QgsProcessingContext,
                 feedback: QgsProcessingFeedback) -> dict[str, Any]:
        """Call thermal.convert.convert."""
        convert = guard.thermogis("thermal.convert")
        out = self.parameterAsString(parameters, self.OUTPUT, context)
        params = self.parameterAsFile(parameters, self.PARAMS, context) or None
        written = convert.convert(
            self.parameterAsFileList(parameters, self.INPUTS, context), out,
            emissivity=self.optional_double(parameters, self.EMISSIVITY, context),
            distance=self.optional_double(parameters, self.DISTANCE, context),
            reflected_temperature=self.optional_double(parameters, self.REFLECTED, context),
            air_temperature=self.optional_double(parameters, self.AIR, context),
            humidity=self.optional_double(parameters, self.HUMIDITY, context),
            params=params,
            model=MODELS[self.parameterAsEnum(parameters, self.MODEL, context)],
            tiff_scale=self.optional_double(parameters, self.TIFF_SCALE, context),
            tiff_offset=self.optional_double(parameters, self.TIFF_OFFSET, context),
            progress=self.progress(feedback))
        feedback.pushInfo(f"wrote {len(written)} image(s) to {out}")
        return {self.OUTPUT: out, self.COUNT: len(written)}
