"""``thermogis convert`` / ``thermogis.convert_cloud``: round trips of the shared LAS samples,
the LAS 1.4 upgrade, reprojection against pyproj point by point, crop and thinning membership,
chunked = whole conversion with bounded memory, and the refusals."""

from __future__ import annotations

import math
import tracemalloc

import laspy
import numpy as np
import pyproj
import pytest
from click.testing import CliRunner

import thermogis
from thermogis.cli import main
from thermogis.conversion.crop import Polygons
from thermogis.errors import Cancelled, InputError, OutputError
from thermogis.ply import read_ply

SAMPLES = ["1_4_w_evlr.las", "1_4_w_evlr.laz", "append-bug.laz", "autzen.las",
           "autzen_geo_proj.las", "autzen_trim.laz", "extra.laz", "extrabytes.las",
           "file_with_both_wkt_and_geotiff_vlrs.las", "fullwave.laz", "plane.laz",
           "simple.copc.laz", "simple.las", "simple.laz", "simple1_1.las", "simple1_3.las",
           "simple1_4.las", "simple_with_page.copc.laz", "test1_4.las",
           "unregistered_extra_bytes.las", "vegetation_1_3.las"]  # all 21 LAS samples


def dims(las) -> dict[str, np.ndarray]:
    """Every dimension of a LasData (X/Y/Z raw) by name."""
    return {n: np.asarray(las[n]) for n in las.point_format.dimension_names}


def records(las) -> list[tuple]:
    return [(v.user_id, v.record_id, bytes(v.record_data_bytes()) if hasattr(v, "record_data_bytes")
             else None) for v in las.header.vlrs if v.user_id not in ("laszip encoded", "copc")
            and not (v.user_id == "LASF_Spec" and v.record_id in (3, 4))]  # 4: laspy's own


def evlrs(las) -> list[tuple]:
    return [(v.user_id, v.record_id) for v in (las.evlrs or [])]


@pytest.mark.parametrize("name", SAMPLES)
def test_las_laz_las_ply_ept_round_trip_keeps_every_dimension(shared_data, tmp_path, name):
    src = shared_data / "las" / name
    a = laspy.read(src)
    thermogis.convert_cloud(src, tmp_path / "a.laz")
    thermogis.convert_cloud(tmp_path / "a.laz", tmp_path / "b.las", chunk_size=4096)
    b = laspy.read(tmp_path / "b.las")
    assert b.header.version == a.header.version and b.point_format.id == a.point_format.id
    da, db = dims(a), dims(b)
    assert list(da) == list(db)
    for k in da:
        np.testing.assert_array_equal(da[k], db[k], err_msg=k)
    np.testing.assert_array_equal(b.header.scales, a.header.scales)
    np.testing.assert_array_equal(b.header.offsets, a.header.offsets)
    kept = [r for r in records(a) if r[0] != "copc"]
    assert records(b) == kept
    assert evlrs(b) == [e for e in evlrs(a) if e[0] != "copc"]
    crs_a = thermogis.conversion.formats.las_crs(a.header)
    crs_b = thermogis.conversion.formats.las_crs(b.header)
    assert (crs_a is None and crs_b is None) or crs_a.equals(crs_b)
    # PLY: every dimension as a property, values equal (x, y, z in CRS units)
    thermogis.convert_cloud(tmp_path / "b.las", tmp_path / "c.ply")
    v, _ = read_ply(tmp_path / "c.ply")
    for axis in "xyz":
        np.testing.assert_allclose(v[axis], np.asarray(b[axis]), rtol=0, atol=1e-9)
    for info in b.point_format.dimensions:
        if info.name in ("X", "Y", "Z"):
            continue
        values = np.asarray(b[info.name])
        if values.ndim == 1:
            np.testing.assert_array_equal(v[info.name], values, err_msg=info.name)
        else:
            for k in range(values.shape[1]):
                np.testing.assert_array_equal(v[f"{info.name}_{k}"], values[:, k])
    # and back: the CRS travels in the PLY header's "comment crs" line
    thermogis.convert_cloud(tmp_path / "c.ply", tmp_path / "e.laz")
    e = laspy.read(tmp_path / "e.laz")
    np.testing.assert_allclose(e.x, b.x, atol=0.0005 + 1e-9)
    crs_e = thermogis.conversion.formats.las_crs(e.header)
    assert (crs_b is None) == (crs_e is None) and (crs_b is None or crs_b.equals(crs_e))
    # EPT and back: the same points (tile order), every standard dimension and extra byte
    thermogis.convert_cloud(tmp_path / "b.las", tmp_path / "ept")
    thermogis.convert_cloud(tmp_path / "ept", tmp_path / "d.las", chunk_size=3000)
    d = laspy.read(tmp_path / "d.las")
    order_b = np.lexsort((b.Z, b.Y, b.X, np.asarray(b.gps_time) if "gps_time" in da else b.Z))
    order_d = np.lexsort((d.Z, d.Y, d.X, np.asarray(d.gps_time) if "gps_time" in da else d.Z))
    assert len(d.points) == len(b.points)
    for k in da:
        if k == "scan_angle_rank":
            np.testing.assert_array_equal(np.round(d.scan_angle * 0.006)[order_d],
                                          db[k][order_b])
        elif k in {n for n in d.point_format.dimension_names}:
            np.testing.assert_array_equal(np.asarray(d[k])[order_d], db[k][order_b], err_msg=k)
        elif f"{k}_extra" in {n for n in d.point_format.dimension_names}:
            # an extra byte named like an EPT dimension ("Intensity"): renamed by write_ept
            np.testing.assert_array_equal(np.asarray(d[f"{k}_extra"])[order_d], db[k][order_b])
        else:
            assert db[k].ndim == 2, k  # array extra bytes come back one per element
    crs_d = thermogis.conversion.formats.las_crs(d.header)
    assert (crs_b is None) == (crs_d is None) and (crs_b is None or crs_b.equals(crs_d))


def test_las_12_upgrade_to_14_keeps_every_dimension_and_vlr(shared_data, tmp_path):
    src = shared_data / "las" / "autzen_trim.laz"
    a = laspy.read(src)
    s = thermogis.convert_cloud(src, tmp_path / "a14.laz", las_version="1.4", chunk_size=25_000)
    assert s.chunks == math.ceil(110_000 / 25_000)
    b = laspy.read(tmp_path / "a14.laz")
    assert str(b.header.version) == "1.4" and b.point_format.id == 7 and a.point_format.id == 3
    for k in dims(a):
        if k == "scan_angle_rank":
            np.testing.assert_allclose(b.scan_angle * 0.006, a.scan_angle_rank, atol=0.0031)
        else:
            np.testing.assert_array_equal(np.asarray(b[k]), np.asarray(a[k]), err_msg=k)
    assert b.header.global_encoding.wkt
    assert b.header.parse_crs().equals(a.header.parse_crs(prefer_wkt=True))
    assert any("scan_angle" in n for n in s.notes)
    # the run summary VLR says what was done
    import json

    text = next(v for v in b.header.vlrs if v.user_id == "LASF_Spec" and v.record_id == 3)
    summary = json.loads(bytes(text.record_data).rstrip(b"\0"))
    assert summary["step"] == "convert" and summary["las_version"] == "1.4"


@pytest.mark.parametrize("upgrade", [None, "1.4"])
@pytest.mark.parametrize("suffix", [".las", ".laz"])
def test_internal_waveform_packets_are_kept_and_pointed_at(shared_data, tmp_path, upgrade,
                                                           suffix):
    src = shared_data / "las" / "simple1_3.las"  # LAS 1.3 format 4, packets after the points
    raw = src.read_bytes()
    a = laspy.read(src)
    start = a.header.start_of_waveform_data_packet_record
    packets = raw[start + 60:]  # after the 60-byte record header
    assert len(packets) == 100
    out = tmp_path / f"w{suffix}"
    thermogis.convert_cloud(src, out, las_version=upgrade)
    thermogis.convert_cloud(out, tmp_path / f"again{suffix}")  # and once more, as it is
    for path in (out, tmp_path / f"again{suffix}"):
        b = laspy.read(path)
        assert b.point_format.id == (9 if upgrade else 4)
        assert b.header.global_encoding.waveform_data_packets_internal
        at = b.header.start_of_waveform_data_packet_record
        data = path.read_bytes()
        assert int.from_bytes(data[at + 18:at + 20], "little") == 65535
        assert data[at + 60:at + 160] == packets
        for k in ("wavepacket_index", "wavepacket_offset", "wavepacket_size",
                  "return_point_wave_location", "x_t", "y_t", "z_t"):
            np.testing.assert_array_equal(np.asarray(b[k]), np.asarray(a[k]), err_msg=k)


def test_reprojection_matches_pyproj_point_by_point(shared_data, tmp_path):
    src = shared_data / "las" / "autzen_trim.laz"
    a = laspy.read(src)
    s = thermogis.convert_cloud(src, tmp_path / "utm.laz", reproject="EPSG:32610",
                                chunk_size=30_000)
    b = laspy.read(tmp_path / "utm.laz")
    tr = pyproj.Transformer.from_crs(a.header.parse_crs(prefer_wkt=True), "EPSG:32610",
                                     always_xy=True)
    x, y = tr.transform(np.asarray(a.x), np.asarray(a.y))
    scale = b.header.scales
    assert scale[0] == 0.001  # 0.01 ft → the power of ten below 3.048 mm
    np.testing.assert_allclose(b.x, x, atol=scale[0] / 2 + 1e-9)
    np.testing.assert_allclose(b.y, y, atol=scale[1] / 2 + 1e-9)
    np.testing.assert_array_equal(b.Z, a.Z)  # heights kept (the target has none)
    assert b.header.parse_crs().to_epsg() == 32610 and s.crs == "WGS 84 / UTM zone 10N"
    # from EPT and from PLY (headers built from their bounds): the same reprojected points
    for other in ("ept", "a.ply"):
        thermogis.convert_cloud(src, tmp_path / other)
        thermogis.convert_cloud(tmp_path / other, tmp_path / f"{other}.las",
                                reproject="EPSG:32610")
        o = laspy.read(tmp_path / f"{other}.las")
        np.testing.assert_allclose(np.sort(o.x), np.sort(x), atol=0.0005 + 1e-9)
    # a header without bounds (some writers leave them zero): offsets from the first points
    zeroed = tmp_path / "zeroed.las"
    z = laspy.read(src)
    z.write(zeroed)
    data = bytearray(zeroed.read_bytes())
    data[179:227] = bytes(48)  # LAS 1.2 header: max x, min x, max y, min y, max z, min z
    zeroed.write_bytes(bytes(data))
    s = thermogis.convert_cloud(zeroed, tmp_path / "zeroed_utm.las", reproject="EPSG:32610",
                                chunk_size=30_000)
    assert "has no bounds" in s.notes[-1]
    np.testing.assert_allclose(laspy.read(tmp_path / "zeroed_utm.las").x, x, atol=0.0005 + 1e-9)
    # UTM → UTM (zone 10 → 11): again pyproj's numbers
    thermogis.convert_cloud(tmp_path / "utm.laz", tmp_path / "utm11.las", reproject="EPSG:32611")
    c = laspy.read(tmp_path / "utm11.las")
    x2, y2 = pyproj.Transformer.from_crs(32610, 32611, always_xy=True).transform(b.x, b.y)
    np.testing.assert_allclose(c.x, x2, atol=0.0005 + 1e-9)
    np.testing.assert_allclose(c.y, y2, atol=0.0005 + 1e-9)


def test_vertical_unit_conversion_and_missing_grid_refusals(shared_data, tmp_path):
    src = shared_data / "las" / "simple.copc.laz"  # Oregon LCC (m) + NAVD88 height (ftUS)
    a = laspy.read(src)
    target = "EPSG:2991+5703"  # the same horizontal CRS + NAVD88 height in metres
    thermogis.convert_cloud(src, tmp_path / "m.laz", reproject=target)
    b = laspy.read(tmp_path / "m.laz")
    _, _, z = pyproj.Transformer.from_crs(a.header.parse_crs(prefer_wkt=True), target,
                                          always_xy=True).transform(a.x, a.y, a.z)
    np.testing.assert_allclose(b.z, z, atol=b.header.scales[2] / 2 + 1e-9)
    np.testing.assert_allclose(b.z, np.asarray(a.z) * 1200 / 3937, atol=0.001)
    # ellipsoidal → EGM96 needs us_nga_egm96_15.tif, which is not installed here
    ell = tmp_path / "ell.las"
    thermogis.convert_cloud(shared_data / "las" / "simple.las", ell, crs="EPSG:4979")
    with pytest.raises(InputError, match="us_nga_egm96_15.tif"):
        thermogis.convert_cloud(ell, tmp_path / "egm.las", reproject="EPSG:4326+5773")
    # NAD83 (Oregon GIC ft) → WGS 84 UTM: the best operation needs the HARN grid us_noaa_WO.tif
    with pytest.raises(InputError, match="us_noaa_WO.tif"):
        thermogis.convert_cloud(shared_data / "las" / "simple.las", tmp_path / "u.las",
                                crs="EPSG:2992", reproject="EPSG:32610")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ell.las", "m.laz"]


def test_assigning_and_repairing_a_crs(shared_data, tmp_path):
    plane = shared_data / "las" / "plane.laz"  # GeoKeys that resolve to no CRS
    s = thermogis.convert_cloud(plane, tmp_path / "p.laz", crs="EPSG:25832")
    assert laspy.read(tmp_path / "p.laz").header.parse_crs().to_epsg() == 25832
    assert s.notes == ["the CRS 'ETRS89 / UTM zone 32N' is assigned (the input had none)"]
    s = thermogis.convert_cloud(tmp_path / "p.laz", tmp_path / "q.laz", crs="EPSG:25833")
    q = laspy.read(tmp_path / "q.laz")
    assert q.header.parse_crs().to_epsg() == 25833
    np.testing.assert_array_equal(q.X, laspy.read(plane).X)  # coordinates unchanged
    assert "is replaced by 'ETRS89 / UTM zone 33N'" in s.notes[0]


def test_crop_box_and_polygon_membership_is_exact(shared_data, tmp_path):
    import pyogrio
    from matplotlib.path import Path as MplPath

    src = shared_data / "las" / "autzen_trim.laz"
    a = laspy.read(src)
    ft = 0.3048
    x, y = np.asarray(a.x), np.asarray(a.y)
    (x0, x1), (y0, y1) = np.percentile(x, [20, 70]), np.percentile(y, [30, 80])
    box_m = (x0 * ft, y0 * ft, x1 * ft, y1 * ft)  # metres, as the CLI takes them
    thermogis.convert_cloud(src, tmp_path / "box.las", crop=(box_m[0], box_m[1], box_m[2],
                                                             box_m[3]))
    got = laspy.read(tmp_path / "box.las")
    # the box in feet: each corner divided by 0.3048 m/ft
    bx = np.array(box_m) / ft
    want = (x >= bx[0]) & (x <= bx[2]) & (y >= bx[1]) & (y <= bx[3])
    np.testing.assert_array_equal(got.X, a.X[want])
    assert 0 < want.sum() < len(x)
    # a triangle with a square hole, in EPSG:4326 (lon/lat): reprojected into the cloud's CRS
    crs = a.header.parse_crs(prefer_wkt=True)
    cx, cy = np.median(x), np.median(y)
    r = 0.3 * (x.max() - x.min())
    outer = np.array([[cx - r, cy - r], [cx + r, cy - r], [cx, cy + r], [cx - r, cy - r]])
    hole = np.array([[cx - r / 5, cy - r / 5], [cx - r / 5, cy + r / 5], [cx + r / 5, cy + r / 5],
                     [cx + r / 5, cy - r / 5], [cx - r / 5, cy - r / 5]])
    to_ll = pyproj.Transformer.from_crs(crs, 4326, always_xy=True)
    rings_ll = [np.column_stack(to_ll.transform(ring[:, 0], ring[:, 1])) for ring in (outer, hole)]
    wkb = b"\x01" + (3).to_bytes(4, "little") + (2).to_bytes(4, "little")
    for ring in rings_ll:
        wkb += len(ring).to_bytes(4, "little") + ring.astype("<f8").tobytes()
    gpkg = tmp_path / "area.gpkg"
    pyogrio.raw.write(gpkg, np.array([wkb], dtype=object), [], [], geometry_type="Polygon",
                      crs="EPSG:4326", driver="GPKG")
    thermogis.convert_cloud(src, tmp_path / "poly.laz", crop_polygon=gpkg)
    got = laspy.read(tmp_path / "poly.laz")
    back = pyproj.Transformer.from_crs(4326, crs, always_xy=True)
    o, h = (np.column_stack(back.transform(r_[:, 0], r_[:, 1])) for r_ in rings_ll)
    pts = np.column_stack([x, y])
    want = MplPath(o).contains_points(pts) & ~MplPath(h).contains_points(pts)
    np.testing.assert_array_equal(got.X, a.X[want])
    assert want.sum() > 1000
    # a polygon in a CRS when the cloud has none: no way to reproject
    with pytest.raises(InputError, match="the cloud has no CRS"):
        thermogis.convert_cloud(shared_data / "las" / "plane.laz", tmp_path / "x.laz",
                                crop_polygon=gpkg)


def test_thinning_keeps_at_most_one_real_point_per_cell_and_chunking_changes_nothing(
        shared_data, tmp_path):
    src = shared_data / "las" / "autzen_trim.laz"
    a = laspy.read(src)
    spacing_m = 3.0
    whole = thermogis.convert_cloud(src, tmp_path / "t1.las", thin=spacing_m)
    chunked = thermogis.convert_cloud(src, tmp_path / "t2.las", thin=spacing_m, chunk_size=7777)
    assert chunked.chunks == math.ceil(110_000 / 7777) and whole.chunks == 1
    t1, t2 = laspy.read(tmp_path / "t1.las"), laspy.read(tmp_path / "t2.las")
    for k in dims(t1):
        np.testing.assert_array_equal(np.asarray(t1[k]), np.asarray(t2[k]))
    s = spacing_m / 0.3048  # feet
    xyz = np.column_stack([t1.x, t1.y, t1.z])
    cells = np.floor(xyz / s).astype(np.int64)
    assert len(np.unique(cells, axis=0)) == len(xyz)  # ≤ 1 point per cell
    all_cells = np.unique(np.floor(np.column_stack([a.x, a.y, a.z]) / s).astype(np.int64), axis=0)
    assert len(xyz) == len(all_cells)  # one per occupied cell
    # every kept point is an input point, the first of its cell in file order
    key = a.X.astype(np.int64) * 10**12 + a.Y.astype(np.int64) * 10**6 + a.Z
    kept = t1.X.astype(np.int64) * 10**12 + t1.Y.astype(np.int64) * 10**6 + t1.Z
    assert np.isin(kept, key).all()
    a_cells = np.floor(np.column_stack([a.x, a.y, a.z]) / s).astype(np.int64)
    _, first = np.unique(a_cells, axis=0, return_index=True)
    np.testing.assert_array_equal(np.sort(kept), np.sort(key[first]))


def test_chunked_conversion_streams_with_bounded_memory(tmp_path):
    n = 600_000
    header = laspy.LasHeader(point_format=3, version="1.2")
    header.scales = np.array([0.01, 0.01, 0.01])
    header.offsets = np.array([500_000.0, 5_400_000.0, 0.0])
    header.add_crs(pyproj.CRS.from_epsg(32632))
    rng = np.random.default_rng(1)
    las = laspy.LasData(header)
    las.x = 500_000 + rng.uniform(0, 1000, n)
    las.y = 5_400_000 + rng.uniform(0, 1000, n)
    las.z = rng.uniform(0, 50, n)
    las.intensity = rng.integers(0, 65535, n)
    src = tmp_path / "big.las"
    las.write(src)
    size = src.stat().st_size
    del las
    seen = []
    tracemalloc.start()
    try:
        s = thermogis.convert_cloud(src, tmp_path / "out.las", reproject="EPSG:32633",
                                    las_version="1.4", chunk_size=20_000,
                                    progress=lambda f, m: seen.append(f))
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert s.chunks == 30 and s.points_out == n
    assert peak < size / 4, (peak, size)  # ~2 MB of chunks against a 20 MB file
    assert seen[-1] == 1.0 and len(seen) >= 30
    whole = thermogis.convert_cloud(src, tmp_path / "whole.las", reproject="EPSG:32633",
                                    las_version="1.4")
    a, b = laspy.read(tmp_path / "out.las"), laspy.read(tmp_path / "whole.las")
    assert whole.chunks == 1
    for k in dims(a):
        np.testing.assert_array_equal(np.asarray(a[k]), np.asarray(b[k]))


def test_cancelled_conversion_leaves_nothing(shared_data, tmp_path):
    with pytest.raises(Cancelled):
        thermogis.convert_cloud(shared_data / "las" / "autzen_trim.laz", tmp_path / "a.laz",
                                chunk_size=10_000, progress=lambda f, m: f < 0.5)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("argv, expected", [
    (["{src}", "{tmp}/a.laz", "--crs", "EPSG:999999"], "unknown CRS 'EPSG:999999'"),
    (["{src}", "{tmp}/a.laz", "--reproject", "EPSG:999999"], "unknown CRS 'EPSG:999999'"),
    (["{src}", "{tmp}/a.laz", "--crop", "10,0,0,10"], "--crop: 10,0,0,10 is inverted"),
    (["{src}", "{tmp}/a.laz", "--crop", "1,2,3"], "--crop: '1,2,3' is not four numbers"),
    (["{src}", "{tmp}/a.xyz"], "a.xyz: unknown output extension '.xyz'"),
    (["{src}", "{tmp}/a.copc.laz"], "writing COPC is not supported"),
    (["{src}", "{src}"], "the output is an input"),
    (["{src}", "{tmp}/a.laz", "--thin", "0"], "--thin: 0.0 is not a positive number"),
    (["{src}", "{tmp}/a.laz", "--reproject", "EPSG:4326+5773"], "has heights but"),
    (["{tmp}/none.laz", "{tmp}/a.laz"], "none.laz: no such file"),
    (["{plane}", "{tmp}/a.laz", "--reproject", "EPSG:32610"], "has no CRS to reproject from"),
    (["{src}", "{tmp}/a.laz", "--crop-polygon", "{tmp}/p.gpkg", "--crop", "0,0,1,1"],
     "not both"),
    (["{geo}", "{tmp}/a.laz", "--thin", "1"], "is geographic (degrees)"),
    (["{src}", "{tmp}/a.laz", "--las-version", "1.3"], "--las-version: '1.3' is not '1.4'"),
])
def test_bad_conversions_are_one_line_and_leave_nothing(shared_data, tmp_path, argv, expected):
    src = shared_data / "las" / "autzen_trim.laz"
    fill = {"src": str(src), "tmp": str(tmp_path), "plane": str(shared_data / "las" / "plane.laz"),
            "geo": str(shared_data / "las" / "simple1_4.las")}  # EPSG:4326
    r = CliRunner().invoke(main, ["convert"] + [a.format(**fill) for a in argv])
    lines = [ln for ln in r.output.splitlines() if ln.strip()]
    assert r.exit_code == 2 and len(lines) == 1 and lines[0].startswith("error: "), r.output
    assert expected in lines[0] and " — " in lines[0], lines[0]
    assert list(tmp_path.iterdir()) == []


def test_polygon_without_crs_for_a_cloud_with_one_is_refused(shared_data, tmp_path):
    ring = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 0.0]])
    with pytest.raises(InputError, match="the polygon layer has no CRS"):
        thermogis.convert_cloud(shared_data / "las" / "autzen_trim.laz", tmp_path / "a.laz",
                                crop_polygon=Polygons([ring], None, tmp_path / "p.gpkg"))
    assert list(tmp_path.iterdir()) == []


def test_existing_output_needs_overwrite(shared_data, tmp_path):
    out = tmp_path / "a.laz"
    out.write_bytes(b"old")
    src = str(shared_data / "las" / "simple.las")
    r = CliRunner().invoke(main, ["convert", src, str(out), "--quiet"])
    assert r.exit_code == 2 and "already exists" in r.output and out.read_bytes() == b"old"
    r = CliRunner().invoke(main, ["convert", src, str(out), "--quiet", "--overwrite"])
    assert r.exit_code == 0, r.output
    assert len(laspy.read(out).points) == len(laspy.read(src).points)
    with pytest.raises(OutputError, match="already exists"):
        thermogis.convert_cloud(src, out)


def _square_gpkg(path, crs, x0, y0, side, geometry_type="Polygon", driver="GPKG"):
    """A one-feature polygon layer: the square (x0, y0)–(x0 + side, y0 + side)."""
    import pyogrio

    ring = np.array([[x0, y0], [x0 + side, y0], [x0 + side, y0 + side], [x0, y0 + side],
                     [x0, y0]], dtype="<f8")
    wkb = b"\x01" + (3).to_bytes(4, "little") + (1).to_bytes(4, "little")
    wkb += len(ring).to_bytes(4, "little") + ring.tobytes()
    pyogrio.raw.write(path, np.array([wkb], dtype=object), [], [], geometry_type=geometry_type,
                      crs=crs, driver=driver)
    return path


def test_crop_polygon_from_a_shapefile_and_the_cli_refusals(shared_data, tmp_path):
    src = shared_data / "las" / "autzen_trim.laz"
    a = laspy.read(src)
    crs = a.header.parse_crs(prefer_wkt=True)
    # half a quantum (0.01 ft) off the data: no point lies on an edge
    x0, y0 = np.percentile(a.x, 40) + 0.005, np.percentile(a.y, 40) + 0.005
    shp = _square_gpkg(tmp_path / "sq.shp", crs.to_wkt(), x0, y0, 300.0,
                       driver="ESRI Shapefile")
    r = CliRunner().invoke(main, ["convert", str(src), str(tmp_path / "sq.laz"),
                                  "--crop-polygon", str(shp), "--quiet"])
    assert r.exit_code == 0, r.output
    got = laspy.read(tmp_path / "sq.laz")
    want = (a.x > x0) & (a.x < x0 + 300) & (a.y > y0) & (a.y < y0 + 300)
    np.testing.assert_array_equal(got.X, a.X[want])
    outs = sorted(p.name for p in tmp_path.iterdir())
    # a cloud without a CRS and a layer with one: nothing to reproject with
    gpkg = _square_gpkg(tmp_path / "sq.gpkg", "EPSG:25832", 0, 0, 10)
    cases = [
        ([str(shared_data / "las" / "plane.laz"), "x.laz", "--crop-polygon", str(gpkg)],
         f"{gpkg}: the polygons are in 'ETRS89 / UTM zone 32N' but the cloud has no CRS"),
        ([str(src), "x.laz", "--crop-polygon", str(tmp_path / "none.gpkg")],
         "none.gpkg: no such file"),
        ([str(src), "x.laz", "--crop-polygon", str(tmp_path / "sq.laz")],
         "sq.laz: unknown polygon format '.laz'"),
    ]
    for argv, expected in cases:
        argv[1] = str(tmp_path / argv[1])
        r = CliRunner().invoke(main, ["convert", *argv, "--quiet"])
        lines = [ln for ln in r.output.splitlines() if ln.strip()]
        assert r.exit_code == 2 and len(lines) == 1, r.output
        assert expected in lines[0] and " — " in lines[0], lines[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(outs + ["sq.gpkg"])


def test_missing_pyogrio_is_one_line(shared_data, tmp_path, monkeypatch):
    import sys

    gpkg = _square_gpkg(tmp_path / "sq.gpkg", "EPSG:25832", 0, 0, 10)
    monkeypatch.setitem(sys.modules, "pyogrio", None)
    r = CliRunner().invoke(main, ["convert", str(shared_data / "las" / "simple.las"),
                                  str(tmp_path / "x.laz"), "--crop-polygon", str(gpkg)])
    assert r.exit_code == 2 and r.output.strip() == (
        f"error: {gpkg}: reading polygon layers needs pyogrio — pip install "
        "'thermogis[vector]' (or pip install pyogrio)"), r.output


def test_compound_to_projected_keeps_heights_in_their_vertical_crs(shared_data, tmp_path):
    src = shared_data / "las" / "simple.copc.laz"  # Oregon LCC (m) + NAVD88 height (ftUS)
    a = laspy.read(src)
    s = thermogis.convert_cloud(src, tmp_path / "utm.laz", reproject="EPSG:26910")
    b = laspy.read(tmp_path / "utm.laz")
    written = b.header.parse_crs()
    assert written.is_compound and written.sub_crs_list[0].to_epsg() == 26910
    assert written.sub_crs_list[1].name == "NAVD88 height (ftUS)"
    np.testing.assert_allclose(b.z, a.z, atol=b.header.scales[2] / 2 + 1e-9)
    x, _ = pyproj.Transformer.from_crs(a.header.parse_crs(prefer_wkt=True).sub_crs_list[0],
                                       26910, always_xy=True).transform(a.x, a.y)
    np.testing.assert_allclose(b.x, x, atol=b.header.scales[0] / 2 + 1e-9)
    assert any("heights are kept in 'NAVD88 height (ftUS)'" in n for n in s.notes)
    # EPT in, EPT out into its own folder: refused
    thermogis.convert_cloud(src, tmp_path / "ept")
    with pytest.raises(OutputError, match="the output is an input"):
        thermogis.convert_cloud(tmp_path / "ept", tmp_path / "ept" / "ept.json")


@pytest.mark.parametrize("out", ["exists.laz", "no/such/dir/a.laz", "a.copc.laz", "a.xyz"])
def test_output_is_checked_before_the_input_is_opened(shared_data, tmp_path, monkeypatch, out):
    import thermogis.conversion as conversion

    def no_reading(path):
        raise AssertionError("the input was opened before the output was checked")

    monkeypatch.setattr(conversion, "open_source", no_reading)
    (tmp_path / "exists.laz").write_bytes(b"old")
    with pytest.raises(OutputError):
        thermogis.convert_cloud(shared_data / "las" / "simple.las", tmp_path / out)
    assert (tmp_path / "exists.laz").read_bytes() == b"old"
