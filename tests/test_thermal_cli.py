"""``thermogis thermal info`` and ``convert``: table, TIFF + sidecar, round trip, errors."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest
import tifffile
from click.testing import CliRunner

from thermogis.cli import main
from thermogis.images import read_temperature
from thermogis.thermal import read_thermal


@pytest.fixture
def samples(shared_data, tmp_path):
    src = shared_data / "thermal"
    files = [src / "flir-sc660" / "IR_2412.jpg", src / "thermal-parser" / "DJI_XT2.jpg"]
    out = []
    for f in files:
        shutil.copy(f, tmp_path / f.name)
        out.append(tmp_path / f.name)
    return out


def test_info_table(samples):
    r = CliRunner().invoke(main, ["thermal", "info", *map(str, samples)])
    assert r.exit_code == 0, r.output
    lines = r.output.strip().splitlines()
    assert lines[0].split()[:3] == ["file", "format", "size"]
    assert "IR_2412.jpg" in lines[1] and "640×480" in lines[1] and "0.95" in lines[1]
    assert "DJI_XT2.jpg" in lines[2] and "9.972157" in lines[2] and "76.377786" in lines[2]


def test_info_json(samples):
    r = CliRunner().invoke(main, ["thermal", "info", "--json", str(samples[0])])
    assert r.exit_code == 0, r.output
    doc = json.loads(r.output)
    assert doc[str(samples[0])]["PlanckO"] == -7340


def test_convert_writes_tiff_and_sidecar(samples, tmp_path):
    out = tmp_path / "out"
    r = CliRunner().invoke(main, ["thermal", "convert", *map(str, samples), "--out", str(out),
                                  "--emissivity", "0.9", "--distance", "15", "--quiet"])
    assert r.exit_code == 0, r.output
    for src in samples:
        tif, side = out / f"{src.stem}.tiff", out / f"{src.stem}.json"
        a = tifffile.imread(tif)
        assert a.dtype == np.float32
        direct = read_thermal(src, emissivity=0.9, distance=15)
        np.testing.assert_array_equal(a, direct.celsius)
        # round trip: the converted TIFF reads back through the fuse reader unchanged
        np.testing.assert_array_equal(read_temperature(tif), direct.celsius)
        doc = json.loads(side.read_text())
        assert doc["params"]["emissivity"] == pytest.approx(0.9)
        assert doc["params"]["distance"] == 15.0
        assert doc["params"]["overridden"] == ["distance", "emissivity"]
        assert doc["statistics"]["mean"] == pytest.approx(float(np.nanmean(a)), abs=1e-4)
    doc = json.loads((out / "DJI_XT2.json").read_text())
    assert doc["meta"]["summary"]["gimbal_yaw"] == pytest.approx(82.4)
    assert "xmp_packet" in doc["meta"]
    assert not list(out.glob(".*part*"))          # nothing left from the atomic writes


def test_convert_with_params_table(samples, tmp_path):
    table = tmp_path / "survey.csv"
    table.write_text("image,emissivity,reflected_temperature\n*,0.95,-5\nIR_2412,0.90,\n")
    out = tmp_path / "o"
    r = CliRunner().invoke(main, ["thermal", "convert", str(samples[0]), "--out", str(out),
                                  "--params", str(table), "--quiet"])
    assert r.exit_code == 0, r.output
    doc = json.loads((out / "IR_2412.json").read_text())
    assert doc["params"]["emissivity"] == pytest.approx(0.90)
    assert doc["params"]["reflected_temperature"] == pytest.approx(-5.0)
    assert doc["params"]["table"] == str(table)


def test_errors_are_one_line(tmp_path, samples):
    plain = tmp_path / "plain.jpg"
    plain.write_bytes(b"\xff\xd8\xff\xe0\x00\x10JFIF\x00\x01\x01\x00\x00\x01\x00\x01\x00\x00"
                      b"\xff\xd9")
    r = CliRunner().invoke(main, ["thermal", "convert", str(plain), "--out",
                                  str(tmp_path / "o"), "--quiet"])
    assert r.exit_code == 2
    assert r.output.count("\n") == 1 and r.output.startswith("error: ")
    assert "plain.jpg" in r.output
    assert "no FLIR FFF or DJI ThermalData" in r.output
    r = CliRunner().invoke(main, ["thermal", "info", str(tmp_path / "missing.jpg")])
    assert r.exit_code == 2 and "not found" in r.output
    r = CliRunner().invoke(main, ["thermal", "convert", str(samples[0]), "--out",
                                  str(tmp_path / "o"), "--humidity", "0.5e3"])
    assert r.exit_code == 2 and "humidity" in r.output
