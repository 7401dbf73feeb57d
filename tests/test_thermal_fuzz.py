"""Bad input never crashes: truncations and byte flips of real samples give a ThermogisError.

Hypothesis drives a few hundred cases here; ``benchmarks/bench_thermal.py --fuzz 10000`` runs
the long version. Flips land in the part of the file before the JPEG scan data (the EXIF,
XMP and radiometric segments), where a reader can go wrong.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from thermogis.errors import ThermogisError
from thermogis.thermal import read_thermal

SAMPLES = ["flir-e40bx/test_image.jpg", "thermal-parser/FLIR_AX8.jpg",
           "thermal-parser/FLIR.jpg", "flir-tools/images/IR_moving_car.jpg",
           "flir-tools/images/200_deg_neutral.jpg", "thermal-parser/M3T/DJI_0001_R.JPG"]
ROOT = Path(os.environ.get("THERMOGIS_TEST_DATA")
            or Path(__file__).resolve().parents[2] / "shared" / "data") / "thermal"


def header_end(data: bytes) -> int:
    """Offset of the JPEG SOS marker (flips beyond it only touch the preview picture)."""
    i = data.find(b"\xff\xda")
    return len(data) if i < 0 else i + 2


_CACHE: dict[str, bytes] = {}


def sample(name: str) -> bytes:
    if name not in _CACHE:
        _CACHE[name] = (ROOT / name).read_bytes()
    return _CACHE[name]


def check(data: bytes, suffix: str = ".jpg") -> None:
    fd, tmp = tempfile.mkstemp(suffix=suffix)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        try:
            im = read_thermal(tmp)
        except ThermogisError as e:
            assert tmp in str(e)          # names the file
            return
        assert im.celsius.ndim == 2 and im.celsius.dtype == np.float32
    finally:
        os.unlink(tmp)


@pytest.fixture(scope="module", autouse=True)
def _need_data(shared_data):
    return shared_data


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(name=st.sampled_from(SAMPLES), cut=st.floats(0.0, 1.0))
def test_truncated(name, cut):
    data = sample(name)
    n = int(cut * header_end(data) * 1.02)
    check(data[:min(n, len(data) - 1)])


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(name=st.sampled_from(SAMPLES), flips=st.lists(
    st.tuples(st.floats(0.0, 1.0, exclude_max=True), st.integers(1, 255)),
    min_size=1, max_size=8))
def test_byte_flips(name, flips):
    data = bytearray(sample(name))
    end = header_end(bytes(data))
    for where, xor in flips:
        data[int(where * end)] ^= xor
    check(bytes(data))


def test_no_radiometric_data(shared_data):
    rgb = shared_data / "sfm" / "opensfm-berlin" / "images" / "01.jpg"
    with pytest.raises(ThermogisError, match="no FLIR FFF or DJI ThermalData"):
        read_thermal(rgb)


def test_not_a_jpeg_and_empty():
    for blob in (b"", b"GIF89a" + b"\0" * 100, b"\xff\xd8\xff\xe1\x00"):
        with pytest.raises(ThermogisError):
            check_raise(blob)


def check_raise(data: bytes) -> None:
    fd, tmp = tempfile.mkstemp(suffix=".jpg")
    with os.fdopen(fd, "wb") as f:
        f.write(data)
    try:
        read_thermal(tmp)
    finally:
        os.unlink(tmp)
