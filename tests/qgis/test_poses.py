"""Import poses through the provider: OpenSfM's Berlin example (3 shots, known conventions)."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("qgis.core", reason="needs QGIS' Python bindings (Debian: python3-qgis)")
from qgis.core import QgsProcessingException  # noqa: E402

from conftest import run_alg  # noqa: E402
from thermogis.cameras import read_cameras  # noqa: E402
from thermogis.poses.opensfm import import_opensfm  # noqa: E402


def test_import_opensfm(shared_data, tmp_path, project):
    folder = shared_data / "sfm" / "opensfm-berlin"
    results, _ = run_alg("thermogis:importposes", {
        "INPUT": str(folder / "reconstruction_example.json"), "FORMAT": 4,
        "IMAGES": str(folder / "images"), "OUTPUT": str(tmp_path / "cameras.json"),
        "POSITIONS": str(tmp_path / "cameras.gpkg")})
    assert results["IMAGES_POSED"] == 3 and results["SKIPPED"] == 0
    cams = read_cameras(tmp_path / "cameras.json")
    assert len(cams.images) == 3 and len(cams.sensors) == 1
    # The same poses as the API's importer gives.
    direct = import_opensfm(folder / "reconstruction_example.json", folder / "images")
    by_id = {im.id: im for im in direct.cameras.images}
    for im in cams.images:
        np.testing.assert_allclose(im.R, by_id[im.id].R, atol=1e-12)
        np.testing.assert_allclose(im.t, by_id[im.id].t, atol=1e-9)
        # Image paths are relative to the written cameras.json and find the images.
        assert not im.path.startswith("/") and (tmp_path / im.path).resolve().is_file()
    # the camera positions layer: one point per image at its centre (plus the offset)
    (layer,) = project.mapLayersByName("imported cameras")
    by_index = {f["image_index"]: f for f in layer.getFeatures()}
    assert len(by_index) == 3
    for i, im in enumerate(cams.images):
        p = by_index[i].geometry().constGet()
        np.testing.assert_allclose([p.x(), p.y(), p.z()], im.center + cams.offset, atol=1e-9)
        assert by_index[i]["filename"] == im.path


def test_import_errors(tmp_path):
    with pytest.raises(QgsProcessingException, match="Import poses: '.*missing.json' does not"):
        run_alg("thermogis:importposes", {"INPUT": str(tmp_path / "missing.json"), "FORMAT": 4,
                                          "OUTPUT": str(tmp_path / "cameras.json")})
    (tmp_path / "bad.json").write_text("{not json")
    with pytest.raises(QgsProcessingException, match="Import camera poses: .*bad.json"):
        run_alg("thermogis:importposes", {"INPUT": str(tmp_path / "bad.json"), "FORMAT": 4,
                                          "OUTPUT": str(tmp_path / "cameras.json")})
    assert not (tmp_path / "cameras.json").exists()
