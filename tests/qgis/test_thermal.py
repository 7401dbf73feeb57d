"""Convert thermal images through the provider: a FLIR R-JPEG with a known temperature image."""

from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("qgis.core", reason="needs QGIS' Python bindings (Debian: python3-qgis)")
import tifffile  # noqa: E402
from qgis.core import (  # noqa: E402
    QgsProcessingException,
    QgsProcessingFeedback,
    QgsRasterLayer,
)

from conftest import run_alg  # noqa: E402
from thermogis.thermal import read_info  # noqa: E402
from thermogis.thermal.convert import convert, jsonable  # noqa: E402


def test_convert_matches_the_reference_image(shared_data, tmp_path):
    folder = shared_data / "thermal" / "flir-sc660"
    expected = np.fromfile(folder / "IR_2412.expected_degC_f32le_480x640.raw",
                           "<f4").reshape(480, 640)
    results, _ = run_alg("thermogis:convertthermal", {
        "INPUTS": [str(folder / "IR_2412.jpg")], "MODEL": 1, "OUTPUT": str(tmp_path / "c")})
    assert results["COUNT"] == 1
    image = tifffile.imread(tmp_path / "c" / "IR_2412.tiff")
    assert np.abs(image - expected).max() < 1e-3
    assert (tmp_path / "c" / "IR_2412.json").is_file()
    layer = QgsRasterLayer(str(tmp_path / "c" / "IR_2412.tiff"), "ir")
    assert layer.isValid() and (layer.width(), layer.height()) == (640, 480)


def test_overrides_reach_the_api(shared_data, tmp_path):
    src = shared_data / "thermal" / "flir-sc660" / "IR_2412.jpg"
    run_alg("thermogis:convertthermal", {"INPUTS": [str(src)], "EMISSIVITY": 0.8,
                                         "HUMIDITY": 80.0, "OUTPUT": str(tmp_path / "q")})
    convert([src], tmp_path / "api", emissivity=0.8, humidity=80.0)
    via_qgis = tifffile.imread(tmp_path / "q" / "IR_2412.tiff")
    direct = tifffile.imread(tmp_path / "api" / "IR_2412.tiff")
    np.testing.assert_array_equal(via_qgis, direct)
    default = tifffile.imread(convert([src], tmp_path / "d")[0])
    assert np.abs(via_qgis - default).mean() > 0.1  # the overrides changed the temperatures


def test_bad_inputs(shared_data, tmp_path):
    with pytest.raises(QgsProcessingException, match="'.*nope.jpg' does not exist"):
        run_alg("thermogis:convertthermal", {"INPUTS": [str(tmp_path / "nope.jpg")],
                                             "OUTPUT": str(tmp_path / "o")})
    src = shared_data / "thermal" / "flir-sc660" / "IR_2412.jpg"
    with pytest.raises(QgsProcessingException, match="EMISSIVITY"):
        run_alg("thermogis:convertthermal", {"INPUTS": [str(src)], "EMISSIVITY": 1.5,
                                             "OUTPUT": str(tmp_path / "o")})
    assert not (tmp_path / "o").exists()


def test_cancelled_conversion_leaves_no_folder(shared_data, tmp_path):
    import shutil

    from qgis.core import QgsProcessingFeedback

    src = shared_data / "thermal" / "flir-sc660" / "IR_2412.jpg"
    inputs = []
    for k in range(3):
        inputs.append(tmp_path / f"img{k}.jpg")
        shutil.copy(src, inputs[-1])
    feedback = QgsProcessingFeedback()
    feedback.progressChanged.connect(lambda v: feedback.cancel() if v > 20 else None)
    with pytest.raises(QgsProcessingException, match="cancelled"):
        run_alg("thermogis:convertthermal", {"INPUTS": [str(p) for p in inputs],
                                             "OUTPUT": str(tmp_path / "out")}, feedback)
    assert not (tmp_path / "out").exists()


def test_thermal_info_algorithm_reports_the_stored_parameters(shared_data, tmp_path):
    folder = shared_data / "thermal" / "flir-sc660"
    files = [str(folder / "IR_2412.jpg"), str(folder / "SampleSEQ.seq")]
    feedback = QgsProcessingFeedback()
    lines = []
    feedback.pushInfo = lines.append
    results, _ = run_alg("thermogis:thermalinfo", {"INPUTS": files,
                                                   "OUTPUT": str(tmp_path / "meta.json")},
                         feedback)
    assert results["COUNT"] == 2 and results["FRAMES"] == 1 + 2  # the SEQ holds 2 frames
    meta = json.loads((tmp_path / "meta.json").read_text(encoding="utf-8"))
    assert meta == {f: jsonable(read_info(f)) for f in files}  # as `thermal info --json`
    jpg = meta[files[0]]
    assert (jpg["CameraModel"], jpg["width"], jpg["height"]) == ("FLIR SC660", 640, 480)
    assert jpg["Emissivity"] == pytest.approx(0.95) and jpg["RelativeHumidity"] == 50.0
    info = [line for line in lines if line.startswith("IR_2412.jpg")]
    assert info == ["IR_2412.jpg · flir-rjpeg · 640×480 · 1 frame(s) · FLIR SC660 · E 0.95 · "
                    "distance m 1 · reflected °C 20 · air °C 20 · RH % 50 · 2013-05-09T20:22:23"]


def test_convert_tiff_scale_and_offset_reach_the_api(tmp_path):
    dn = np.array([[7000, 7331], [7500, 0]], dtype=np.uint16)
    src = tmp_path / "x.tif"
    tifffile.imwrite(src, dn, extratags=[(271, "s", 0, "FLIR", True),
                                         (272, "s", 0, "Some Camera", True)])
    with pytest.raises(QgsProcessingException, match="scale"):
        run_alg("thermogis:convertthermal", {"INPUTS": [str(src)],
                                             "OUTPUT": str(tmp_path / "none")})
    run_alg("thermogis:convertthermal", {"INPUTS": [str(src)], "TIFF_SCALE": 0.01,
                                         "TIFF_OFFSET": -100.0, "OUTPUT": str(tmp_path / "o")})
    image = tifffile.imread(tmp_path / "o" / "x.tiff")
    # °C = 0.01 · count − 100
    np.testing.assert_allclose(image[0], [-30.0, 0.01 * 7331 - 100.0], atol=1e-4)
