"""Georeference: move poses (and a cloud) into a projected CRS by a robust similarity."""

from __future__ import annotations

import contextlib
import os
from typing import Any

from qgis.core import (
    QgsProcessingContext,
    QgsProcessingFeedback,
    QgsProcessingOutputNumber,
    QgsProcessingOutputString,
    QgsProcessingParameterCrs,
    QgsProcessingParameterEnum,
    QgsProcessingParameterFile,
    QgsProcessingParameterFileDestination,
    QgsProcessingParameterNumber,
)

from . import compat, guard, positions
from .base import ThermogisAlgorithm

SOURCES = ("GPS of the images (EXIF)", "ground control points (CSV)")


class Algorithm(ThermogisAlgorithm):
    """thermogis.poses.georef.georeference + apply_to_cameras (+ move_cloud)."""

    NAME = "georef"
    DISPLAY_NAME = "Georeference camera poses"
    GROUP_ID = "georef"
    HELP = (
        "Fits a robust similarity (Umeyama, least median of squares, then inliers) from the "
        "model frame of a cameras.json to a projected CRS, using either the camera centres and "
        "the images' EXIF GPS or ground control points, and writes the moved cameras.json "
        "(with the CRS and an offset) and, optionally, the moved point cloud.<br><br>"
        "<b>Cameras</b>: cameras.json in the model frame (from SfM or an import).<br>"
        "<b>Source</b>: GPS (≥ 3 images with GPS) or a control point CSV "
        "(name,X,Y,Z,x,y,z or name,X,Y,Z,image,u,v), which needs the CRS.<br>"
        "<b>Images with GPS</b>: folder of the images whose GPS to use, found by file name "
        "(empty = the images' own paths).<br>"
        "<b>CRS</b>: e.g. EPSG:25832 (GPS: empty = the UTM zone; control points: required).<br>"
        "<b>Outlier threshold</b>: metres (empty = robust automatic).<br>"
        "<b>Cloud / moved cloud</b>: optional LAS/LAZ in the model frame and where to write it "
        "in the CRS.<br><b>Residuals</b>: optional CSV per correspondence.<br>" + positions.HELP
        + " Its fields include the GPS residuals dx, dy, dz, distance (m) and inlier."
    )

    CAMERAS = "CAMERAS"
    SOURCE = "SOURCE"
    GPS_FROM = "GPS_FROM"
    GCP = "GCP"
    CRS = "CRS"
    THRESHOLD = "THRESHOLD"
    CLOUD = "CLOUD"
    CLOUD_OUT = "CLOUD_OUT"
    RESIDUALS = "RESIDUALS"
    OUTPUT = "OUTPUT"
    RMS = "RMS"
    INLIERS = "INLIERS"
    CORRESPONDENCES = "CORRESPONDENCES"
    SCALE = "SCALE"
    CRS_OUT = "CRS_OUT"

    _positions: str | None = None

    def initAlgorithm(self, config: dict[str, Any] | None = None) -> None:  # noqa: N802
        """Declare the parameters and outputs."""
        self.addParameter(QgsProcessingParameterFile(
            self.CAMERAS, "Cameras (cameras.json)", behavior=compat.FILE_FILE,
            fileFilter="thermogis cameras (*.json)"))
        self.addParameter(QgsProcessingParameterEnum(
            self.SOURCE, "Source", options=list(SOURCES), defaultValue=0))
        self.addParameter(QgsProcessingParameterFile(
            self.GPS_FROM, "Images with GPS (folder)",
            behavior=compat.FILE_FOLDER, optional=True))
        self.addParameter(QgsProcessingParameterFile(
            self.GCP, "Control points (CSV)", behavior=compat.FILE_FILE,
            fileFilter="CSV (*.csv *.txt)", optional=True))
        self.addParameter(QgsProcessingParameterCrs(
            self.CRS, "CRS", optional=True))
        self.addParameter(QgsProcessingParameterNumber(
            self.THRESHOLD, "Outlier threshold (m)",
            type=compat.NUMBER_DOUBLE, optional=True, minValue=0.0))
        self.addParameter(QgsProcessingParameterFile(
            self.CLOUD, "Cloud in the model frame", behavior=compat.FILE_FILE,
            fileFilter="Point clouds (*.las *.laz *.ply *.LAS *.LAZ *.PLY)", optional=True))
        self.addParameter(QgsProcessingParameterFileDestination(
            self.OUTPUT, "Georeferenced cameras.json", fileFilter="thermogis cameras (*.json)"))
        self.addParameter(QgsProcessingParameterFileDestination(
            self.CLOUD_OUT, "Moved cloud", fileFilter="LAZ (*.laz);;LAS (*.las)",
            optional=True, createByDefault=False))
        self.addParameter(QgsProcessingParameterFileDestination(
            self.RESIDUALS, "Residuals (CSV)", fileFilter="CSV (*.csv)", optional=True,
            createByDefault=False))
        positions.add_parameter(self)
        self.addOutput(QgsProcessingOutputNumber(self.RMS, "RMS of the inliers (m)"))
        self.addOutput(QgsProcessingOutputNumber(self.INLIERS, "Inliers"))
        self.addOutput(QgsProcessingOutputNumber(self.CORRESPONDENCES, "Correspondences"))
        self.addOutput(QgsProcessingOutputNumber(self.SCALE, "Scale"))
        self.addOutput(QgsProcessingOutputString(self.CRS_OUT, "CRS"))

    def check_values(self, parameters: dict[str, Any], context: QgsProcessingContext) -> str | None:
        """Inputs must exist; control points need a CRS; a cloud needs its destination."""
        cameras = self.parameterAsFile(parameters, self.CAMERAS, context)
        if not cameras or not os.path.isfile(cameras):
            return f"Georeference: the cameras file '{cameras}' does not exist — choose a " \
                   "cameras.json"
        out = self.parameterAsFileOutput(parameters, self.OUTPUT, context)
        if out and os.path.abspath(out) == os.path.abspath(cameras):
            return "Georeference: the output would overwrite the input cameras.json — choose " \
                   "another file name"
        if self.parameterAsEnum(parameters, self.SOURCE, context) == 1:
            gcp = self.parameterAsFile(parameters, self.GCP, context)
            if not gcp or not os.path.isfile(gcp):
                return f"Georeference: the control point file '{gcp}' does not exist — " \
                       "choose the CSV of control points"
            if not self.parameterAsCrs(parameters, self.CRS, context).isValid():
                return "Georeference: control points need the CRS they are given in — " \
                       "choose it (e.g. EPSG:25832)"
        cloud = self.parameterAsFile(parameters, self.CLOUD, context)
        if cloud:
            if not os.path.isfile(cloud):
                return f"Georeference: the cloud '{cloud}' does not exist"
            if not self.parameterAsFileOutput(parameters, self.CLOUD_OUT, context):
                return "Georeference: a cloud to move needs 'Moved cloud' — say where to " \
                       "write it"
        return None

    def run_step(self, parameters: dict[str, Any], context: QgsProcessingContext,
                 feedback: QgsProcessingFeedback) -> dict[str, Any]:
        """georeference → apply_to_cameras → write (→ write_residuals, move_cloud)."""
        georef = guard.thermogis("poses.georef")
        cameras_api = guard.thermogis("cameras")
        cams = cameras_api.read_cameras(self.parameterAsFile(parameters, self.CAMERAS, context))
        crs = self.parameterAsCrs(parameters, self.CRS, context)
        use_gcp = self.parameterAsEnum(parameters, self.SOURCE, context) == 1
        g = georef.georeference(
            cams, gps_from=self.parameterAsFile(parameters, self.GPS_FROM, context) or None,
            gcp=self.parameterAsFile(parameters, self.GCP, context) if use_gcp else None,
            crs=(crs.authid() or crs.toWkt()) if crs.isValid() else None,
            threshold=self.optional_double(parameters, self.THRESHOLD, context))
        moved = georef.apply_to_cameras(cams, g)
        out = self.parameterAsFileOutput(parameters, self.OUTPUT, context)
        written = [out]
        try:
            cameras_api.write_cameras(out, moved)
            residuals = self.parameterAsFileOutput(parameters, self.RESIDUALS, context)
            if residuals:
                georef.write_residuals(residuals, g)
                written.append(residuals)
            cloud = self.parameterAsFile(parameters, self.CLOUD, context)
            cloud_out = self.parameterAsFileOutput(parameters, self.CLOUD_OUT, context)
            if cloud:
                written.append(cloud_out)
                n = georef.move_cloud(cloud, cloud_out, g, moved.crs)
                feedback.pushInfo(f"{cloud_out}: {n} points")
            rows = {r["name"]: {k: v for k, v in r.items() if k != "name"} for r in g.table()}
            self._positions = positions.write(self, parameters, context, feedback, moved,
                                              rows, "distance" if rows else None)
        except BaseException:
            for path in written:  # a failed run leaves no partial output
                with contextlib.suppress(OSError):
                    os.remove(path)
            raise
        outliers = [n for n, i in zip(g.names, g.inliers, strict=True) if not i]
        feedback.pushInfo(f"{out}: {moved.crs}, scale {g.transform.scale:.6g}, RMS {g.rms:.3f} "
                          f"m over {int(g.inliers.sum())} of {len(g.names)} (outliers: "
                          f"{', '.join(outliers) or 'none'})")
        return {self.OUTPUT: out, self.RMS: float(g.rms), self.INLIERS: int(g.inliers.sum()),
                self.CORRESPONDENCES: len(g.names), self.SCALE: float(g.transform.scale),
                self.CRS_OUT: moved.crs, positions.POSITIONS: self._positions}

    def postProcessAlgorithm(  # noqa: N802 - QGIS API
        self, context: QgsProcessingContext, feedback: QgsProcessingFeedback
    ) -> dict[str, Any]:
        """Add the camera positions layer."""
        positions.add(context, feedback, self._positions, "georeferenced cameras")
        return {}
