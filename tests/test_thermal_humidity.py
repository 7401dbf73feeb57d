"""Relative humidity units come from the format (FFF: fraction 0…1; DJI, CLI, tables: %)."""

from __future__ import annotations

import json
import struct

import numpy as np
import pytest
from click.testing import CliRunner

from thermogis.cli import main
from thermogis.errors import FormatError
from thermogis.thermal import fff, jpeg, read_info, read_thermal


def _fff_with_humidity(shared_data, tmp_path, stored: float):
    """IR_2412's FFF data as a standalone .fff file, CameraInfo RelativeHumidity = ``stored``."""
    src = shared_data / "thermal" / "flir-sc660" / "IR_2412.jpg"
    blob = bytearray(fff.flir_app1(jpeg.segments(src.read_bytes(), src)))
    f = fff.parse_fff(bytes(blob))
    rec = f.record(fff.CAMERA_INFO)
    order = fff.record_order(f.payload(rec), f.order)
    assert struct.unpack_from(order + "f", blob, rec.offset + 0x3C)[0] == pytest.approx(0.5)
    struct.pack_into(order + "f", blob, rec.offset + 0x3C, stored)
    out = tmp_path / f"rh_{stored:g}.fff"
    out.write_bytes(bytes(blob))
    return src, out


def test_fff_humidity_of_1_5_percent_reads_1_5_percent(shared_data, tmp_path):
    src, p = _fff_with_humidity(shared_data, tmp_path, 0.015)     # 1.5 % as FFF stores it
    im = read_thermal(p)
    assert im.meta["RelativeHumidity"] == pytest.approx(1.5, rel=1e-6)
    assert im.params["humidity"] == pytest.approx(1.5, rel=1e-6)
    # the same chain as the original image with the humidity given as 1.5 %
    np.testing.assert_array_equal(im.celsius, read_thermal(src, humidity=1.5).celsius)
    r = CliRunner().invoke(main, ["thermal", "info", str(p)])
    assert r.exit_code == 0, r.output
    head, row = r.output.splitlines()
    col = head.index("RH_%")
    assert row[col:].split()[0] == "1.5"


@pytest.mark.parametrize("stored", [1.5, 2.0, 50.0])
def test_fff_humidity_outside_a_fraction_is_not_guessed_as_percent(shared_data, tmp_path,
                                                                   stored):
    # the old reader took values ≤ 2 as a fraction (1.5 → 150 %) and larger ones as percent
    _, p = _fff_with_humidity(shared_data, tmp_path, stored)
    meta = read_info(p)
    assert meta["RelativeHumidity"] is None
    assert meta["RelativeHumidityStored"] == pytest.approx(stored)
    with pytest.raises(FormatError, match="not a fraction 0…1"):
        read_thermal(p)
    im = read_thermal(p, humidity=1.5)                 # the user says what it was
    assert im.params["humidity"] == 1.5
    r = CliRunner().invoke(main, ["thermal", "convert", str(p), "--out",
                                  str(tmp_path / "o"), "--quiet"])
    assert r.exit_code == 2 and r.output.count("\n") == 1
    assert r.output.startswith(f"error: {p}: the stored relative humidity")
    assert "--humidity" in r.output
    assert not (tmp_path / "o" / f"{p.stem}.tiff").exists()


def test_cli_humidity_is_percent_even_when_small(shared_data, tmp_path):
    src = shared_data / "thermal" / "flir-sc660" / "IR_2412.jpg"
    r = CliRunner().invoke(main, ["thermal", "convert", str(src), "--out", str(tmp_path),
                                  "--humidity", "1.5", "--quiet"])
    assert r.exit_code == 0, r.output
    doc = json.loads((tmp_path / "IR_2412.json").read_text())
    assert doc["params"]["humidity"] == 1.5
