"""EPT export: written from LAS/LAZ (and Cloud objects), read back and compared point by point."""

from __future__ import annotations

import json
from pathlib import Path
from types import SimpleNamespace

import laspy
import numpy as np
import pyproj
import pytest
from scipy.spatial import cKDTree

from thermogis.ept import read_ept, write_ept
from thermogis.errors import Cancelled, FormatError, InputError, OutputError

# laspy name -> the PDAL/EPT name the dataset must use (PDAL's Dimension.json naming).
EXPECTED_NAMES = {
    "intensity": "Intensity", "return_number": "ReturnNumber",
    "number_of_returns": "NumberOfReturns", "synthetic": "Synthetic", "key_point": "KeyPoint",
    "withheld": "Withheld", "overlap": "Overlap", "scanner_channel": "ScannerChannel",
    "scan_direction_flag": "ScanDirectionFlag", "edge_of_flight_line": "EdgeOfFlightLine",
    "classification": "Classification", "user_data": "UserData",
    "scan_angle_rank": "ScanAngleRank", "scan_angle": "ScanAngleRank",
    "point_source_id": "PointSourceId", "gps_time": "GpsTime", "red": "Red", "green": "Green",
    "blue": "Blue", "nir": "Infrared",
}


def _sorted_table(columns: dict[str, np.ndarray]) -> np.ndarray:
    """Rows sorted lexicographically over all columns: an order-free point-by-point comparison."""
    names = sorted(columns)
    table = np.column_stack([np.asarray(columns[n], dtype=np.float64) for n in names])
    return table[np.lexsort(table.T[::-1])]


def _expected_columns(las: laspy.LasData) -> dict[str, np.ndarray]:
    cols = {"X": np.asarray(las.x), "Y": np.asarray(las.y), "Z": np.asarray(las.z)}
    for name in las.point_format.standard_dimension_names:
        if name in ("X", "Y", "Z"):
            continue
        v = np.asarray(las.points[name]).astype(np.float64)
        if name == "scan_angle":  # LAS 1.4 stores 0.006° steps; EPT/PDAL stores degrees
            v = np.float32(v * 0.006).astype(np.float64)
        cols[EXPECTED_NAMES[name]] = v
    for info in las.point_format.extra_dimensions:
        v = np.asarray(las[info.name])
        if v.ndim == 1:
            key = info.name if info.name not in cols else f"{info.name}_extra"
            cols[key] = v.astype(np.float64)
        else:
            for k in range(v.shape[1]):
                cols[f"{info.name}_{k}"] = v[:, k].astype(np.float64)
    return cols


@pytest.mark.parametrize("name", ["append-bug.laz", "autzen_trim.laz", "simple1_4.las",
                                  "extrabytes.las", "file_with_both_wkt_and_geotiff_vlrs.las"])
def test_every_dimension_survives(shared_data: Path, tmp_path: Path, name: str):
    src = shared_data / "las" / name
    las = laspy.read(src)
    summary = write_ept(src, tmp_path / "ept", max_points=20_000)
    data = read_ept(tmp_path / "ept")
    expected = _expected_columns(las)
    assert set(data.dims) == set(expected)
    assert summary.points == len(las.points) == data.dims["X"].size
    np.testing.assert_array_equal(_sorted_table(data.dims), _sorted_table(expected))
    # X/Y/Z keep the file's own integer grid: scale and offset come from the LAS header.
    schema = {s["name"]: s for s in data.info["schema"]}
    assert schema["X"]["type"] == "signed" and schema["X"]["size"] == 4
    assert schema["X"]["scale"] == las.header.scales[0]
    assert schema["Z"]["offset"] == las.header.offsets[2]
    crs = las.header.parse_crs()
    if crs is None:
        assert data.crs is None
    else:
        assert data.crs.equals(crs)


def test_crs_and_authority(shared_data: Path, tmp_path: Path):
    write_ept(shared_data / "las" / "append-bug.laz", tmp_path / "ept")
    info = json.loads((tmp_path / "ept" / "ept.json").read_text())
    assert info["srs"]["authority"] == "EPSG"
    assert info["srs"]["horizontal"] == "2154"
    assert pyproj.CRS.from_wkt(info["srs"]["wkt"]).to_epsg() == 2154


def _thermal_las(path: Path, n: int, seed: int = 0) -> laspy.LasData:
    rng = np.random.default_rng(seed)
    header = laspy.LasHeader(point_format=7, version="1.4")
    header.scales = np.array([0.001, 0.001, 0.001])
    header.offsets = np.array([456000.0, 5428000.0, 100.0])
    header.add_extra_dims([
        laspy.ExtraBytesParams("thermal_mean", "f4", description="surface temperature [degC]",
                               no_data=[-9999.0]),
        laspy.ExtraBytesParams("thermal_count", "u2", description="observations"),
    ])
    header.add_crs(pyproj.CRS.from_epsg(25832))
    las = laspy.LasData(header)
    las.x = 456000.0 + rng.uniform(0, 200, n)
    las.y = 5428000.0 + rng.uniform(0, 150, n)
    las.z = 100.0 + rng.uniform(0, 25, n)
    las.red = rng.integers(0, 65535, n, dtype=np.uint16)
    las.classification = rng.choice(np.array([2, 64, 65], dtype=np.uint8), n)
    mean = rng.normal(2.0, 3.0, n).astype(np.float32)
    count = rng.integers(0, 6, n).astype(np.uint16)
    mean[count == 0] = -9999.0
    las.thermal_mean = mean
    las.thermal_count = count
    las.write(path)
    return las


def test_thermal_cloud_nodes_and_bounds(tmp_path: Path):
    n = 150_000
    las = _thermal_las(tmp_path / "fused.laz", n)
    summary = write_ept(tmp_path / "fused.laz", tmp_path / "ept", max_points=10_000, span=32)
    root = tmp_path / "ept"
    info = json.loads((root / "ept.json").read_text())
    assert info["srs"]["horizontal"] == "25832"
    assert info["points"] == n and info["span"] == 32
    schema = {s["name"]: s for s in info["schema"]}
    assert schema["thermal_mean"]["type"] == "float" and schema["thermal_mean"]["size"] == 4
    assert schema["thermal_count"]["type"] == "unsigned" and schema["thermal_count"]["size"] == 2
    valid = las.thermal_mean[las.thermal_mean != -9999.0]
    # Statistics leave the no-data value out, so a viewer's ramp spans the real temperatures.
    # They sit on the dimension object itself, as the EPT specification (and QGIS' EPT
    # provider, which reads them for its colour stretch) has them — not nested.
    assert "stats" not in schema["thermal_mean"]
    assert schema["thermal_mean"]["minimum"] == pytest.approx(float(valid.min()))
    assert schema["thermal_mean"]["maximum"] == pytest.approx(float(valid.max()))
    assert schema["thermal_mean"]["mean"] == pytest.approx(float(valid.mean()), rel=1e-6)
    assert schema["thermal_mean"]["variance"] == pytest.approx(float(valid.astype(float).var()),
                                                               rel=1e-6)
    assert schema["thermal_mean"]["stddev"] ** 2 == pytest.approx(
        schema["thermal_mean"]["variance"])
    assert schema["thermal_mean"]["count"] == valid.size
    # X, Y, Z carry them too, in CRS units (scale and offset applied).
    assert schema["X"]["minimum"] == pytest.approx(float(las.x.min()), abs=1e-3)

    hierarchy = json.loads((root / "ept-hierarchy" / "0-0-0-0.json").read_text())
    assert sum(hierarchy.values()) == n
    assert max(hierarchy.values()) == summary.max_node_points <= 10_000
    assert len(hierarchy) == summary.nodes > 15
    record_size = sum(s["size"] for s in info["schema"])
    cube = np.array(info["bounds"])
    size = cube[3] - cube[0]
    assert cube[4] - cube[1] == pytest.approx(size) and cube[5] - cube[2] == pytest.approx(size)
    xyz = np.column_stack([las.x, las.y, las.z])
    np.testing.assert_allclose(info["boundsConforming"][:3], xyz.min(axis=0))
    np.testing.assert_allclose(info["boundsConforming"][3:], xyz.max(axis=0))
    data = read_ept(root)
    start = 0
    for key in sorted(hierarchy, key=lambda k: tuple(map(int, k.split("-")))):
        d, x, y, z = map(int, key.split("-"))
        count = hierarchy[key]
        assert (root / "ept-data" / f"{key}.bin").stat().st_size == count * record_size
        if d:
            parent = f"{d - 1}-{x // 2}-{y // 2}-{z // 2}"
            assert parent in hierarchy
        # Every point lies inside its node's cube.
        s = size / 2**d
        lo = cube[:3] + s * np.array([x, y, z])
        pts = data.xyz[start:start + count]
        assert (pts >= lo - 1e-6).all() and (pts <= lo + s + 1e-6).all(), key
        start += count
    # The root is an even sample of the whole cloud (one point per occupied grid cell): it
    # reaches to within one cell of the cloud's extent on every side.
    root_pts = data.xyz[:hierarchy["0-0-0-0"]]
    cell = size / 32
    assert (root_pts.min(axis=0) <= xyz.min(axis=0) + cell).all()
    assert (root_pts.max(axis=0) >= xyz.max(axis=0) - cell).all()
    assert hierarchy["0-0-0-0"] == min(10_000, len(np.unique(np.floor(
        (xyz - cube[:3]) / cell).astype(int), axis=0)))


def test_cloud_object_input(tmp_path: Path):
    rng = np.random.default_rng(3)
    n = 5000
    xyz = np.column_stack([456100 + rng.uniform(0, 50, n), 5428100 + rng.uniform(0, 50, n),
                           110 + rng.uniform(0, 10, n)])
    cloud = SimpleNamespace(
        xyz=xyz, crs=pyproj.CRS.from_epsg(25832),
        rgb=rng.integers(0, 65535, (n, 3)).astype(np.uint16),
        classification=np.full(n, 64, np.uint8),
        dims={"thermal_mean": rng.normal(0, 2, n).astype(np.float32)},
    )
    write_ept(cloud, tmp_path / "ept")
    data = read_ept(tmp_path / "ept")
    # Match each EPT point to its source point: X/Y/Z are stored on a 1 mm grid.
    dist, ref = cKDTree(xyz).query(data.xyz)
    assert dist.max() <= np.sqrt(3) * 0.0005 + 1e-9
    assert np.unique(ref).size == n
    np.testing.assert_array_equal(data.dims["Red"], cloud.rgb[ref, 0])
    np.testing.assert_array_equal(data.dims["Blue"], cloud.rgb[ref, 2])
    np.testing.assert_array_equal(data.dims["Classification"], cloud.classification[ref])
    np.testing.assert_array_equal(data.dims["thermal_mean"], cloud.dims["thermal_mean"][ref])
    assert data.crs.to_epsg() == 25832


def test_cancel_leaves_nothing(tmp_path: Path):
    _thermal_las(tmp_path / "fused.laz", 30_000)
    calls = []

    def stop_after_tiles(fraction: float, message: str) -> bool:
        calls.append(message)
        return message != "writing tiles"

    with pytest.raises(Cancelled):
        write_ept(tmp_path / "fused.laz", tmp_path / "ept", max_points=5_000,
                  progress=stop_after_tiles)
    assert "writing tiles" in calls
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fused.laz"]


def test_user_errors(tmp_path: Path):
    with pytest.raises(InputError, match="missing.laz: no such file"):
        write_ept(tmp_path / "missing.laz", tmp_path / "ept")
    (tmp_path / "bad.laz").write_bytes(b"not a las file at all")
    with pytest.raises(FormatError, match="not a readable LAS/LAZ"):
        write_ept(tmp_path / "bad.laz", tmp_path / "ept")
    keep = tmp_path / "docs"
    keep.mkdir()
    (keep / "important.txt").write_text("x")
    _thermal_las(tmp_path / "fused.laz", 100)
    with pytest.raises(OutputError, match="already holds important.txt"):
        write_ept(tmp_path / "fused.laz", keep)
    assert [p.name for p in keep.iterdir()] == ["important.txt"]
    assert (keep / "important.txt").read_text() == "x"


def test_write_ept_into_an_earlier_ept_replaces_nothing(tmp_path: Path):
    _thermal_las(tmp_path / "fused.laz", 100)
    write_ept(tmp_path / "fused.laz", tmp_path / "ept")
    before = {p: p.read_bytes() for p in (tmp_path / "ept").rglob("*") if p.is_file()}
    _thermal_las(tmp_path / "fused2.laz", 250, seed=1)
    with pytest.raises(OutputError, match="already holds"):
        write_ept(tmp_path / "fused2.laz", tmp_path / "ept")
    after = {p: p.read_bytes() for p in (tmp_path / "ept").rglob("*") if p.is_file()}
    assert after == before and read_ept(tmp_path / "ept").dims["X"].size == 100
    (tmp_path / "empty").mkdir()  # an empty folder receives the dataset
    assert write_ept(tmp_path / "fused2.laz", tmp_path / "empty").points == 250
    assert read_ept(tmp_path / "empty").dims["X"].size == 250


def test_dimension_values_reads_one_column_as_read_ept_does(shared_data: Path, tmp_path: Path):
    """The QGIS plugin's colour range reads one column tile by tile: the same values, in the
    same order, as the whole dataset read back (autzen_trim: 110 000 points, several tiles)."""
    from thermogis.ept import dimension_values

    write_ept(shared_data / "las" / "autzen_trim.laz", tmp_path / "ept", max_points=20_000)
    data = read_ept(tmp_path / "ept")
    assert len(data.hierarchy) > 1
    for name in ("X", "Z", "Red", "Intensity", "GpsTime"):
        np.testing.assert_array_equal(dimension_values(tmp_path / "ept" / "ept.json", name),
                                      data.dims[name])
    assert dimension_values(tmp_path / "ept", "thermal_mean") is None
