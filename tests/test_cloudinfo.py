"""cloud_info: what the QGIS "Point cloud info" algorithm reports, for LAS/LAZ and EPT."""

from __future__ import annotations

from pathlib import Path

import laspy
import numpy as np
import pyproj
import pytest

from thermogis.cloudinfo import cloud_info
from thermogis.ept import write_ept
from thermogis.errors import FormatError, InputError


def _fused(path: Path) -> laspy.LasData:
    rng = np.random.default_rng(7)
    n = 2000
    header = laspy.LasHeader(point_format=7, version="1.4")
    header.scales = np.array([0.001] * 3)
    header.offsets = np.array([456000.0, 5428000.0, 0.0])
    header.add_extra_dims([
        laspy.ExtraBytesParams("thermal_mean", "f4", no_data=[-9999.0]),
        laspy.ExtraBytesParams("thermal_sd", "f4", no_data=[-9999.0]),
        laspy.ExtraBytesParams("thermal_count", "u2"),
    ])
    header.add_crs(pyproj.CRS.from_epsg(25832))
    las = laspy.LasData(header)
    las.x = 456000 + rng.uniform(0, 10, n)
    las.y = 5428000 + rng.uniform(0, 10, n)
    las.z = rng.uniform(100, 110, n)
    count = rng.integers(0, 4, n).astype(np.uint16)
    mean = rng.normal(5, 2, n).astype(np.float32)
    mean[count == 0] = -9999.0
    las.thermal_mean, las.thermal_count = mean, count
    las.thermal_sd = np.where(count > 1, 0.5, -9999.0).astype(np.float32)
    las.write(path)
    return las


def test_las_and_ept_agree(tmp_path: Path):
    las = _fused(tmp_path / "fused.laz")
    valid = las.thermal_mean[las.thermal_count > 0]
    info = cloud_info(tmp_path / "fused.laz")
    assert info.points == 2000 and info.crs_authid == "EPSG:25832"
    assert info.kind == "LAZ 1.4 point format 7"
    assert info.observed == int((las.thermal_count > 0).sum())
    assert info.thermal["thermal_mean"]["minimum"] == pytest.approx(float(valid.min()))
    assert info.thermal["thermal_mean"]["count"] == valid.size
    assert info.thermal["thermal_sd"]["maximum"] == pytest.approx(0.5)
    np.testing.assert_allclose(info.bounds[:3], [las.x.min(), las.y.min(), las.z.min()])
    assert "thermal_count" in info.dimensions and "red" in info.dimensions
    write_ept(tmp_path / "fused.laz", tmp_path / "ept")
    ept = cloud_info(tmp_path / "ept")
    assert ept.points == 2000 and ept.crs_authid == "EPSG:25832"
    assert ept.kind.startswith("EPT")
    assert ept.thermal["thermal_mean"]["maximum"] == pytest.approx(float(valid.max()))
    np.testing.assert_allclose(ept.bounds, info.bounds)
    assert any("thermal_mean" in line for line in info.lines())


def test_ept_of_thermogis_0_1_with_nested_stats_still_reads(tmp_path: Path):
    # thermogis 0.1 wrote the statistics under "stats" (QGIS found none); those datasets exist.
    import json

    las = _fused(tmp_path / "fused.laz")
    write_ept(tmp_path / "fused.laz", tmp_path / "ept")
    path = tmp_path / "ept" / "ept.json"
    info = json.loads(path.read_text())
    for entry in info["schema"]:
        stats = {k: entry.pop(k) for k in ("count", "minimum", "maximum", "mean", "stddev",
                                           "variance") if k in entry}
        if stats:
            entry["stats"] = stats
    path.write_text(json.dumps(info))
    valid = las.thermal_mean[las.thermal_count > 0]
    ept = cloud_info(tmp_path / "ept")
    assert ept.thermal["thermal_mean"]["maximum"] == pytest.approx(float(valid.max()))


def test_real_file_and_errors(shared_data: Path, tmp_path: Path):
    info = cloud_info(shared_data / "las" / "autzen_trim.laz")
    assert info.points == 110_000 and info.thermal == {} and info.observed is None
    with pytest.raises(InputError, match="none.laz: no such file"):
        cloud_info(tmp_path / "none.laz")
    (tmp_path / "x.laz").write_bytes(b"junk")
    with pytest.raises(FormatError):
        cloud_info(tmp_path / "x.laz")


@pytest.mark.parametrize("name,keep", [("autzen_trim.laz", 0.5), ("autzen_trim.laz", 1000),
                                       ("simple.las", 0.5)])
def test_info_on_a_truncated_file_says_damaged(shared_data: Path, tmp_path: Path, name, keep):
    from click.testing import CliRunner

    from thermogis.cli import main

    data = (shared_data / "las" / name).read_bytes()
    bad = tmp_path / name
    bad.write_bytes(data[:int(len(data) * keep) if keep < 1 else keep])
    with pytest.raises(FormatError, match="damaged"):
        cloud_info(bad)
    r = CliRunner().invoke(main, ["info", str(bad)])
    assert r.exit_code == 2
    lines = r.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {bad}:") and "damaged" in lines[0]
    if keep == 0.5 and name.endswith(".laz"):
        # --quick reads the header only: what it can say is the header's count.
        r = CliRunner().invoke(main, ["info", "--quick", str(bad)])
        assert r.exit_code == 0 and "110000 points" in r.output


def test_info_json_counts_are_integers(tmp_path: Path):
    import json

    from click.testing import CliRunner

    from thermogis.cli import main

    las = _fused(tmp_path / "fused.laz")
    r = CliRunner().invoke(main, ["info", "--json", str(tmp_path / "fused.laz")])
    doc = json.loads(r.output)
    assert doc["thermal"]["thermal_mean"]["count"] == int((las.thermal_count > 0).sum())
    assert isinstance(doc["thermal"]["thermal_mean"]["count"], int)
    assert isinstance(doc["points"], int) and isinstance(doc["observed"], int)
