"""Parameter overrides: per call, per survey and per image, from CSV or JSON."""

from __future__ import annotations

import json

import numpy as np
import pytest

from thermogis.errors import FormatError, InputError
from thermogis.thermal import planck, read_thermal
from thermogis.thermal.flir import params_from_info
from thermogis.thermal.overrides import load_overrides


@pytest.fixture
def ir2412(shared_data):
    return shared_data / "thermal" / "flir-sc660" / "IR_2412.jpg"


def test_call_overrides_apply_and_are_recorded(ir2412):
    base = read_thermal(ir2412)
    im = read_thermal(ir2412, emissivity=0.90, distance=12.0, reflected_temperature=-5.0,
                      air_temperature=3.0, humidity=80.0)
    p = im.params
    assert (p["emissivity"], p["distance"], p["reflected_temperature"], p["air_temperature"],
            p["humidity"]) == pytest.approx((0.90, 12.0, -5.0, 3.0, 80.0))
    assert p["overridden"] == sorted(["emissivity", "distance", "reflected_temperature",
                                      "air_temperature", "humidity"])
    assert base.params["overridden"] == []
    # the same as running the chain by hand with those values
    expected = planck.raw_to_celsius(im.raw, params_from_info(base.meta).with_overrides(
        emissivity=0.90, distance=12.0, reflected_temperature=-5.0, air_temperature=3.0,
        humidity=80.0))
    np.testing.assert_array_equal(im.celsius, expected)
    # colder surroundings reflected and lower emissivity: the object reads warmer
    assert float(np.mean(im.celsius - base.celsius)) > 0.5


def test_round_trip_through_raw(ir2412):
    im = read_thermal(ir2412, emissivity=0.92, distance=30.0)
    p = params_from_info(im.meta).with_overrides(emissivity=0.92, distance=30.0)
    back = planck.celsius_to_raw(im.celsius.astype(np.float64), p)
    np.testing.assert_allclose(back, im.raw, atol=0.05)


@pytest.mark.parametrize("bad", [dict(emissivity=1.5), dict(humidity=0.5e3),
                                 dict(distance=-1.0), dict(emissivity=float("nan"))])
def test_bad_values_rejected(ir2412, bad):
    with pytest.raises(InputError) as e:
        read_thermal(ir2412, **bad)
    assert "IR_2412.jpg" in str(e.value)


def test_csv_table_precedence(tmp_path):
    t = tmp_path / "params.csv"
    t.write_text("image,emissivity,distance,Air_rel_hum\n"
                 "*,0.95,10,60\n"
                 "DJI_0002_R.JPG,0.90,,\n"
                 "DJI_0003_R,,25,\n", encoding="utf-8")
    ov = load_overrides(t)
    assert ov.for_image("x/DJI_0001_R.JPG") == {"emissivity": 0.95, "distance": 10,
                                                "humidity": 60}
    assert ov.for_image("DJI_0002_R.JPG") == {"emissivity": 0.90, "distance": 10,
                                              "humidity": 60}
    assert ov.for_image("DJI_0003_R.JPG")["distance"] == 25
    # per-call values beat the survey default, the per-image row beats both
    call = {"emissivity": 0.97, "distance": 5.0, "humidity": None}
    assert ov.for_image("DJI_0001_R.JPG", call) == {"emissivity": 0.97, "distance": 5.0,
                                                    "humidity": 60}
    assert ov.for_image("DJI_0002_R.JPG", call)["emissivity"] == 0.90


def test_json_table(tmp_path):
    t = tmp_path / "params.json"
    t.write_text(json.dumps({"default": {"emissivity": 0.95, "reflected_temperature": -10},
                             "images": {"IR_2412.jpg": {"emissivity": 0.90}}}))
    ov = load_overrides(t)
    assert ov.for_image("a/IR_2412.jpg") == {"emissivity": 0.90, "reflected_temperature": -10}
    assert ov.for_image("other.jpg")["emissivity"] == 0.95


def test_table_errors(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("image,emissivity\na.jpg,high\n")
    with pytest.raises(FormatError, match="not a number"):
        load_overrides(bad)
    rng = tmp_path / "range.json"
    rng.write_text('{"default": {"humidity": 150}}')
    with pytest.raises(InputError, match="humidity"):
        load_overrides(rng)
    with pytest.raises(InputError, match="not found"):
        load_overrides(tmp_path / "missing.csv")
