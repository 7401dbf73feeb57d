"""SfM, georeference and check poses through the provider, on OpenSfM's Berlin example.

Berlin (data README): three iPhone images with EXIF GPS near 52.519 N 13.400 E (UTM zone 33N),
OpenSfM's reconstruction of them, and its 2D observations (median reprojection error 0.80 px over
3082 observations).
"""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest

pytest.importorskip("qgis.core", reason="needs QGIS' Python bindings (Debian: python3-qgis)")
import pyproj  # noqa: E402
from qgis.core import (  # noqa: E402  # noqa: E402
    QgsGraduatedSymbolRenderer,
    QgsProcessingException,
    QgsVectorLayer,
    QgsWkbTypes,
)

from conftest import run_alg  # noqa: E402
from thermogis.cameras import read_cameras  # noqa: E402
from thermogis.poses.exif import read_exif  # noqa: E402

CHECK_OPENSFM = 5  # index of "opensfm" in the check algorithm's formats (cameras first)


@pytest.fixture()
def berlin(shared_data):
    return shared_data / "sfm" / "opensfm-berlin"


def gps_in(images, crs: str) -> dict[str, np.ndarray]:
    """Each image's EXIF GPS projected into ``crs`` (x, y, height), by file stem."""
    to = pyproj.Transformer.from_crs("EPSG:4326", crs, always_xy=True)
    out = {}
    for p in sorted(images.iterdir()):
        e = read_exif(p)
        x, y = to.transform(e.lon, e.lat)
        out[p.name] = np.array([x, y, e.alt])
    return out


def features(path):
    layer = QgsVectorLayer(f"{path}|layername=cameras", "cameras", "ogr")
    assert layer.isValid()
    return layer, {f["filename"].split("/")[-1]: f for f in layer.getFeatures()}


def test_sfm_berlin(berlin, tmp_path, project):
    results, _ = run_alg("thermogis:sfm", {
        "IMAGES": str(berlin / "images"), "MAX_IMAGE_SIZE": 1000, "MAX_FEATURES": 2000,
        "OUTPUT": str(tmp_path / "sfm"), "POSITIONS": str(tmp_path / "cameras.gpkg")})
    assert results["REGISTERED"] == results["TOTAL"] == 3
    cams = read_cameras(results["CAMERAS"])
    assert cams.crs == "EPSG:32633" and len(cams.images) == 3
    assert results["SPARSE"].endswith("sparse.las")
    (layer,) = project.mapLayersByName("SfM cameras")
    assert layer.crs().authid() == "EPSG:32633"
    assert QgsWkbTypes.hasZ(layer.wkbType()) and layer.featureCount() == 3
    _, by_name = features(tmp_path / "cameras.gpkg")
    gps = gps_in(berlin / "images", "EPSG:32633")
    for im in cams.images:
        p = by_name[im.path.split("/")[-1]].geometry().constGet()
        centre = im.center + cams.offset
        assert (p.x(), p.y(), p.z()) == pytest.approx(tuple(centre), abs=1e-6)
        # georeferenced by the phone's GPS: within a few metres of it
        assert np.linalg.norm(centre[:2] - gps[im.path.split("/")[-1]][:2]) < 5.0


def test_import_then_georef_by_gps(berlin, tmp_path, project):
    run_alg("thermogis:importposes", {
        "INPUT": str(berlin / "reconstruction_example.json"), "FORMAT": 4,
        "IMAGES": str(berlin / "images"), "OUTPUT": str(tmp_path / "model.json")})
    results, _ = run_alg("thermogis:georef", {
        "CAMERAS": str(tmp_path / "model.json"), "GPS_FROM": str(berlin / "images"),
        "CRS": "EPSG:25833", "OUTPUT": str(tmp_path / "cameras.json"),
        "RESIDUALS": str(tmp_path / "residuals.csv"),
        "POSITIONS": str(tmp_path / "cameras.gpkg")})
    assert results["CRS_OUT"] == "EPSG:25833"
    assert results["CORRESPONDENCES"] == results["INLIERS"] == 3
    with open(tmp_path / "residuals.csv", newline="") as f:
        rows = {r["name"]: r for r in csv.DictReader(f)}
    dist = np.array([float(r["distance"]) for r in rows.values()])
    assert results["RMS"] == pytest.approx(math.sqrt((dist ** 2).mean()))
    cams = read_cameras(tmp_path / "cameras.json")
    assert cams.crs == "EPSG:25833"
    # The layer: one PointZ per camera at its CRS centre; the distance field is how far that
    # centre lies from the image's projected GPS.
    (layer,) = project.mapLayersByName("georeferenced cameras")
    assert layer.crs().authid() == "EPSG:25833"
    renderer = layer.renderer()
    assert isinstance(renderer, QgsGraduatedSymbolRenderer)
    assert renderer.classAttribute() == "distance"
    _, by_name = features(tmp_path / "cameras.gpkg")
    gps = gps_in(berlin / "images", "EPSG:25833")
    for im in cams.images:
        name = im.path.split("/")[-1]
        f = by_name[name]
        p = f.geometry().constGet()
        centre = np.array([p.x(), p.y(), p.z()])
        np.testing.assert_allclose(centre, im.center + cams.offset, atol=1e-6)
        assert f["distance"] == pytest.approx(float(rows[im.id]["distance"]), abs=1e-9)
        assert np.linalg.norm(gps[name] - centre) == pytest.approx(f["distance"], abs=1e-3)
        assert f["inlier"] in (True, 1)


def test_georef_errors(berlin, tmp_path):
    run_alg("thermogis:importposes", {
        "INPUT": str(berlin / "reconstruction_example.json"), "FORMAT": 4,
        "IMAGES": str(berlin / "images"), "OUTPUT": str(tmp_path / "model.json")})
    (tmp_path / "gcp.csv").write_text("name,X,Y,Z,x,y,z\n")
    with pytest.raises(QgsProcessingException, match="control points need the CRS"):
        run_alg("thermogis:georef", {"CAMERAS": str(tmp_path / "model.json"), "SOURCE": 1,
                                     "GCP": str(tmp_path / "gcp.csv"),
                                     "OUTPUT": str(tmp_path / "cameras.json")})
    with pytest.raises(QgsProcessingException, match="needs 'Moved cloud'"):
        run_alg("thermogis:georef", {"CAMERAS": str(tmp_path / "model.json"),
                                     "CLOUD": str(tmp_path / "gcp.csv"),
                                     "OUTPUT": str(tmp_path / "cameras.json")})
    # no image has GPS where we point: the API's own message, nothing written
    with pytest.raises(QgsProcessingException,
                       match="Georeference camera poses: only 0 registered images have GPS"):
        run_alg("thermogis:georef", {"CAMERAS": str(tmp_path / "model.json"),
                                     "GPS_FROM": str(tmp_path),
                                     "OUTPUT": str(tmp_path / "cameras.json"),
                                     "POSITIONS": str(tmp_path / "cameras.gpkg")})
    assert not (tmp_path / "cameras.json").exists() and not (tmp_path / "cameras.gpkg").exists()


def test_check_opensfm_model(berlin, tmp_path, project):
    results, _ = run_alg("thermogis:checkposes", {
        "INPUT": str(berlin / "reconstruction_example.json"), "FORMAT": CHECK_OPENSFM,
        "IMAGES": str(berlin / "images"), "TRACKS": str(berlin / "tracks_example.csv"),
        "TABLE": str(tmp_path / "check.csv"), "POSITIONS": str(tmp_path / "check.gpkg")})
    assert results["CHECKED"] == 3
    assert results["OBSERVATIONS"] == 3082
    assert results["MEDIAN_PX"] == pytest.approx(0.80, abs=0.02)
    with open(tmp_path / "check.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 3 and sum(int(r["observations"]) for r in rows) == 3082
    assert all(int(r["behind"]) == 0 for r in rows)
    (layer,) = project.mapLayersByName("checked cameras")
    assert layer.featureCount() == 3
    by_id = {r["id"]: r for r in rows}
    for f in layer.getFeatures():
        assert f["rms_px"] == pytest.approx(float(by_id[f["filename"].split("/")[-1]]["rms_px"]))
    assert layer.renderer().classAttribute() == "rms_px"


def test_check_errors(tmp_path):
    (tmp_path / "cameras.json").write_text("{}")
    with pytest.raises(QgsProcessingException, match="Check poses: a cameras.json holds no "
                                                     "observations — give a cloud"):
        run_alg("thermogis:checkposes", {"INPUT": str(tmp_path / "cameras.json")})
    with pytest.raises(QgsProcessingException, match="Check poses: '.*nope.json' does not exist"):
        run_alg("thermogis:checkposes", {"INPUT": str(tmp_path / "nope.json"),
                                         "FORMAT": CHECK_OPENSFM})


def test_georef_moves_a_cloud_with_the_cameras(berlin, tmp_path):
    """A cloud made of the model-frame camera centres lands on the georeferenced centres."""
    import laspy

    run_alg("thermogis:importposes", {
        "INPUT": str(berlin / "reconstruction_example.json"), "FORMAT": 4,
        "IMAGES": str(berlin / "images"), "OUTPUT": str(tmp_path / "model.json")})
    model = read_cameras(tmp_path / "model.json")
    centres = np.array([im.center + model.offset for im in model.images])
    header = laspy.LasHeader(point_format=7, version="1.4")
    header.scales = np.array([1e-4, 1e-4, 1e-4])
    header.offsets = np.floor(centres.min(axis=0))
    las = laspy.LasData(header)
    las.x, las.y, las.z = centres[:, 0], centres[:, 1], centres[:, 2]
    las.write(tmp_path / "model_cloud.las")
    run_alg("thermogis:georef", {
        "CAMERAS": str(tmp_path / "model.json"), "GPS_FROM": str(berlin / "images"),
        "CLOUD": str(tmp_path / "model_cloud.las"), "CLOUD_OUT": str(tmp_path / "moved.laz"),
        "OUTPUT": str(tmp_path / "cameras.json")})
    cams = read_cameras(tmp_path / "cameras.json")
    moved = laspy.read(tmp_path / "moved.laz")
    assert moved.header.parse_crs().to_epsg() == 32633
    got = np.column_stack([moved.x, moved.y, moved.z])
    want = np.array([im.center + cams.offset for im in cams.images])
    np.testing.assert_allclose(got, want, atol=2e-3)  # LAS 1 mm scale


def test_positions_replace_only_their_layer(berlin, tmp_path):
    """Writing camera positions into an existing GeoPackage keeps its other layers."""
    from qgis.core import QgsProject, QgsVectorFileWriter

    other = QgsVectorLayer("Point?crs=EPSG:25833&field=note:string", "notes", "memory")
    options = QgsVectorFileWriter.SaveVectorOptions()
    options.driverName, options.layerName = "GPKG", "notes"
    writer = QgsVectorFileWriter.create(str(tmp_path / "results.gpkg"), other.fields(),
                                        other.wkbType(), other.crs(),
                                        QgsProject.instance().transformContext(), options)
    assert writer.hasError() == QgsVectorFileWriter.NoError
    del writer
    for k in range(2):  # twice: the second run replaces the cameras layer
        run_alg("thermogis:importposes", {
            "INPUT": str(berlin / "reconstruction_example.json"), "FORMAT": 4,
            "IMAGES": str(berlin / "images"), "OUTPUT": str(tmp_path / f"cameras{k}.json"),
            "POSITIONS": str(tmp_path / "results.gpkg")})
    cams, _ = features(tmp_path / "results.gpkg")
    assert cams.featureCount() == 3
    assert QgsVectorLayer(f"{tmp_path / 'results.gpkg'}|layername=notes", "n", "ogr").isValid()
