"""Metadata against the exiftool dumps of thermal-parser and the values stated in the README."""

from __future__ import annotations

import re

import numpy as np
import pytest

from thermogis.thermal import metadata, read_info

DUMPS = ["DJI_H20T", "DJI_XT2", "DJI_XTR", "DJI_XTS", "FLIR", "FLIR_AX8", "FLIR_B60",
         "FLIR_E40", "FLIR_T640", "H20T/DJI_0001_R", "H30T/DJI_0001_R",
         "M2EA/DJI_0001_R", "M3T/DJI_0001_R", "M3TD/DJI_0001_R", "M4T/DJI_0001_R",
         "XTS/DJI_0001_R"]
# M30T/ and H20N/DJI_0001_R.txt dump other captures (M30T: 1813 KiB, 2022:01:21; H20N: 870 KiB,
# 2022:02:15) than the JPEGs stored beside them (1460 KiB, 2022:03:24; 863 KiB, 2023:12:21):
# checked separately below.


def read_dump(path):
    raw = path.read_bytes()
    text = raw.decode("utf-16") if raw[:2] in (b"\xff\xfe", b"\xfe\xff") or raw[1:2] == b"\0" \
        else raw.decode("utf-8", "replace")
    out = {}
    for line in text.splitlines():
        if ":" in line:
            k, v = line.split(":", 1)
            out.setdefault(k.strip(), v.strip())
    return out


def dms(s):
    m = re.match(r"(\d+) deg (\d+)' ([\d.]+)\" ([NSEW])", s)
    v = int(m[1]) + int(m[2]) / 60 + float(m[3]) / 3600
    return -v if m[4] in "SW" else v


def num(s):
    return float(re.match(r"[-+]?[\d.]+(e[-+]?\d+)?", s)[0])


def checks(meta):
    """exiftool name -> (our value, expected parser, tolerance)."""
    s = meta["summary"]
    return {
        "Make": (meta.get("Make"), str, None),
        "Camera Model Name": (meta.get("Model"), str, None),
        "Date/Time Original": (str(meta.get("DateTimeOriginal", ""))[:19].replace("-", ":"),
                               lambda v: v[:19].replace("-", ":"), None),
        "GPS Latitude": (s.get("latitude"), dms, 1e-5),
        "GPS Longitude": (s.get("longitude"), dms, 1e-5),
        "Absolute Altitude": (s.get("altitude"), num, 1e-3),
        "Relative Altitude": (s.get("relative_altitude"), num, 1e-3),
        "Gimbal Yaw Degree": (s.get("gimbal_yaw"), num, 1e-3),
        "Gimbal Pitch Degree": (s.get("gimbal_pitch"), num, 1e-3),
        "Gimbal Roll Degree": (s.get("gimbal_roll"), num, 1e-3),
        "Flight Yaw Degree": (s.get("flight_yaw"), num, 1e-3),
        "Flight Pitch Degree": (s.get("flight_pitch"), num, 1e-3),
        "Flight Roll Degree": (s.get("flight_roll"), num, 1e-3),
        "Focal Length": (s.get("focal_length"), num, 1e-3),
        "Planck R1": (meta.get("PlanckR1"), num, 1e-3),
        "Planck B": (meta.get("PlanckB"), num, 1e-3),
        "Planck F": (meta.get("PlanckF"), num, 1e-3),
        "Planck O": (meta.get("PlanckO"), num, 0),
        "Planck R2": (meta.get("PlanckR2"), num, 1e-9),
        "Raw Thermal Image Width": (meta.get("RawThermalImageWidth"), int, 0),
        "Raw Thermal Image Height": (meta.get("RawThermalImageHeight"), int, 0),
        "Raw Thermal Image Type": (meta.get("RawThermalImageType"), str, None),
        "Raw Value Median": (meta.get("RawValueMedian"), int, 0),
        "Raw Value Range Min": (meta.get("RawValueRangeMin"), int, 0),
        "Raw Value Range Max": (meta.get("RawValueRangeMax"), int, 0),
        "Emissivity": (meta.get("Emissivity") if "PlanckR1" in meta else None, num, 0.005),
        "Object Distance": (meta.get("ObjectDistance") if "PlanckR1" in meta else None,
                            num, 0.005),
        "Reflected Apparent Temperature": (meta.get("ReflectedApparentTemperature"), num, 0.05),
        "Atmospheric Temperature": (meta.get("AtmosphericTemperature"), num, 0.05),
        "IR Window Transmission": (meta.get("IRWindowTransmission"), num, 0.005),
        "Relative Humidity": (meta.get("RelativeHumidity") if "PlanckR1" in meta else None,
                              num, 0.05),
        "Atmospheric Trans Alpha 1": (meta.get("AtmosphericTransAlpha1"), num, 1e-6),
        "Atmospheric Trans X": (meta.get("AtmosphericTransX"), num, 1e-6),
        "Field Of View": (meta.get("FieldOfView"), num, 0.05),
        "Lens Model": (meta.get("LensModel"), str, None),
        "Real 2 IR": (meta.get("Real2IR"), num, 1e-6),
        "Offset X": (meta.get("OffsetX"), num, 0),
        "Offset Y": (meta.get("OffsetY"), num, 0),
        "Embedded Image Width": (meta.get("EmbeddedImageWidth"), int, 0),
        "Embedded Image Height": (meta.get("EmbeddedImageHeight"), int, 0),
        "Image Width": (meta.get("JpegWidth"), int, 0),
        "Image Height": (meta.get("JpegHeight"), int, 0),
    }


@pytest.mark.parametrize("name", DUMPS)
def test_metadata_equals_exiftool(shared_data, name):
    d = shared_data / "thermal" / "thermal-parser"
    jpg = next(p for p in d.glob(f"{name}.*") if p.suffix.lower() in (".jpg", ".jpeg"))
    dump = read_dump(d / f"{name}.txt")
    meta = read_info(jpg)
    # the same capture (some files were re-saved since: sizes differ by a few KiB)
    assert str(meta["DateTimeOriginal"])[:19] == dump["Date/Time Original"][:19]
    compared = 0
    for key, (ours, parse, tol) in checks(meta).items():
        if key not in dump or dump[key] in ("", "undef") or ours is None:
            continue
        expected = parse(dump[key])
        if tol is None:
            assert ours == expected, key
        else:
            assert ours == pytest.approx(expected, abs=tol), key
        compared += 1
    assert compared >= 5


def test_readme_values(shared_data):
    d = shared_data / "thermal" / "thermal-parser"
    xt2 = read_info(d / "DJI_XT2.jpg")
    assert (xt2["width"], xt2["height"]) == (640, 512) and xt2["format"] == "flir-rjpeg"
    assert xt2["Emissivity"] == 1.0 and xt2["ObjectDistance"] == 20.0
    assert xt2["PlanckR1"] == pytest.approx(17096.453, abs=1e-3)
    assert xt2["PlanckB"] == pytest.approx(1428) and xt2["PlanckO"] == -267
    s = xt2["summary"]
    assert s["latitude"] == pytest.approx(9.9722, abs=1e-4)
    assert s["longitude"] == pytest.approx(76.3778, abs=1e-4)
    assert s["altitude"] == pytest.approx(39.16, abs=0.01)
    assert s["gimbal_yaw"] == pytest.approx(82.4) and s["gimbal_pitch"] == 0
    xtr = read_info(d / "DJI_XTR.jpg")
    assert xtr["Emissivity"] == pytest.approx(0.70) and xtr["ObjectDistance"] == 20
    assert xtr["PlanckO"] == -370
    s = xtr["summary"]
    assert (s["latitude"], s["longitude"]) == pytest.approx((-20.2328, -43.4914), abs=1e-4)
    assert s["altitude"] == pytest.approx(863.58, abs=0.01)
    assert (s["gimbal_yaw"], s["gimbal_pitch"]) == pytest.approx((153.6, -8.3))
    h20t = read_info(d / "DJI_H20T.jpg")["summary"]
    assert (h20t["latitude"], h20t["longitude"]) == pytest.approx((40.5638, -79.7650), abs=1e-4)
    assert h20t["altitude"] == pytest.approx(221.40, abs=0.01)
    assert h20t["relative_altitude"] == pytest.approx(16.51, abs=0.01)
    assert (h20t["gimbal_yaw"], h20t["gimbal_pitch"], h20t["flight_yaw"]) == pytest.approx(
        (32.5, -10.5, 30.3))
    flir = read_info(d / "FLIR.jpg")
    assert (flir["width"], flir["height"]) == (240, 320)
    assert (flir["EmbeddedImageWidth"], flir["EmbeddedImageHeight"]) == (480, 640)
    assert (flir["summary"]["latitude"], flir["summary"]["longitude"]) == pytest.approx(
        (49.0107, 8.4184), abs=1e-4)
    t640 = read_info(d / "FLIR_T640.jpg")
    assert (t640["EmbeddedImageWidth"], t640["EmbeddedImageHeight"]) == (2592, 1944)
    assert t640["Real2IR"] == pytest.approx(3.496, abs=1e-3)
    assert (t640["OffsetX"], t640["OffsetY"]) == (-144, -27)
    ax8 = read_info(d / "FLIR_AX8.jpg")
    assert (ax8["width"], ax8["height"], ax8["EmbeddedImageWidth"]) == (80, 60, 640)


@pytest.mark.parametrize("model", ["M30T", "H20N"])
def test_dumps_of_other_captures(shared_data, model):
    d = shared_data / "thermal" / "thermal-parser" / model
    dump = read_dump(d / "DJI_0001_R.txt")
    meta = read_info(d / "DJI_0001_R.JPG")
    assert meta["DateTimeOriginal"][:10] != dump["Date/Time Original"][:10]
    assert meta["Model"] == dump["Camera Model Name"] == ("ZH20N" if model == "H20N" else model)
    if model == "H20N":
        return
    # what does agree: camera, JPEG size 1280×1024 over 640×512 ThermalData
    assert meta["Model"] == dump["Camera Model Name"] == "M30T"
    assert (meta["JpegWidth"], meta["JpegHeight"]) == (1280, 1024) == (
        int(dump["Image Width"]), int(dump["Image Height"]))


def test_xmp_kept_whole(shared_data):
    meta = read_info(shared_data / "thermal" / "thermal-parser" / "DJI_XTS.jpg")
    assert meta["xmp"]["DJI:RtkFlag"] == "0"
    assert meta["summary"]["rtk_flag"] == 0
    assert "GimbalYawDegree" in meta["xmp_packet"]


def test_rotation_conventions():
    # nadir, heading north: camera z down, x east, y (image down) south
    r = metadata.rotation_from_angles(0.0, -90.0, 0.0)
    np.testing.assert_allclose(r, [[1, 0, 0], [0, -1, 0], [0, 0, -1]], atol=1e-12)
    # horizontal, looking east: z east, x south, y down
    r = metadata.rotation_from_angles(90.0, 0.0, 0.0)
    np.testing.assert_allclose(r, [[0, -1, 0], [0, 0, -1], [1, 0, 0]], atol=1e-12)
    # roll right side down by 90°: x points down
    r = metadata.rotation_from_angles(0.0, 0.0, 90.0)
    np.testing.assert_allclose(r[0], [0, 0, -1], atol=1e-12)
    assert np.linalg.det(r) == pytest.approx(1.0)


def test_initial_pose(shared_data):
    meta = read_info(shared_data / "thermal" / "thermal-parser" / "DJI_H20T.jpg")
    pose = meta["pose"]
    assert pose["latitude"] == pytest.approx(40.56378, abs=1e-5)
    r = np.array(pose["R_enu"])
    forward = r[2]                         # camera z in ENU
    assert np.degrees(np.arcsin(forward[2])) == pytest.approx(-10.5)
    assert np.degrees(np.arctan2(forward[0], forward[1])) == pytest.approx(32.5)


def test_pair_images(tmp_path):
    names = ["DJI_20240101120000_0001_T.JPG", "DJI_20240101120000_0001_W.JPG",
             "DJI_20240101120000_0001_Z.JPG", "DJI_0002_R.JPG", "DJI_0002_W.JPG",
             "20210120_071203_R.jpg", "20210120_071203.jpg", "lonely_T.JPG"]
    pairs = metadata.pair_images(tmp_path / n for n in names)
    got = {(t.name, v.name) for t, v in pairs}
    assert got == {("DJI_20240101120000_0001_T.JPG", "DJI_20240101120000_0001_W.JPG"),
                   ("DJI_0002_R.JPG", "DJI_0002_W.JPG"),
                   ("20210120_071203_R.jpg", "20210120_071203.jpg")}


def test_initial_intrinsics(shared_data):
    d = shared_data / "thermal"
    ir = read_info(d / "flir-sc660" / "IR_2412.jpg")
    k = ir["intrinsics"]
    # FLIR FieldOfView is horizontal: fx = (w/2) / tan(FOV/2)
    assert k["fx"] == pytest.approx(320 / np.tan(np.radians(ir["FieldOfView"]) / 2))
    assert (k["cx"], k["cy"]) == (319.5, 239.5) and k["source"] == "FieldOfView"
    h20t = read_info(d / "thermal-parser" / "DJI_H20T.jpg")["intrinsics"]
    # 35 mm-equivalent 58 mm over the 43.27 mm diagonal: DJI states a 40.6° diagonal FOV
    diag_fov = 2 * np.degrees(np.arctan(np.hypot(640, 512) / 2 / h20t["fx"]))
    assert diag_fov == pytest.approx(40.6, abs=0.5)
    # M30T: 1280×1024 JPEG, 640×512 ThermalData: intrinsics are those of the array
    m30t = read_info(d / "thermal-parser" / "M30T" / "DJI_0001_R.JPG")["intrinsics"]
    assert (m30t["width"], m30t["height"], m30t["cx"]) == (640, 512, 319.5)


def test_embedded_visible_photo(shared_data):
    from thermogis.thermal import read_visible

    d = shared_data / "thermal" / "thermal-parser"
    rgb = read_visible(d / "FLIR_T640.jpg")
    assert rgb.shape == (1944, 2592, 3) and rgb.dtype == np.uint8
    assert read_visible(d / "M3T" / "DJI_0001_R.JPG") is None
