"""The Convert point cloud algorithm: the API's conversion through processing.run, crop
polygons read by QGIS, the EPT result added to the project with the plugin's styling."""

from __future__ import annotations

import laspy
import numpy as np
import pytest

pytest.importorskip("qgis.core", reason="needs QGIS' Python bindings (Debian: python3-qgis)")
from qgis.core import (  # noqa: E402
    QgsFeature,
    QgsGeometry,
    QgsPointCloudAttributeByRampRenderer,
    QgsPointXY,
    QgsProcessingException,
    QgsVectorLayer,
)
from test_provider import write_thermal_laz  # noqa: E402

from conftest import run_alg  # noqa: E402


def test_convert_to_ept_reprojected_and_cropped_by_a_qgis_polygon(tmp_path, project):
    src = tmp_path / "patch.laz"
    las = write_thermal_laz(src)
    layer = QgsVectorLayer("Polygon?crs=EPSG:25832", "area", "memory")
    f = QgsFeature()
    ring = [QgsPointXY(456010, 5428005), QgsPointXY(456030, 5428005),
            QgsPointXY(456030, 5428025), QgsPointXY(456010, 5428025)]
    f.setGeometry(QgsGeometry.fromPolygonXY([ring]))
    layer.dataProvider().addFeatures([f])
    out = tmp_path / "conv" / "ept.json"
    out.parent.mkdir()
    results, _ = run_alg("thermogis:convertcloud", {
        "INPUT": str(src), "OUTPUT": str(out), "CROP_POLYGON": layer,
        "REPROJECT": "EPSG:32632", "LAS_VERSION": 1, "CHUNK_SIZE": 1000})
    x, y = np.asarray(las.x), np.asarray(las.y)
    inside = (x > 456010) & (x < 456030) & (y > 5428005) & (y < 5428025)
    assert results["POINTS"] == int(inside.sum()) > 100
    from thermogis.ept import read_ept

    ept = read_ept(out)
    assert ept.crs.to_epsg() == 32632
    np.testing.assert_array_equal(np.sort(ept.dims["thermal_mean"]),
                                  np.sort(np.asarray(las["thermal_mean"])[inside]))
    added = list(project.mapLayers().values())
    assert len(added) == 1
    assert isinstance(added[0].renderer(), QgsPointCloudAttributeByRampRenderer)
    assert added[0].renderer().attribute() == "thermal_mean"


def test_convert_refuses_an_inverted_box_and_leaves_nothing(tmp_path, project):
    src = tmp_path / "patch.laz"
    write_thermal_laz(src)
    with pytest.raises(QgsProcessingException, match="inverted"):
        run_alg("thermogis:convertcloud", {"INPUT": str(src), "OUTPUT": str(tmp_path / "a.laz"),
                                           "CROP": "10,0,0,10", "LOAD": False})
    with pytest.raises(QgsProcessingException, match="the output is an input"):
        run_alg("thermogis:convertcloud", {"INPUT": str(src), "OUTPUT": str(src),
                                           "LOAD": False, "OVERWRITE": True})
    assert sorted(p.name for p in tmp_path.iterdir()) == ["patch.laz"]
    r, _ = run_alg("thermogis:convertcloud", {"INPUT": str(src), "OUTPUT": str(tmp_path / "a.las"),
                                              "THIN": 5.0, "LOAD": False})
    thinned = laspy.read(tmp_path / "a.las")
    assert r["POINTS"] == len(thinned.points) < len(laspy.read(src).points)
