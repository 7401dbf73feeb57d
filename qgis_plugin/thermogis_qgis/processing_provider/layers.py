"""Adding result layers to the project (main thread, from ``postProcessAlgorithm``).

QGIS 3.22 cannot auto-load point clouds from Processing ("Invalid data provider pointcloud"), and
builds without PDAL (Debian's) open only EPT: so point-cloud results are added here, as EPT or,
where the build has the PDAL provider, as LAS/LAZ directly, styled by temperature.
"""

from __future__ import annotations

import json
import math
import os
from typing import Any

from qgis.core import (
    QgsColorRampShader,
    QgsGradientColorRamp,
    QgsGradientStop,
    QgsPointCloudAttributeByRampRenderer,
    QgsPointCloudLayer,
    QgsProcessingContext,
    QgsProcessingFeedback,
    QgsProviderRegistry,
)
from qgis.PyQt.QtGui import QColor

THERMAL_ATTRIBUTE = "thermal_mean"
NO_DATA = -9999.0  # DESIGN.md: thermal extra bytes of unobserved points
NO_DATA_COLOUR = "#9e9e9e"
# A cold-to-warm ramp (dark blue, blue, cyan, yellow, orange, dark red), readable for the usual
# "blue = cold, red = warm" reading of building thermography.
_RAMP = ["#1a237e", "#1e88e5", "#4dd0e1", "#fff176", "#fb8c00", "#b71c1c"]


def has_pdal() -> bool:
    """Whether this QGIS build has the PDAL point-cloud provider (opens LAS/LAZ)."""
    return "pdal" in QgsProviderRegistry.instance().providerList()


def thermal_ramp() -> QgsGradientColorRamp:
    """The temperature colour ramp."""
    colours = [QColor(c) for c in _RAMP]
    stops = [QgsGradientStop(i / (len(colours) - 1), c) for i, c in enumerate(colours)][1:-1]
    return QgsGradientColorRamp(colours[0], colours[-1], False, stops)


def ept_range(ept_json: str, attribute: str) -> tuple[float, float] | None:
    """The (min, max) that thermogis stored for ``attribute`` in ``ept.json`` (no-data left out)."""
    try:
        with open(ept_json, encoding="utf-8") as f:
            schema = json.load(f)["schema"]
    except (OSError, ValueError, KeyError):
        return None
    for entry in schema:
        # The EPT specification keeps the statistics on the dimension itself; thermogis 0.1
        # nested them under "stats".
        stats = entry if "minimum" in entry else (entry.get("stats") or {})
        if entry.get("name") == attribute and "minimum" in stats:
            return float(stats["minimum"]), float(stats["maximum"])
    return None


def display_range(values: Any, low: float = 2.0, high: float = 98.0) -> tuple[float, float] | None:
    """The 2nd–98th percentile of ``values``: a colour range hot spots do not flatten."""
    import numpy as np

    v = np.asarray(values, dtype=np.float64)
    v = v[np.isfinite(v) & (v != NO_DATA)]
    if not v.size:
        return None
    lo, hi = np.percentile(v, [low, high])
    return float(lo), float(hi)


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
    # Unobserved points carry the no-data value −9999: grey. (3.22 draws points the shader
    # rejects in an undefined colour, so clipping is no way to hide them.) Real values below
    # `minimum` lie ~10^4 units from the grey band and so take the coldest colour.
    grey = QColor(NO_DATA_COLOUR)
    if minimum > NO_DATA + 1.0:
        shader.setColorRampItemList(
            [QgsColorRampShader.ColorRampItem(NO_DATA, grey, "not observed"),
             QgsColorRampShader.ColorRampItem(NO_DATA + 1.0, grey, "")]
            + shader.colorRampItemList())
    renderer.setColorRampShader(shader)
    renderer.setPointSize(2)
    return renderer


def point_cloud_layer(path: str, name: str,
                      value_range: tuple[float, float] | None = None) -> QgsPointCloudLayer | None:
    """Open ``path`` (``ept.json``, or LAS/LAZ with PDAL), styled by temperature if it has one."""
    provider = "ept" if os.path.basename(path) == "ept.json" else "pdal"
    layer = QgsPointCloudLayer(path, name, provider)
    if not layer.isValid():
        return None
    names = [a.name() for a in layer.attributes().attributes()]
    if THERMAL_ATTRIBUTE in names:
        if value_range is None and provider == "ept":
            value_range = ept_range(path, THERMAL_ATTRIBUTE)
        lo, hi = value_range if value_range is not None else (-10.0, 30.0)
        layer.setRenderer(thermal_renderer(lo, hi))
    return layer


def add_point_cloud(context: QgsProcessingContext, feedback: QgsProcessingFeedback | None,
                    path: str, name: str,
                    value_range: tuple[float, float] | None = None) -> QgsPointCloudLayer | None:
    """Add a point cloud to the context's project; report (not raise) when it cannot be opened."""
    project = context.project()
    if project is None or not path:
        return None
    layer = point_cloud_layer(path, name, value_range)
    if layer is None:
        if feedback is not None:
            feedback.reportError(f"QGIS could not open {path} as a point cloud", False)
        return None
    project.addMapLayer(layer)
    return layer


def drop_from_auto_load(context: QgsProcessingContext, paths: list[Any]) -> None:
    """Remove outputs from the load-on-completion list (3.22 cannot load point clouds there)."""
    wanted = {os.path.normpath(str(p)) for p in paths if p}
    layers = context.layersToLoadOnCompletion()
    kept = {k: v for k, v in layers.items() if os.path.normpath(str(k)) not in wanted}
    if len(kept) != len(layers):
        context.setLayersToLoadOnCompletion(kept)


# ------------------------------------------------------------------ camera positions (GeoPackage)

CAMERA_LAYER = "cameras"


def write_camera_positions(path: str, cameras: Any, values: dict[str, dict[str, Any]],
                           context: QgsProcessingContext, style_field: str | None = None
                           ) -> int:
    """Write a cameras.json's camera centres as a PointZ GeoPackage layer ``cameras``.

    Fields follow REFERENCE.md §4.9 (``image_index``, ``filename``, ``sensor``, ``datetime_utc``)
    plus, per image id, the ``values`` the API computed (georef residuals, check statistics).
    With ``style_field`` a graduated style on it is stored in the file as the default style.
    Returns the number of points written. The file goes through thermogis' guarded writer: an
    existing GeoPackage is the one file this output updates in place (its other layers are kept,
    only ``cameras`` is replaced); it is written to a copy that is renamed over it at the end,
    and restored when the step fails.
    """
    import shutil

    from . import guard

    atomic = guard.thermogis("atomic")
    existed = os.path.exists(path)
    atomic.check_file(path, suffixes=(".gpkg",), update=existed)
    with atomic.atomic_path(path) as tmp:
        if existed:
            shutil.copyfile(path, tmp)
        else:
            os.remove(tmp)  # GDAL creates the GeoPackage itself
        return _write_positions(str(tmp), existed, cameras, values, context, style_field)


def _write_positions(path: str, existed: bool, cameras: Any, values: dict[str, dict[str, Any]],
                     context: QgsProcessingContext, style_field: str | None) -> int:
    from qgis.core import (
        QgsCoordinateReferenceSystem,
        QgsFeature,
        QgsField,
        QgsFields,
        QgsGeometry,
        QgsPoint,
        QgsVectorFileWriter,
        QgsVectorLayer,
        QgsWkbTypes,
    )
    from qgis.PyQt.QtCore import QVariant

    keys: list[str] = []
    for row in values.values():
        keys += [k for k in row if k not in keys]
    fields = QgsFields()
    for name, kind in [("image_index", QVariant.Int), ("filename", QVariant.String),
                       ("sensor", QVariant.String), ("datetime_utc", QVariant.String)]:
        fields.append(QgsField(name, kind))
    for k in keys:
        sample = next(r[k] for r in values.values() if k in r)
        kind = QVariant.Bool if isinstance(sample, bool) else QVariant.Int \
            if isinstance(sample, int) else QVariant.Double if isinstance(sample, float) \
            else QVariant.String
        fields.append(QgsField(k, kind))
    crs = QgsCoordinateReferenceSystem(cameras.crs) if cameras.crs else \
        QgsCoordinateReferenceSystem()
    options = QgsVectorFileWriter.SaveVectorOptions()
    options.driverName = "GPKG"
    options.layerName = CAMERA_LAYER
    if existed:  # keep the file's other layers; replace only ours
        options.actionOnExistingFile = QgsVectorFileWriter.CreateOrOverwriteLayer
    writer = QgsVectorFileWriter.create(path, fields, QgsWkbTypes.PointZ, crs,
                                        context.transformContext(), options)
    if writer.hasError() != QgsVectorFileWriter.NoError:
        raise OSError(f"cannot write {path}: {writer.errorMessage()}")
    offset = [float(v) for v in cameras.offset]
    n = 0
    for i, im in enumerate(cameras.images):
        c = [float(v) + o for v, o in zip(im.center, offset, strict=True)]
        f = QgsFeature(fields)
        f.setGeometry(QgsGeometry(QgsPoint(c[0], c[1], c[2])))
        row = values.get(im.id, {})
        f.setAttributes([i, im.path, im.sensor, im.time or None]
                        + [_plain(row.get(k)) for k in keys])
        writer.addFeature(f)
        n += 1
    del writer  # closes the file
    if style_field and style_field in keys:
        layer = QgsVectorLayer(f"{path}|layername={CAMERA_LAYER}", CAMERA_LAYER, "ogr")
        layer.setRenderer(graduated_renderer(layer, style_field))
        layer.saveStyleToDatabase(CAMERA_LAYER, f"cameras coloured by {style_field}", True, "")
    return n


def _plain(v: Any) -> Any:
    """A value a QGIS attribute takes (NaN → NULL, numpy scalars → Python)."""
    if v is None:
        return None
    if hasattr(v, "item"):
        v = v.item()
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def graduated_renderer(layer: Any, field: str, classes: int = 5) -> Any:
    """Points coloured by ``field`` in quantile classes of the cold-to-warm ramp."""
    from qgis.core import QgsGraduatedSymbolRenderer, QgsMarkerSymbol

    symbol = QgsMarkerSymbol.createSimple({"name": "circle", "size": "2.6",
                                           "outline_color": "#263238"})
    renderer = QgsGraduatedSymbolRenderer(field)
    renderer.setSourceSymbol(symbol)
    renderer.setSourceColorRamp(thermal_ramp())
    renderer.updateClasses(layer, QgsGraduatedSymbolRenderer.Quantile, classes)
    return renderer


def add_vector(context: QgsProcessingContext, feedback: QgsProcessingFeedback | None,
               path: str, name: str, layer_name: str = CAMERA_LAYER) -> Any:
    """Add a GeoPackage layer (its stored default style applies) to the context's project."""
    from qgis.core import QgsVectorLayer

    project = context.project()
    if project is None or not path:
        return None
    layer = QgsVectorLayer(f"{path}|layername={layer_name}", name, "ogr")
    if not layer.isValid():
        if feedback is not None:
            feedback.reportError(f"QGIS could not open {path}", False)
        return None
    project.addMapLayer(layer)
    return layer
