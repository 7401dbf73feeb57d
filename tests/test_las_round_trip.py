"""Read → write of every shared LAS/LAZ/COPC sample keeps every dimension, VLR and EVLR.

The writer may re-express some records and add its own (cloud.py's docstring lists them); every
other record must come back byte for byte. New samples in shared/data/las are covered by the glob.
"""

import json
import warnings

import laspy
import numpy as np
import pytest

from conftest import SHARED_DATA
from test_cloud import fake_result
from thermogis.cloud import (
    NO_DATA,
    SCAN_ANGLE_STEP,
    THERMAL_DIMS,
    WAVEFORM_FORMATS,
    read_cloud,
    write_cloud,
)

SAMPLES = sorted(p.name for p in (SHARED_DATA / "las").glob("*.la[sz]")) or ["(no samples)"]
WAVE_DIMS = {"wavepacket_index", "wavepacket_offset", "wavepacket_size",
             "return_point_wave_location", "x_t", "y_t", "z_t"}


def _records(las):
    return ([("vlr", v) for v in las.vlrs] + [("evlr", v) for v in las.evlrs or []])


def _key(kind, v):
    desc = v.description.rstrip("\0") if isinstance(v.description, str) else v.description
    return kind, v.user_id.rstrip("\0"), v.record_id, desc, bytes(v.record_data_bytes())


def _descriptor(d):
    arr = lambda a: None if a is None else np.asarray(a).tolist()  # noqa: E731
    return d.name, d.dtype, d.description, arr(d.offsets), arr(d.scales), arr(d.no_data)


def _is_dropped(v):
    user = v.user_id.rstrip("\0")
    return user == "copc" or (user == "LASF_Spec" and (100 <= v.record_id <= 354
                                                       or v.record_id == 65535))


@pytest.mark.parametrize("name", SAMPLES)
def test_las_round_trip_keeps_every_dimension_vlr_and_evlr(shared_data, tmp_path, name):
    src = shared_data / "las" / name
    orig = laspy.read(src)
    fmt = orig.header.point_format.id
    cloud = read_cloud(src)
    result = fake_result(len(cloud), np.random.default_rng(0))
    out = tmp_path / ("out" + src.suffix)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        write_cloud(out, cloud, result, summary={"run": "test"})
    said = [str(w.message) for w in caught]
    back = laspy.read(out)
    assert str(back.header.version) == "1.4" and back.header.point_format.id == (
        8 if fmt in (8, 10) else 7)
    assert len(back.points) == len(orig.points)
    np.testing.assert_array_equal(back.header.scales, orig.header.scales)
    np.testing.assert_array_equal(back.header.offsets, orig.header.offsets)

    # Every dimension: equal, the scan angle re-expressed, waveform fields dropped with a word.
    for dim in orig.point_format.dimension_names:
        a = np.asarray(orig[dim])
        if dim == "scan_angle_rank":  # whole degrees → 0.006° steps
            np.testing.assert_array_equal(back.scan_angle, np.round(a / SCAN_ANGLE_STEP))
            assert np.abs(np.asarray(back.scan_angle) * SCAN_ANGLE_STEP - a).max() <= 0.003
        elif dim in WAVE_DIMS:
            assert fmt in WAVEFORM_FORMATS and dim not in back.point_format.dimension_names
        else:
            np.testing.assert_array_equal(np.asarray(back[dim]), a, err_msg=dim)
    if fmt in WAVEFORM_FORMATS:
        assert any("waveforms" in s and "not kept" in s and name in s for s in said), said
    assert not back.header.global_encoding.waveform_data_packets_internal
    assert not back.header.global_encoding.waveform_data_packets_external

    # Extra bytes: same descriptors (type, description, scale, offset, no_data), same values.
    ours = {n for n, _, _ in THERMAL_DIMS}
    back_eb = {d.name: d for d in back.point_format.extra_dimensions}
    for d in orig.point_format.extra_dimensions:
        assert _descriptor(back_eb[d.name]) == _descriptor(d)
    assert set(back_eb) == {d.name for d in orig.point_format.extra_dimensions} | ours

    # CRS: re-expressed as one WKT VLR of the same CRS; keys that resolve to no CRS stay.
    src_crs = orig.header.parse_crs()
    crs_records = [(k, v) for k, v in _records(back) if v.user_id == "LASF_Projection"]
    if src_crs is not None:
        assert [(k, v.record_id) for k, v in crs_records] == [("vlr", 2112)]
        assert back.header.parse_crs().equals(src_crs) and back.header.global_encoding.wkt
    else:
        assert sorted(_key(k, v) for k, v in crs_records) == sorted(
            _key(k, v) for k, v in _records(orig) if v.user_id == "LASF_Projection")

    # Every other record byte for byte; replaced, added and dropped ones precisely.
    back_keys = {_key(k, v) for k, v in _records(back)}
    replaced = {("LASF_Spec", 0), ("LASF_Spec", 3), ("LASF_Spec", 4)}
    kept = set()
    for kind, v in _records(orig):
        user = v.user_id.rstrip("\0")
        if user == "LASF_Projection" or (user, v.record_id) in replaced:
            continue
        if _is_dropped(v):  # (laspy cannot serialise a COPC info VLR: compare ids)
            assert (user, v.record_id) not in {k[1:3] for k in back_keys}
            assert any(("COPC" if user == "copc" else "waveforms") in s for s in said), said
            continue
        key = _key(kind, v)
        assert key in back_keys, key[:3]
        kept.add(key)
    added = {(k[1], k[2]) for k in back_keys - kept if k[1] != "LASF_Projection"}
    assert added == {("LASF_Spec", 0), ("LASF_Spec", 3)} | {("LASF_Spec", 4)}

    # Thermal extra bytes and the run summary (with what was dropped).
    seen = result.count > 0
    np.testing.assert_array_equal(back["thermal_count"], result.count.astype(np.uint16))
    np.testing.assert_allclose(back["thermal_mean"][seen], result.mean[seen])
    assert np.all(back["thermal_mean"][~seen] == NO_DATA)
    vlr = {(v.user_id, v.record_id): v for v in back.vlrs}
    summary = json.loads(vlr[("LASF_Spec", 3)].record_data.rstrip(b"\0"))
    assert summary["run"] == "test" and len(summary.get("dropped", [])) == len(said)
    assert vlr[("LASF_Spec", 0)].lookups[64] == "roof"


def test_legacy_scan_angle_rank_becomes_the_14_scan_angle(shared_data, tmp_path):
    # autzen.las (PDRF 1): the first ranks are -11, 13, 8, -2, 9 whole degrees; before the fix
    # the format 7 output held 0 on every point.
    write_cloud(tmp_path / "a.las", read_cloud(shared_data / "las" / "autzen.las"))
    back = laspy.read(tmp_path / "a.las")
    assert back.scan_angle[:5].tolist() == [-1833, 2167, 1333, -333, 1500]
    np.testing.assert_allclose(np.asarray(back.scan_angle[:5]) * 0.006,
                               [-11, 13, 8, -2, 9], atol=0.003)


def test_copc_input_writes_plain_laz_without_its_index(shared_data, tmp_path):
    # Before: "Writing COPC is not supported" from laspy, after the whole fusion.
    cloud = read_cloud(shared_data / "las" / "simple.copc.laz")
    with pytest.warns(UserWarning, match="COPC index .* not kept"):
        write_cloud(tmp_path / "a.laz", cloud)
    back = laspy.read(tmp_path / "a.laz")
    assert len(back.points) == 1065
    assert not any(v.user_id == "copc" for _, v in _records(back))
    np.testing.assert_array_equal(back.X, laspy.read(shared_data / "las" / "simple.copc.laz").X)


def test_writing_leaves_the_source_cloud_as_read(shared_data, tmp_path):
    cloud = read_cloud(shared_data / "las" / "simple1_4.las")
    before = [(v.user_id, v.record_id) for v in cloud.las.vlrs]
    eb_before = list(cloud.las.point_format.extra_dimension_names)
    write_cloud(tmp_path / "a.las", cloud, fake_result(len(cloud), np.random.default_rng(0)))
    write_cloud(tmp_path / "b.las", cloud, fake_result(len(cloud), np.random.default_rng(0)))
    assert [(v.user_id, v.record_id) for v in cloud.las.vlrs] == before
    assert list(cloud.las.point_format.extra_dimension_names) == eb_before
    assert (tmp_path / "a.las").read_bytes() == (tmp_path / "b.las").read_bytes()


def test_copc_input_fuses_and_writes_laz(shared_data, tmp_path):
    # simple.copc.laz's CRS pairs metres with NAVD88 ftUS heights, which fuse refuses
    # (test_units.py); here its horizontal CRS, EPSG:2991 (NAD83 / Oregon LCC (m)), is given.
    import tifffile

    from support.scene import look_at
    from thermogis.cameras import CameraSet, ImageEntry, Sensor
    from thermogis.fusion import fuse

    cloud = read_cloud(shared_data / "las" / "simple.copc.laz", crs="EPSG:2991")
    offset = np.floor(cloud.xyz.mean(axis=0))
    target = cloud.xyz.mean(axis=0) - offset
    R, t = look_at(target + [0.0, 0.0, 9000.0], target)  # the whole 3.4 × 4.6 km in view
    tifffile.imwrite(tmp_path / "0.tiff", np.full((64, 80), 12.5, np.float32))
    cams = CameraSet(sensors={"t": Sensor(80, 64, 100.0, 100.0, 39.5, 31.5)}, crs="EPSG:2991",
                     offset=offset, root=tmp_path,
                     images=[ImageEntry(id="0", sensor="t", path="0.tiff", R=R, t=t)])
    result = fuse(cloud, cams, max_distance=None, max_incidence=None)
    with pytest.warns(UserWarning, match="COPC index"):
        write_cloud(tmp_path / "fused.laz", cloud, result)
    back = laspy.read(tmp_path / "fused.laz")
    seen = np.asarray(back["thermal_count"]) > 0
    assert seen.sum() == 1065  # every point in view
    np.testing.assert_allclose(np.asarray(back["thermal_mean"])[seen], 12.5, atol=1e-5)
    assert back.header.parse_crs().to_epsg() == 2991


def test_replaced_crs_drops_the_stale_liblas_wkt_copy(shared_data, tmp_path):
    # autzen.las carries two liblas 2112 WKT copies of EPSG:2994; a CRS given by the caller
    # must not leave them behind naming the old CRS.
    cloud = read_cloud(shared_data / "las" / "autzen.las", crs="EPSG:2992")
    with pytest.warns(UserWarning, match="liblas 2112"):
        write_cloud(tmp_path / "a.las", cloud)
    back = laspy.read(tmp_path / "a.las")
    assert back.header.parse_crs().to_epsg() == 2992
    assert [(v.user_id, v.record_id) for _, v in _records(back)
            if v.record_id == 2112] == [("LASF_Projection", 2112)]
