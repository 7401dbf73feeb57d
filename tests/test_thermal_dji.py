"""DJI R-JPEGs: raw ThermalData, super-resolution facts, optional dji-thermal-cli decoding."""

from __future__ import annotations

import numpy as np
import pytest

from thermogis.errors import FormatError, InputError
from thermogis.thermal import dji, read_info, read_thermal

# min / mean / max °C that dji-thermal-cli 1.4.0 gives (shared/data README)
STATED = {
    "DJI_H20T.jpg": (13.1, 17.4, 28.1), "H20N/DJI_0001_R.JPG": (-1.5, 3.3, 47.6),
    "H20T/DJI_0001_R.JPG": (19.1, 39.0, 56.5), "H30T/DJI_0001_R.JPG": (12.3, 19.8, 111.9),
    "M2EA/DJI_0001_R.JPG": (-13.5, 15.8, 43.7), "M30T/DJI_0001_R.JPG": (11.9, 13.6, 23.1),
    "M3T/DJI_0001_R.JPG": (25.6, 32.3, 50.6), "M3TD/DJI_0001_R.JPG": (17.7, 19.2, 23.0),
    "M4T/DJI_0001_R.JPG": (-8.8, 13.8, 16.2), "XTS/DJI_0001_R.jpg": (0.9, 2.9, 9.9),
}


@pytest.fixture
def parser_dir(shared_data):
    return shared_data / "thermal" / "thermal-parser"


@pytest.mark.parametrize("name", sorted(STATED))
def test_thermal_data_and_sizes(parser_dir, name):
    meta = read_info(parser_dir / name)
    assert meta["format"] == "dji-rjpeg"
    big = name.startswith("H30T")
    assert (meta["ThermalDataWidth"], meta["ThermalDataHeight"]) == \
        ((1280, 1024) if big else (640, 512))
    assert (meta["SensorWidth"], meta["SensorHeight"]) == ((1280, 1024) if big else (640, 512))
    # M30T writes a 1280×1024 JPEG over 640×512 ThermalData: flagged
    assert meta["SuperResolution"] is name.startswith("M30T")
    assert meta["ThermalDataSegment"] == ("APP4" if name.startswith("XTS") else "APP3")


def test_dji_xts_small_app3(parser_dir):
    meta = read_info(parser_dir / "DJI_XTS.jpg")
    assert meta["ThermalDataSegment"] == "APP4" and meta["width"] == 640


def test_without_decoder_says_how_to_install(parser_dir, monkeypatch):
    monkeypatch.setattr(dji, "have_decoder", lambda: False)
    with pytest.raises(FormatError, match="dji-thermal-cli") as e:
        read_thermal(parser_dir / "M3T" / "DJI_0001_R.JPG")
    assert "DJI_0001_R.JPG" in str(e.value) and "pip install" in str(e.value)


def test_sdk_limits_checked(parser_dir, monkeypatch):
    # beyond 25 m the decoder corrects for 25 m with a warning (test_bad_input.py); below
    # 1 m, and other parameters outside the SDK's ranges, are refused
    monkeypatch.setattr(dji, "have_decoder", lambda: True)
    with pytest.raises(InputError, match="distance 0.5 is outside .* give a distance within"):
        read_thermal(parser_dir / "M3T" / "DJI_0001_R.JPG", distance=0.5)
    with pytest.raises(InputError, match="give an emissivity within"):
        read_thermal(parser_dir / "M3T" / "DJI_0001_R.JPG", emissivity=0.05)


@pytest.mark.parametrize("name", sorted(STATED))
def test_decoder_matches_stated_values(parser_dir, name):
    pytest.importorskip("dji_thermal_cli", reason="optional AGPL decoder not installed")
    im = read_thermal(parser_dir / name)
    c = im.celsius
    assert c.dtype == np.float32 and c.shape == im.raw.shape
    lo, mean, hi = STATED[name]
    assert (np.nanmin(c), np.nanmean(c), np.nanmax(c)) == pytest.approx((lo, mean, hi),
                                                                        abs=0.06)
    assert im.params["decoder"].startswith("dji-thermal-cli")


def test_decoder_overrides_recorded(parser_dir):
    pytest.importorskip("dji_thermal_cli", reason="optional AGPL decoder not installed")
    p = parser_dir / "M3T" / "DJI_0001_R.JPG"
    base = read_thermal(p)
    assert base.params["emissivity"] == pytest.approx(0.95) and base.params["distance"] == 5
    im = read_thermal(p, emissivity=0.80, distance=20.0, humidity=70.0)
    assert im.params["emissivity"] == pytest.approx(0.80)
    assert im.params["distance"] == pytest.approx(20.0)
    assert im.params["humidity"] == pytest.approx(70.0)
    assert im.params["overridden"] == ["distance", "emissivity", "humidity"]
    # a lower emissivity reads warm objects (above the 25 °C reflected) warmer still
    warm = base.celsius > 40
    assert (im.celsius[warm] > base.celsius[warm]).all()


def test_h20t_stored_parameters(parser_dir):
    # README / exiftool: distance 5 m, RH 70 %, emissivity 1.00, reflection 23.0 °C, ambient 21
    meta = read_info(parser_dir / "DJI_H20T.jpg")
    assert (meta["ObjectDistance"], meta["RelativeHumidity"], meta["Emissivity"],
            meta["ReflectedApparentTemperature"], meta["AtmosphericTemperature"]) == \
        (5.0, 70.0, 1.0, 23.0, 21.0)
    assert set(meta["DJIThermalConstants"]) == {"K1", "K2", "K3", "K4", "KF", "B1", "B2"}
    # The M3T stores no parameter block of its own: without the optional decoder its values are
    # unknown; with it they are the decoder's reading of the file, and the source says so.
    m3t = read_info(parser_dir / "M3T" / "DJI_0001_R.JPG")
    if m3t["ParamsSource"].startswith("unknown"):
        assert "Emissivity" not in m3t
    else:
        assert m3t["ParamsSource"] == f"file, read by {dji.DECODER}" and "Emissivity" in m3t


def test_stored_parameters_agree_with_decoder(parser_dir):
    pytest.importorskip("dji_thermal_cli", reason="optional AGPL decoder not installed")
    im = read_thermal(parser_dir / "DJI_H20T.jpg")
    p, m = im.params, im.meta
    assert (p["distance"], p["humidity"], p["emissivity"], p["reflected_temperature"]) == \
        pytest.approx((m["ObjectDistance"], m["RelativeHumidity"], m["Emissivity"],
                       m["ReflectedApparentTemperature"]))


def test_super_resolution_thermal_data_flagged():
    # a 640×512 camera writing upsampled 1280×1024 ThermalData (UHR mode)
    f = dji.sensor_facts("M3T", (1024, 1280), (1280, 1024))
    assert f["SuperResolution"] is True and (f["SensorWidth"], f["SensorHeight"]) == (640, 512)
    f = dji.sensor_facts("H30T", (1024, 1280), (1280, 1024))        # native 1280×1024
    assert f["SuperResolution"] is False
