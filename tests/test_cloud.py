"""Point-cloud I/O: PLY, thermal extra bytes, CRS, errors (round trips of real LAS files:
test_las_round_trip.py)."""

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
