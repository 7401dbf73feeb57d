"""One styling for every layer the plugin adds (point clouds and camera positions).

* Temperatures (``thermal_mean``): the cold-to-warm ramp over the 2nd–98th percentile of the
  observed values, whatever algorithm adds the layer (Fuse, Export EPT, Demo survey), so the same
  data always looks the same; unobserved points (−9999) grey; legend labels in °C, 1 decimal.
* RGB clouds: an 8-bit (0–255) or 16-bit (0–65535) stretch, chosen from the EPT statistics of
  ``Red``/``Green``/``Blue`` (or the LAS values), as LAS 1.4 stores colour in 16 bits while many
  producers write 8-bit values.
* Classified clouds (the Classify algorithm's output): one colour per class of
  ``Classification``, labelled with thermogis's class names (DESIGN.md "Classes").
* Camera positions: graduated classes of the cold-to-warm ramp, labelled with the field's unit.
"""

from __future__ import annotations

import json
import math
import os
from typing import Any

from qgis.core import (
    Qgis,
    QgsBasicNumericFormat,
    QgsColorRampLegendNodeSettings,
    QgsColorRampShader,
    QgsContrastEnhancement,
    QgsGradientColorRamp,
    QgsGradientStop,
    QgsPointCloudAttributeByRampRenderer,
    QgsPointCloudCategory,
    QgsPointCloudClassifiedRenderer,
    QgsPointCloudLayer,
    QgsPointCloudRgbRenderer,
)
from qgis.PyQt.QtGui import QColor

THERMAL_ATTRIBUTE = "thermal_mean"
NO_DATA = -9999.0  # DESIGN.md: thermal extra bytes of unobserved points
NO_DATA_COLOUR = "#9e9e9e"
PERCENTILES = (2.0, 98.0)
UNIT = "°C"
DECIMALS = 1
# A cold-to-warm ramp (dark blue, blue, cyan, yellow, orange, dark red), readable for the usual
# "blue = cold, red = warm" reading of building thermography.
_RAMP = ["#1a237e", "#1e88e5", "#4dd0e1", "#fff176", "#fb8c00", "#b71c1c"]
RGB = ("Red", "Green", "Blue")
CLASS_ATTRIBUTE = "Classification"
# Colours of the class codes thermogis writes (thermogis.classes): earth, greens, the envelope
# in reds and oranges, non-envelope heat sources in purples and blues.
CLASS_COLOURS = {
    1: "#bdbdbd", 2: "#a1887f", 3: "#aed581", 4: "#7cb342", 5: "#33691e", 6: "#e53935",
    7: "#212121", 9: "#4fc3f7", 18: "#424242", 64: "#c62828", 65: "#ffb74d", 66: "#8e24aa",
    67: "#29b6f6", 68: "#5e35b1", 69: "#1e88e5", 70: "#795548",
}
# Units of the camera-position fields (REFERENCE.md §4.9 and the pose steps' figures).
_FIELD_UNITS = {"distance": "m", "dx": "m", "dy": "m", "dz": "m", "in_frame": "share"}


def thermal_ramp() -> QgsGradientColorRamp:
    """The temperature colour ramp."""
    colours = [QColor(c) for c in _RAMP]
    stops = [QgsGradientStop(i / (len(colours) - 1), c) for i, c in enumerate(colours)][1:-1]
    return QgsGradientColorRamp(colours[0], colours[-1], False, stops)


def temperature_label(value: float) -> str:
    """A legend label: ``"12.3 °C"``."""
    return f"{value:.{DECIMALS}f} {UNIT}"


# ------------------------------------------------------------------------------ value ranges

def display_range(values: Any, low: float = PERCENTILES[0],
                  high: float = PERCENTILES[1]) -> tuple[float, float] | None:
    """The 2nd–98th percentile of the valid ``values``: a range hot spots do not flatten."""
    import numpy as np

    v = np.asarray(values, dtype=np.float64)
    v = v[np.isfinite(v) & (v != NO_DATA)]
    if not v.size:
        return None
    lo, hi = np.percentile(v, [low, high])
    return float(lo), float(hi)


def ept_stats(ept_json: str) -> dict[str, dict[str, float]]:
    """Per dimension, the statistics of an ``ept.json``, read by ``thermogis.ept.dimension_stats``
    (on the dimension object, as the EPT specification has them; the 0.1 nesting as fallback)."""
    from . import guard

    try:
        with open(ept_json, encoding="utf-8") as f:
            schema = json.load(f)["schema"]
    except (OSError, ValueError, KeyError):
        return {}
    dimension_stats = guard.thermogis("ept").dimension_stats
    return {e["name"]: dimension_stats(e) for e in schema if "name" in e}


def cloud_values(path: str, attribute: str) -> Any:
    """All values of ``attribute`` in an EPT (``ept.json``) or LAS/LAZ file, read one column at
    a time (a large cloud costs one column of memory); None if absent or unreadable."""
    from . import guard

    errors = guard.thermogis("errors")
    try:
        if os.path.basename(path) == "ept.json":
            return guard.thermogis("ept").dimension_values(path, attribute)
        import laspy
        import numpy as np

        with laspy.open(path) as reader:
            if attribute not in reader.header.point_format.dimension_names:
                return None
            parts = [np.asarray(p[attribute]) for p in reader.chunk_iterator(1_000_000)]
        return np.concatenate(parts) if parts else np.zeros(0)
    except (OSError, ValueError, errors.ThermogisError):
        return None


def thermal_range(path: str, attribute: str = THERMAL_ATTRIBUTE) -> tuple[float, float] | None:
    """The colour range of ``attribute`` in a cloud file: :func:`display_range` of its values,
    or (unreadable tiles) the EPT statistics' minimum and maximum."""
    values = cloud_values(path, attribute)
    if values is not None:
        return display_range(values)
    stats = ept_stats(path).get(attribute, {}) if path.endswith("ept.json") else {}
    if "minimum" in stats and "maximum" in stats:
        return float(stats["minimum"]), float(stats["maximum"])
    return None


def rgb_maximum(path: str) -> float | None:
    """The largest colour value of a cloud: EPT statistics, else the LAS values."""
    if os.path.basename(path) == "ept.json":
        stats = ept_stats(path)
        tops = [stats.get(c, {}).get("maximum") for c in RGB]
        if all(t is not None for t in tops):
            return float(max(tops))
    tops = []
    for c in RGB:
        v = cloud_values(path, c)
        if v is None:
            return None
        tops.append(float(v.max()) if len(v) else 0.0)
    return max(tops)


# ------------------------------------------------------------------------------ renderers

def _legend_settings() -> QgsColorRampLegendNodeSettings:
    """The continuous ramp legend: labels in °C with one decimal."""
    number = QgsBasicNumericFormat()
    number.setNumberDecimalPlaces(DECIMALS)
    number.setShowTrailingZeros(True)
    settings = QgsColorRampLegendNodeSettings()
    settings.setNumericFormat(number)
    settings.setSuffix(f" {UNIT}")
    return settings


def thermal_renderer(minimum: float, maximum: float,
                     attribute: str = THERMAL_ATTRIBUTE) -> QgsPointCloudAttributeByRampRenderer:
    """A renderer colouring ``attribute`` from ``minimum`` (blue) to ``maximum`` (red)."""
    if not (math.isfinite(minimum) and math.isfinite(maximum)) or maximum <= minimum:
        minimum, maximum = (minimum - 1.0, minimum + 1.0) if math.isfinite(minimum) else (-10, 30)
    renderer = QgsPointCloudAttributeByRampRenderer()
    renderer.setAttribute(attribute)
    renderer.setMinimum(minimum)
    renderer.setMaximum(maximum)
    shader = QgsColorRampShader(minimum, maximum, thermal_ramp(),
                                QgsColorRampShader.Interpolated)
    shader.classifyColorRamp(len(_RAMP), -1)
    items = [QgsColorRampShader.ColorRampItem(i.value, i.color, temperature_label(i.value))
             for i in shader.colorRampItemList()]
    # Unobserved points carry the no-data value −9999: grey. (3.22 draws points the shader
    # rejects in an undefined colour, so clipping is no way to hide them.) Real values below
    # `minimum` lie ~10^4 units from the grey band and so take the coldest colour.
    grey = QColor(NO_DATA_COLOUR)
    if minimum > NO_DATA + 1.0:
        items = [QgsColorRampShader.ColorRampItem(NO_DATA, grey, "not observed"),
                 QgsColorRampShader.ColorRampItem(NO_DATA + 1.0, grey, "not observed")] + items
    shader.setColorRampItemList(items)
    shader.setLegendSettings(_legend_settings())
    renderer.setColorRampShader(shader)
    renderer.setPointSize(2)
    return renderer


def rgb_renderer(maximum: float) -> QgsPointCloudRgbRenderer:
    """True colour: 0–255 when no channel exceeds 255 (8-bit values), else 0–65535 (16-bit)."""
    top = 255.0 if maximum <= 255.0 else 65535.0
    renderer = QgsPointCloudRgbRenderer()
    for channel, setter in zip(RGB, (renderer.setRedContrastEnhancement,
                                     renderer.setGreenContrastEnhancement,
                                     renderer.setBlueContrastEnhancement), strict=True):
        stretch = QgsContrastEnhancement(Qgis.UInt16)
        stretch.setMinimumValue(0.0)
        stretch.setMaximumValue(top)
        stretch.setContrastEnhancementAlgorithm(QgsContrastEnhancement.StretchToMinimumMaximum)
        setter(stretch)
        getattr(renderer, f"set{channel}Attribute")(channel)
    renderer.setPointSize(2)
    return renderer


def class_renderer() -> QgsPointCloudClassifiedRenderer:
    """One colour per class code, labelled with thermogis's class names."""
    from .guard import thermogis

    classes = thermogis("classes")
    categories = [QgsPointCloudCategory(code, QColor(colour), classes.class_name(code))
                  for code, colour in CLASS_COLOURS.items()]
    renderer = QgsPointCloudClassifiedRenderer()  # 3.22 takes no constructor arguments
    renderer.setAttribute(CLASS_ATTRIBUTE)
    renderer.setCategories(categories)
    renderer.setPointSize(2)
    return renderer


def style_point_cloud(layer: QgsPointCloudLayer, path: str,
                      value_range: tuple[float, float] | None = None,
                      by_class: bool = False) -> None:
    """Style a cloud the plugin adds: by class with ``by_class``; else by temperature when it
    has ``thermal_mean`` (over ``value_range``, else :func:`thermal_range` of the file), else in
    true colour when it has RGB; other clouds keep QGIS' default renderer."""
    names = [a.name() for a in layer.attributes().attributes()]
    if by_class and CLASS_ATTRIBUTE in names:
        layer.setRenderer(class_renderer())
    elif THERMAL_ATTRIBUTE in names:
        if value_range is None:
            value_range = thermal_range(path)
        lo, hi = value_range if value_range is not None else (-10.0, 30.0)
        layer.setRenderer(thermal_renderer(lo, hi))
    elif all(c in names for c in RGB):
        top = rgb_maximum(path)
        if top is not None:
            layer.setRenderer(rgb_renderer(top))


def field_label_format(field: str) -> tuple[str, int]:
    """The class label format and precision for a camera-position field."""
    unit = _FIELD_UNITS.get(field, "px" if field.endswith("_px") else "")
    if unit == "share":
        return "%1 – %2", 2
    return (f"%1 – %2 {unit}" if unit else "%1 – %2"), 2 if unit else 0


def camera_symbol(colour: str | None = None) -> Any:
    """The camera-position marker: a circle with a dark outline."""
    from qgis.core import QgsMarkerSymbol

    props = {"name": "circle", "size": "2.6", "outline_color": "#263238"}
    if colour:
        props["color"] = colour
    return QgsMarkerSymbol.createSimple(props)


def graduated_renderer(layer: Any, field: str, classes: int = 5) -> Any:
    """Points coloured by ``field`` in quantile classes of the cold-to-warm ramp, labelled with
    the field's unit."""
    from qgis.core import QgsClassificationQuantile, QgsGraduatedSymbolRenderer

    renderer = QgsGraduatedSymbolRenderer(field)
    renderer.setSourceSymbol(camera_symbol())
    renderer.setSourceColorRamp(thermal_ramp())
    method = QgsClassificationQuantile()
    label, precision = field_label_format(field)
    method.setLabelFormat(label)
    method.setLabelPrecision(precision)
    method.setLabelTrimTrailingZeroes(False)
    renderer.setClassificationMethod(method)
    renderer.updateClasses(layer, classes)
    return renderer
