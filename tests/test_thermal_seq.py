"""FLIR SEQ sequences: every frame converted, frames named in cameras.json, one index per file."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest
import tifffile
from click.testing import CliRunner

import thermogis
from thermogis.cameras import ImageEntry, read_cameras, write_cameras
from thermogis.cli import main
from thermogis.errors import FormatError, InputError
from thermogis.images import read_temperature
from thermogis.thermal import fff, read_info, read_seq, read_thermal, seq

# SampleSEQ.seq (1 234 232 bytes): frame 0 is 617 180 bytes (records from 0x140), frame 1
# 617 052 (records from 0xc0); the bytes "FFF\0" also occur by chance inside frame 0's pixels
FRAME0, FRAME1 = 617_180, 617_052


@pytest.fixture
def sample(shared_data, tmp_path):
    d = shared_data / "thermal" / "flir-sc660"
    src = tmp_path / "SampleSEQ.seq"
    shutil.copy(d / "SampleSEQ.seq", src)
    ref = np.fromfile(d / "SampleSEQ.expected_degC_f32le_2x480x640.raw", "<f4")
    return src, ref.reshape(2, 480, 640)


def test_two_frame_seq_converts_every_frame_not_only_the_first(sample, tmp_path):
    src, ref = sample
    out = tmp_path / "out"
    r = CliRunner().invoke(main, ["thermal", "convert", str(src), "--out", str(out),
                                  "--model", "thermimage", "--quiet"])
    assert r.exit_code == 0, r.output
    assert "wrote 2 image(s)" in r.output
    assert sorted(p.name for p in out.iterdir()) == [
        "SampleSEQ_f0000.json", "SampleSEQ_f0000.tiff",
        "SampleSEQ_f0001.json", "SampleSEQ_f0001.tiff"]
    times = []
    for k in range(2):
        a = tifffile.imread(out / f"SampleSEQ_f{k:04d}.tiff")
        assert a.dtype == np.float32 and a.shape == (480, 640)
        assert np.abs(a - ref[k]).max() < 1e-3
        side = json.loads((out / f"SampleSEQ_f{k:04d}.json").read_text())
        assert side["frame"] == k and side["meta"]["frame"] == k
        assert side["meta"]["frames"] == 2
        times.append(side["meta"]["summary"]["time"])
    # each frame keeps its own CameraInfo time stamp (0x384: Unix s, ms, time zone)
    assert times == ["2012-06-13T14:52:08.699-05:00", "2012-06-13T14:52:12.666-05:00"]
    assert np.abs(ref[0] - ref[1]).max() > 1.0          # the frames do differ


def test_info_says_how_many_frames(sample):
    src, _ = sample
    r = CliRunner().invoke(main, ["thermal", "info", str(src)])
    assert r.exit_code == 0, r.output
    head, row = r.output.strip().splitlines()
    assert head.split()[:4] == ["file", "format", "size", "frames"]
    assert row.split()[:4] == ["SampleSEQ.seq", "flir-seq", "640×480", "2"]
    assert read_info(src)["frames"] == 2


def test_multi_frame_seq_without_frame_is_an_error_not_its_first_frame(sample, shared_data):
    src, ref = sample
    with pytest.raises(InputError, match="sequence of 2 frames"):
        read_thermal(src)
    one = read_thermal(src, frame=1, model="thermimage")
    assert np.abs(one.celsius - ref[1]).max() < 1e-3
    assert one.meta["frame"] == 1 and one.meta["frames"] == 2
    for bad in (2, -1, True, 1.0):
        with pytest.raises(InputError, match="frame"):
            read_thermal(src, frame=bad)
    jpg = shared_data / "thermal" / "flir-sc660" / "IR_2412.jpg"
    np.testing.assert_array_equal(read_thermal(jpg, frame=0).celsius, read_thermal(jpg).celsius)
    with pytest.raises(InputError, match="single image"):
        read_thermal(jpg, frame=1)


FX, CX, CY = 800.0, 319.5, 239.5


def _two_frame_cameras(src, tmp_path):
    """cameras.json with one image per frame of ``src``, both at the origin looking along +z."""
    doc = {"format": "thermogis.cameras", "version": 1, "crs": None, "offset": [0, 0, 0],
           "sensors": {"thermal": {"width": 640, "height": 480, "fx": FX, "fy": FX,
                                   "cx": CX, "cy": CY}},
           "images": [{"id": f"f{k}", "sensor": "thermal", "path": src.name, "frame": k,
                       "R": np.eye(3).tolist(), "t": [0, 0, 0]} for k in range(2)]}
    path = tmp_path / "cameras.json"
    path.write_text(json.dumps(doc))
    return read_cameras(path)


def test_seq_frames_through_cameras_json_read_two_different_images(sample, tmp_path):
    src, ref = sample
    cams = _two_frame_cameras(src, tmp_path)
    assert [im.frame for im in cams.images] == [0, 1]
    direct = read_seq(src)                                  # the default ("flir") chain
    got = [read_temperature(cams.image_path(im), im.frame) for im in cams.images]
    for k in range(2):
        np.testing.assert_array_equal(got[k], direct[k].celsius)
        # the FLIR Tools chain differs from the Thermimage reference by < 0.05 °C at 1 m
        assert np.abs(got[k] - ref[k]).max() < 0.05
    assert np.abs(got[0] - got[1]).max() > 1.0
    # the frame survives a write / read round trip; a still image has no "frame" key
    cams.images.append(ImageEntry("still", "thermal", "x.jpg", np.eye(3), np.zeros(3)))
    write_cameras(tmp_path / "again.json", cams)
    again = json.loads((tmp_path / "again.json").read_text())["images"]
    assert [im.get("frame") for im in again] == [0, 1, None] and "frame" not in again[2]
    assert [im.frame for im in read_cameras(tmp_path / "again.json").images] == [0, 1, None]


def test_fuse_takes_two_frames_of_one_sequence(sample, tmp_path):
    src, _ = sample
    cams = _two_frame_cameras(src, tmp_path)
    # points on a plane 10 m ahead, each on a pixel centre: u = fx·x/z + cx
    u, v = (a.ravel() for a in np.meshgrid(np.arange(100, 540, 4), np.arange(100, 380, 4)))
    z = 10.0
    xyz = np.c_[(u - CX) / FX * z, (v - CY) / FX * z, np.full(u.size, z)]
    r = thermogis.fuse(thermogis.Cloud(xyz=xyz), cams)
    f0, f1 = (f.celsius[v, u].astype(np.float64) for f in read_seq(src))
    assert r.count.min() == r.count.max() == 2
    np.testing.assert_allclose(r.mean, (f0 + f1) / 2, atol=1e-5)
    np.testing.assert_allclose(r.sd, np.abs(f0 - f1) / 2, atol=1e-5)
    np.testing.assert_array_equal(r.min, np.minimum(f0, f1).astype(np.float32))


@pytest.mark.parametrize("bad", [-1, 1.5, True, "3"])
def test_cameras_json_rejects_a_frame_that_is_no_frame_number(tmp_path, bad):
    doc = {"format": "thermogis.cameras", "version": 1,
           "sensors": {"t": {"width": 4, "height": 4, "fx": 1.0, "fy": 1.0, "cx": 1.5,
                             "cy": 1.5}},
           "images": [{"id": "a", "sensor": "t", "path": "a.seq", "frame": bad,
                       "R": np.eye(3).tolist(), "t": [0, 0, 0]}]}
    (tmp_path / "c.json").write_text(json.dumps(doc))
    with pytest.raises(FormatError, match="frame must be a whole number"):
        read_cameras(tmp_path / "c.json")


def test_fuse_frame_beyond_the_sequence_is_a_one_line_error(sample, tmp_path):
    src, _ = sample
    with pytest.raises(InputError, match=r"frame 2 is not in the sequence of 2 frame\(s\)"):
        read_temperature(src, 2)


def test_seq_is_indexed_once_and_frames_read_alone(sample, tmp_path):
    src, ref = sample
    idx = seq.index(src)
    assert seq.index(src) is idx                             # cached: no second scan
    assert idx.offsets == (0, FRAME0) and idx.lengths == (FRAME0, FRAME1)
    # a parsed frame holds its own bytes, not the rest of the file (the old reader copied the
    # remainder for every frame: 30 s for frame 0 of a 200-frame file, now milliseconds)
    both = src.read_bytes()
    assert len(fff.parse_fff(both, start=0).data) == FRAME0
    assert len(fff.parse_fff(both, start=FRAME0).data) == FRAME1
    # frame 1 reads only its own bytes: damage frame 0's pixels, frame 1 is unchanged
    data = bytearray(src.read_bytes())
    data[FRAME0 - 1000:FRAME0] = b"\xff" * 1000
    hurt = tmp_path / "hurt.seq"
    hurt.write_bytes(bytes(data))
    one = read_thermal(hurt, frame=1, model="thermimage")
    assert np.abs(one.celsius - ref[1]).max() < 1e-3
    # a changed file is scanned again (size / modification time)
    src.write_bytes(src.read_bytes()[:FRAME0])
    assert len(seq.index(src)) == 1
    # a one-frame sequence needs no frame number
    assert np.abs(read_thermal(src, model="thermimage").celsius - ref[0]).max() < 1e-3


def test_seq_with_bytes_between_frames_keeps_both_frames(sample, tmp_path):
    src, ref = sample
    data = src.read_bytes()
    padded = tmp_path / "padded.seq"
    padded.write_bytes(data[:FRAME0] + b"\x00" * 100 + b"FFF" + data[FRAME0:])
    idx = seq.index(padded)
    assert idx.offsets == (0, FRAME0 + 103)
    frames = read_seq(padded, model="thermimage")
    assert [np.abs(f.celsius - r).max() < 1e-3 for f, r in zip(frames, ref, strict=True)] \
        == [True, True]


def test_truncated_seq_fails_before_any_frame_is_written(sample, tmp_path):
    src, _ = sample
    cut = tmp_path / "cut.seq"
    cut.write_bytes(src.read_bytes()[:-5000])
    out = tmp_path / "out"
    r = CliRunner().invoke(main, ["thermal", "convert", str(cut), "--out", str(out),
                                  "--quiet"])
    assert r.exit_code == 2 and r.output.count("\n") == 1
    assert r.output.startswith("error: ") and "frame 1 runs past the end" in r.output
    assert not out.exists() or not list(out.iterdir())


def test_csq_says_not_supported(shared_data):
    csq = shared_data / "thermal" / "flir-sc660" / "SampleCSQ.csq"
    for call in (read_info, read_thermal, read_temperature):
        with pytest.raises(FormatError, match="CSQ .* is not supported"):
            call(csq)


def test_frame_output_name_taken_by_another_input_is_refused(sample, shared_data, tmp_path):
    src, _ = sample
    other = tmp_path / "SampleSEQ_f0001.jpg"
    shutil.copy(shared_data / "thermal" / "flir-sc660" / "IR_2412.jpg", other)
    out = tmp_path / "out"
    r = CliRunner().invoke(main, ["thermal", "convert", str(src), str(other), "--out",
                                  str(out), "--quiet"])
    assert r.exit_code == 2 and r.output.count("\n") == 1
    assert "two inputs would both write SampleSEQ_f0001.tiff" in r.output
    assert not out.exists() or not list(out.iterdir())
