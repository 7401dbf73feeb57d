"""Radiometric TIFFs: linear counts with a per-camera scale, float °C and K."""

from __future__ import annotations

import numpy as np
import pytest
import tifffile

from thermogis.errors import FormatError
from thermogis.images import read_temperature
from thermogis.thermal import read_thermal


def counts_tiff(path, model):
    dn = np.array([[7000, 7331], [7500, 0]], dtype=np.uint16)
    tifffile.imwrite(path, dn, extratags=[(271, "s", 0, "FLIR", True),
                                          (272, "s", 0, model, True)])
    return dn


def test_duo_pro_r_linear_scale(tmp_path):
    p = tmp_path / "20210120_071203_123.tiff"
    counts_tiff(p, "FLIR Duo Pro R")
    im = read_thermal(p)
    # °C = 0.04·DN − 273.15 (Duo Pro R user guide, high-resolution range)
    np.testing.assert_allclose(im.celsius[0], [7000 * 0.04 - 273.15, 7331 * 0.04 - 273.15],
                               atol=1e-4)
    assert np.isnan(im.celsius[1, 1])           # 0 counts = no data
    assert im.params["scale"] == 0.04 and im.params["scale_source"] == "camera 'duo pro r'"
    assert im.raw[0, 1] == 7331


def test_unknown_camera_needs_a_scale(tmp_path):
    p = tmp_path / "x.tif"
    counts_tiff(p, "Some Camera")
    with pytest.raises(FormatError, match="scale") as e:
        read_thermal(p)
    assert "x.tif" in str(e.value)
    im = read_thermal(p, tiff_scale=0.01, tiff_offset=-100.0)    # ThermoMAP-style
    assert im.celsius[0, 0] == pytest.approx(-30.0)


def test_float_celsius_and_kelvin(tmp_path):
    c = np.array([[12.5, 20.0], [np.nan, -3.0]], dtype=np.float32)
    tifffile.imwrite(tmp_path / "c.tiff", c)
    tifffile.imwrite(tmp_path / "k.tiff", c + np.float32(273.15))
    np.testing.assert_allclose(read_thermal(tmp_path / "c.tiff").celsius, c, atol=1e-6)
    k = read_thermal(tmp_path / "k.tiff")
    assert k.params["unit"] == "K"
    np.testing.assert_allclose(k.celsius, c, atol=1e-4)
    # the images registry (used by fuse) goes through the same reader
    np.testing.assert_allclose(read_temperature(tmp_path / "k.tiff"), c, atol=1e-4)
