"""Point-cloud I/O: PLY, thermal extra bytes, CRS, errors (round trips of real LAS files:
test_las_round_trip.py)."""

import copy

import laspy
import numpy as np
import pyproj
import pytest

from thermogis.cloud import Cloud, read_cloud, read_mesh, write_cloud
from thermogis.errors import FormatError, InputError, OutputError
from thermogis.fusion import FusionResult
from thermogis.ply import write_ply


def fake_result(n, rng):
    count = rng.integers(0, 5, n).astype(np.uint32)
    seen = count > 0
    f = lambda a: np.where(seen, a, np.nan).astype(np.float32)  # noqa: E731
    mean = f(rng.normal(5, 2, n))
    return FusionResult(mean=mean, sd=f(rng.uniform(0, 1, n)), count=count, min=mean - 1,
                        max=mean + 1, angle=f(rng.uniform(0, 80, n)), range=f(rng.uniform(30, 90, n)),
                        sav=0.5, emd=0.4, method="zbuffer", max_distance=0.3)


def test_extra_bytes_descriptor_has_no_data(tmp_path):
    rng = np.random.default_rng(1)
    cloud = Cloud(xyz=rng.uniform(0, 100, (50, 3)) + [456000, 5428000, 100],
                  crs=pyproj.CRS.from_epsg(25832))
    write_cloud(tmp_path / "a.las", cloud, fake_result(50, rng))
    las = laspy.read(tmp_path / "a.las")
    eb = {d.name: d for d in las.point_format.extra_dimensions}
    assert eb["thermal_mean"].dtype == np.float32 and eb["thermal_count"].dtype == np.uint16
    assert las.header.scales.tolist() == [0.001, 0.001, 0.001]
    np.testing.assert_allclose(np.column_stack([las.x, las.y, las.z]), cloud.xyz, atol=5e-4)
    assert las.header.parse_crs().to_epsg() == 25832


def test_refuses_to_overwrite_the_input_and_writes_nothing_partial(shared_data, tmp_path):
    import shutil

    src = tmp_path / "in.laz"
    shutil.copy(shared_data / "las" / "autzen_trim.laz", src)
    before = src.read_bytes()
    cloud = read_cloud(src)
    with pytest.raises(OutputError, match="the output is an input"):
        write_cloud(src, cloud)
    assert src.read_bytes() == before
    with pytest.raises(ValueError):
        write_cloud(tmp_path / "out.laz", cloud, fake_result(3, np.random.default_rng(0)))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["in.laz"]


def test_ply_cloud_and_mesh(tmp_path):
    rng = np.random.default_rng(2)
    xyz = rng.uniform(0, 10, (100, 3))
    rgb = rng.integers(0, 256, (100, 3)).astype(np.uint8)
    write_ply(tmp_path / "c.ply", {"x": xyz[:, 0], "y": xyz[:, 1], "z": xyz[:, 2],
                                   "red": rgb[:, 0], "green": rgb[:, 1], "blue": rgb[:, 2],
                                   "quality": rng.uniform(size=100).astype(np.float32)},
              triangles=np.array([[0, 1, 2], [2, 3, 4]]))
    c = read_cloud(tmp_path / "c.ply", crs="EPSG:25832")
    np.testing.assert_array_equal(c.xyz, xyz)
    np.testing.assert_array_equal(c.rgb, rgb.astype(np.uint16) * 257)
    assert c.crs.to_epsg() == 25832 and "quality" in c.dims
    v, t = read_mesh(tmp_path / "c.ply")
    np.testing.assert_array_equal(t, [[0, 1, 2], [2, 3, 4]])
    write_cloud(tmp_path / "c.laz", c)
    las = laspy.read(tmp_path / "c.laz")
    np.testing.assert_allclose(las["quality"], c.dims["quality"])


def test_ascii_ply(tmp_path):
    (tmp_path / "a.ply").write_text(
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
        "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
        "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n")
    v, t = read_mesh(tmp_path / "a.ply")
    np.testing.assert_array_equal(v, [[0, 0, 0], [1, 0, 0], [0, 1, 0]])
    np.testing.assert_array_equal(t, [[0, 1, 2]])


def test_bad_clouds(tmp_path):
    with pytest.raises(InputError, match="no such file"):
        read_cloud(tmp_path / "none.laz")
    (tmp_path / "bad.laz").write_bytes(b"not a las file at all" * 10)
    with pytest.raises(FormatError, match="bad.laz"):
        read_cloud(tmp_path / "bad.laz")
    write_ply(tmp_path / "nan.ply", {"x": np.array([0.0, np.nan]), "y": np.zeros(2),
                                     "z": np.zeros(2)})
    with pytest.raises(InputError, match="NaN"):
        read_cloud(tmp_path / "nan.ply")
    write_ply(tmp_path / "empty.ply", {"x": np.zeros(0), "y": np.zeros(0), "z": np.zeros(0)})
    with pytest.raises(InputError, match="no points"):
        read_cloud(tmp_path / "empty.ply")
    with pytest.raises(FormatError, match="unknown point-cloud format"):
        (tmp_path / "x.xyz").write_text("1 2 3")
        read_cloud(tmp_path / "x.xyz")


def _packed_las(n, rng, fmt=7):
    """A PDRF ``fmt`` record set whose bit fields, flags and extra bytes all differ by point."""
    las = laspy.LasData(laspy.LasHeader(point_format=fmt, version="1.4"))
    las.header.scales = [0.001] * 3
    las.x, las.y, las.z = (rng.uniform(0, 100, n) for _ in range(3))
    las.return_number = rng.integers(1, 8, n)
    las.number_of_returns = rng.integers(1, 8, n)
    las.classification = rng.integers(0, 256, n)
    for flag in ("synthetic", "key_point", "withheld", "overlap", "edge_of_flight_line"):
        las[flag] = rng.integers(0, 2, n).astype(bool)
    las.scanner_channel = rng.integers(0, 4, n)
    las.intensity = rng.integers(0, 65536, n)
    las.add_extra_dims([laspy.ExtraBytesParams("old_dim", "f8")])
    las["old_dim"] = rng.normal(size=n)
    return las


def test_add_dims_keeps_every_dimension_as_laspy_does():
    from thermogis.cloud import add_dims

    rng = np.random.default_rng(3)
    mine = _packed_las(1000, rng)
    theirs = laspy.LasData(header=copy.deepcopy(mine.header), points=mine.points.copy())
    before = {d: np.array(mine[d]) for d in mine.point_format.dimension_names}
    params = [laspy.ExtraBytesParams("new_a", "u2"), laspy.ExtraBytesParams("new_b", "f4")]
    add_dims(mine, params)
    theirs.add_extra_dims([laspy.ExtraBytesParams("new_a", "u2"),
                           laspy.ExtraBytesParams("new_b", "f4")])
    assert list(mine.point_format.dimension_names) == list(theirs.point_format.dimension_names)
    assert mine.points.array.tobytes() == theirs.points.array.tobytes()
    for d, v in before.items():
        np.testing.assert_array_equal(mine[d], v, err_msg=d)
    assert not mine["new_a"].any() and not mine["new_b"].any()


def test_copy_fields_falls_back_to_field_by_field_where_the_layout_differs():
    from thermogis.cloud import _copy_fields

    old = np.zeros(4, [("a", "<u2"), ("b", "<f8")])
    old["a"], old["b"] = [1, 2, 3, 4], [0.5, 1.5, 2.5, 3.5]
    new = np.zeros(4, [("b", "<f8"), ("a", "<u2"), ("c", "u1")])  # other offsets
    _copy_fields(old, new)
    assert new["a"].tolist() == [1, 2, 3, 4] and new["b"].tolist() == [0.5, 1.5, 2.5, 3.5]
    prefix = np.zeros(4, [("a", "<u2"), ("b", "<f8"), ("c", "u1")])
    _copy_fields(old, prefix)
    assert prefix["a"].tolist() == [1, 2, 3, 4] and prefix["b"].tolist() == [0.5, 1.5, 2.5, 3.5]
    assert prefix["c"].tolist() == [0, 0, 0, 0]


def test_written_bit_fields_and_extra_bytes_survive_a_fusion_write(tmp_path):
    rng = np.random.default_rng(4)
    las = _packed_las(500, rng)
    las.write(tmp_path / "in.las")
    cloud = read_cloud(tmp_path / "in.las")
    write_cloud(tmp_path / "out.las", cloud, fake_result(500, rng))
    src, out = laspy.read(tmp_path / "in.las"), laspy.read(tmp_path / "out.las")
    for d in src.point_format.dimension_names:
        np.testing.assert_array_equal(out[d], src[d], err_msg=d)
    assert "thermal_mean" in out.point_format.extra_dimension_names


def test_las_xyz_is_laspys_coordinates_to_the_bit():
    from thermogis.cloud import las_xyz

    rng = np.random.default_rng(5)
    las = _packed_las(2000, rng)
    las.header.offsets = [456000.0, 5428000.0, 100.0]
    las.header.scales = [0.001, 0.0025, 0.01]
    las.x = rng.uniform(456000, 457000, 2000)
    las.y = rng.uniform(5428000, 5429000, 2000)
    las.z = rng.uniform(90, 180, 2000)
    xyz = las_xyz(las)
    assert xyz.dtype == np.float64 and xyz.shape == (2000, 3)
    assert np.array_equal(xyz, np.column_stack([las.x, las.y, las.z]))


def test_a_ply_property_named_like_a_las_dimension_goes_into_it_only_if_it_fits(tmp_path):
    rng = np.random.default_rng(6)
    xyz = rng.uniform(0, 10, (20, 3)) + [456000, 5428000, 100]
    crs = pyproj.CRS.from_epsg(25832)
    fits = np.arange(20, dtype=np.float32) * 100  # whole numbers within uint16
    write_cloud(tmp_path / "ok.las", Cloud(xyz=xyz, crs=crs, dims={"intensity": fits,
                                                                   "quality": fits / 7}))
    las = laspy.read(tmp_path / "ok.las")
    assert las.intensity.tolist() == fits.astype(int).tolist()
    assert list(las.point_format.extra_dimension_names) == ["quality"]
    np.testing.assert_array_equal(las["quality"], fits / 7)
    for bad in (np.linspace(-5, 5, 20), np.full(20, 3.7), np.full(20, 70000.0)):
        with pytest.raises(FormatError, match="do not fit LAS intensity"):
            write_cloud(tmp_path / "bad.las", Cloud(xyz=xyz, crs=crs, dims={"intensity": bad}))
        assert not (tmp_path / "bad.las").exists()
