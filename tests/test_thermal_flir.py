"""FLIR R-JPEG / SEQ decoding against Thermimage arrays and FLIR Tools exports."""

from __future__ import annotations

import csv

import numpy as np
import pytest

import thermogis
from thermogis.thermal import planck, read_seq, read_thermal

FLIR_TOOLS = [
    "20080128191209_IRWaterCooler", "200_deg_neutral",
    "20120726211114_Thermal_image_of_four_ducks_swimming", "Aqua_Tower_thermal_image",
    "Aqua_Tower_thermal_imaging", "BillHotFlashThermography",
    "Image_thermique_de_l_emission_d_un_radiateur_a_travers_un_mur",
    "Infrared_image_of_people_in_the_laboratory", "IRWater", "IR_Fussbodenheizung",
    "IR_moving_car", "IR_moving_mercedes", "Linear_load", "Man_in_water_-_IR_image",
    "Solar_halo_thermal", "Steam_Train_Valves_Thermal_Image", "Termografia",
    "Thermal_image_of_a_juvenile_grey-headed_flying_fox_during_an_extreme_temperature_event",
    "Thermographie_photovoltaique", "Videocamera_Termica",
]


def test_ir2412_matches_thermimage(shared_data):
    d = shared_data / "thermal" / "flir-sc660"
    im = read_thermal(d / "IR_2412.jpg", model="thermimage")
    ref = np.fromfile(d / "IR_2412.expected_degC_f32le_480x640.raw", "<f4").reshape(480, 640)
    assert im.celsius.shape == (480, 640) and im.celsius.dtype == np.float32
    assert np.abs(im.celsius - ref).max() < 1e-3
    assert im.celsius[0, 0] == pytest.approx(23.734406, abs=1e-3)
    assert float(im.celsius.min()) == pytest.approx(22.7359, abs=1e-3)
    assert float(im.celsius.max()) == pytest.approx(35.2505, abs=1e-3)
    assert list(im.raw[:10, 0]) == [18090, 18074, 18064, 18061, 18081, 18057, 18092, 18079,
                                    18071, 18071]


def test_ir2412_stored_parameters(shared_data):
    im = read_thermal(shared_data / "thermal" / "flir-sc660" / "IR_2412.jpg")
    p = im.params
    assert p["emissivity"] == pytest.approx(0.95) and p["distance"] == pytest.approx(1.0)
    assert p["reflected_temperature"] == pytest.approx(20.0, abs=1e-3)
    assert p["air_temperature"] == pytest.approx(20.0, abs=1e-3)
    assert p["humidity"] == pytest.approx(50.0) and p["window_transmission"] == 1.0
    assert p["planck_r1"] == pytest.approx(21106.77, rel=1e-7)
    assert p["planck_b"] == 1501 and p["planck_f"] == 1 and p["planck_o"] == -7340
    assert p["planck_r2"] == pytest.approx(0.012545258, rel=1e-7)
    assert p["alpha1"] == pytest.approx(0.006569) and p["alpha2"] == pytest.approx(0.012620)
    assert p["beta1"] == pytest.approx(-0.002276) and p["beta2"] == pytest.approx(-0.006670)
    assert p["atm_x"] == pytest.approx(1.9) and p["model"] == "flir"
    assert im.meta["CameraModel"] == "FLIR SC660"


def test_seq_frames_match_thermimage(shared_data):
    d = shared_data / "thermal" / "flir-sc660"
    frames = read_seq(d / "SampleSEQ.seq", model="thermimage")
    ref = np.fromfile(d / "SampleSEQ.expected_degC_f32le_2x480x640.raw", "<f4")
    ref = ref.reshape(2, 480, 640)
    assert len(frames) == 2
    for f, r in zip(frames, ref, strict=True):
        assert np.abs(f.celsius - r).max() < 1e-3
    # Thermimage README: templookup[c(17172, 18273, 24932) - 1] = 18.30355 24.77367 57.07398;
    # templookup[i] is raw i, so these are the temperatures of raw 17171, 18272, 24931.
    p = planck.RadiometricParams(**{k: v for k, v in frames[0].params.items()
                                    if k not in ("overridden", "transmission")})
    t = planck.raw_to_celsius(np.array([17171, 18272, 24931]), p)
    np.testing.assert_allclose(t, [18.30355, 24.77367, 57.07398], atol=2e-5)


def _tools_params(shared_data):
    path = shared_data / "thermal" / "flir-tools" / "parameters.csv"
    with open(path, encoding="utf-8-sig") as f:
        return {r["image"]: r for r in csv.DictReader(f)}


@pytest.mark.parametrize("name", FLIR_TOOLS)
def test_matches_flir_tools_export(shared_data, name):
    d = shared_data / "thermal" / "flir-tools"
    r = _tools_params(shared_data)[name]
    im = read_thermal(d / "images" / f"{name}.jpg", emissivity=float(r["Obj_emissivity"]),
                      distance=float(r["Obj_distance"]), air_temperature=float(r["Air_temp"]),
                      humidity=float(r["Air_rel_hum"]),
                      reflected_temperature=float(r["App_refl_temp"]))
    ref = np.loadtxt(d / "csv" / f"{name}.csv", delimiter="\t", encoding="utf-8-sig")
    assert im.celsius.shape == ref.shape
    keep = ref > -40.005          # FLIR Tools clips at −40.01 °C (sky)
    assert keep.mean() > 0.8
    delta = (im.celsius - ref)[keep]
    assert abs(delta.mean()) <= 0.05
    assert np.abs(delta).max() <= 0.2
    assert set(im.params["overridden"]) == {"emissivity", "distance", "air_temperature",
                                            "humidity", "reflected_temperature"}


def test_thermimage_model_misses_flir_tools_on_solar_halo(shared_data):
    # why the default follows FLIR Tools: the d/2 + d/2 atmosphere split is 0.17 °C off here
    d = shared_data / "thermal" / "flir-tools"
    ref = np.loadtxt(d / "csv" / "Solar_halo_thermal.csv", delimiter="\t")
    im = read_thermal(d / "images" / "Solar_halo_thermal.jpg", model="thermimage",
                      emissivity=0.95, distance=1.0, air_temperature=20, humidity=50,
                      reflected_temperature=20)
    assert (im.celsius - ref).mean() < -0.1


def test_e40bx_flir_tools(shared_data):
    d = shared_data / "thermal" / "flir-e40bx"
    ref = np.loadtxt(d / "test_image.flirtools.csv", delimiter=",", encoding="utf-8-sig")
    im = read_thermal(d / "test_image.jpg", emissivity=0.95, distance=5, air_temperature=20,
                      humidity=50, reflected_temperature=7)
    assert im.celsius.shape == ref.shape == (120, 160)
    delta = im.celsius - ref
    assert abs(delta.mean()) <= 0.005 and np.abs(delta).max() <= 0.01


def test_png_byte_order(shared_data):
    d = shared_data / "thermal" / "flir-tools" / "images"
    swapped = read_thermal(d / "Steam_Train_Valves_Thermal_Image.jpg")
    kept = read_thermal(d / "BillHotFlashThermography.jpg")       # ThermaCAM EX320
    assert swapped.meta["RawThermalImageByteSwapped"] is True
    assert kept.meta["RawThermalImageByteSwapped"] is False
    for im in (swapped, kept):
        lo, hi = im.meta["RawValueRangeMin"], im.meta["RawValueRangeMax"]
        assert lo <= int(np.median(im.raw)) <= hi
        assert np.abs(np.diff(im.raw.astype(int), axis=1)).mean() < 200


def test_public_api_exports():
    assert thermogis.read_thermal is read_thermal
    assert thermogis.ThermalImage.__name__ == "ThermalImage"


def test_fuse_accepts_rjpeg_through_images_registry(shared_data):
    from thermogis.images import read_temperature

    p = shared_data / "thermal" / "flir-sc660" / "IR_2412.jpg"
    np.testing.assert_array_equal(read_temperature(p), read_thermal(p).celsius)
