"""CRS length units: metre-valued parameters and results stay metres in a feet CRS.

The shared autzen cloud is in NAD83(HARN) Oregon Lambert, international feet. Fusing it in
feet must give what the same scene gives in metres; before the fix, ``max_distance=0.3`` was
taken as 0.3 ft and ``thermal_range`` came back in feet.
"""

import json

import laspy
import numpy as np
import pyproj
import pytest
import tifffile
from click.testing import CliRunner

from support.scene import look_at
from thermogis.cameras import CameraSet, ImageEntry, Sensor, write_cameras
from thermogis.cli import main
from thermogis.cloud import Cloud, read_cloud
from thermogis.errors import InputError
from thermogis.fusion import fuse, fuse_sweep
from thermogis.units import crs_units

FT = 0.3048  # international foot, m (EPSG:9002)
US_FT = 1200 / 3937  # US survey foot, m (EPSG:9003)


@pytest.mark.parametrize("crs, name, metres, vertical", [
    ("EPSG:25832", "metre", 1.0, None),
    ("EPSG:2994", "foot", FT, None),  # NAD83(HARN) / Oregon GIC Lambert (ft), as autzen.las
    ("EPSG:6880", "US survey foot", US_FT, None),  # NAD83(2011) / Nebraska (ftUS)
    ("EPSG:25832+7837", "metre", 1.0, "metre"),
    ("EPSG:2994+6360", "foot", FT, "US survey foot"),  # + NAVD88 height (ftUS): 2 ppm apart
])
def test_crs_units(crs, name, metres, vertical):
    u = crs_units(pyproj.CRS.from_user_input(crs))
    assert (u.name, u.vertical) == (name, vertical)
    assert u.metres == pytest.approx(metres, rel=1e-15)
    assert u.to_crs(0.3) == pytest.approx(0.3 / metres, rel=1e-15)


@pytest.mark.parametrize("crs, message", [
    ("EPSG:4326", "is geographic"),
    ("EPSG:2991+6360", "horizontal unit metre but heights in US survey foot"),
])
def test_crs_units_refused(crs, message):
    with pytest.raises(InputError, match=message):
        crs_units(pyproj.CRS.from_user_input(crs))


def _autzen_scene(shared_data, tmp_path):
    """autzen_trim.laz (feet) seen by three cameras over its centre, and the same in metres."""
    cloud = read_cloud(shared_data / "las" / "autzen_trim.laz")
    offset = np.floor(cloud.xyz.mean(axis=0))
    target = cloud.xyz.mean(axis=0) - offset
    sensor = Sensor(160, 128, 200.0, 200.0, 79.5, 63.5)
    v, u = np.mgrid[0:128, 0:160].astype(np.float32)
    images = []
    for k, c in enumerate(([0, 0, 600], [450, 0, 500], [0, -450, 500])):  # feet above/beside
        R, t = look_at(target + np.array(c, float), target)
        tifffile.imwrite(tmp_path / f"{k}.tiff", 5 + 0.05 * u + 0.03 * v + k)
        images.append(ImageEntry(id=str(k), sensor="t", path=f"{k}.tiff", R=R, t=t))
    feet = CameraSet(sensors={"t": sensor}, images=images, crs=cloud.crs.to_wkt(),
                     offset=offset, root=tmp_path)
    metric = CameraSet(sensors={"t": sensor}, crs=None, offset=offset * FT, root=tmp_path,
                       images=[ImageEntry(id=i.id, sensor="t", path=i.path, R=i.R, t=i.t * FT)
                               for i in images])
    return cloud, feet, Cloud(xyz=cloud.xyz * FT), metric


def test_max_distance_in_metres_is_converted_to_feet_on_autzen(shared_data, tmp_path):
    cloud, feet, cloud_m, metric = _autzen_scene(shared_data, tmp_path)
    in_feet = fuse(cloud, feet, max_distance=0.3, max_incidence=None)
    in_metres = fuse(cloud_m, metric, max_distance=0.3, max_incidence=None)
    old = fuse(cloud_m, metric, max_distance=0.3 * FT, max_incidence=None)  # 0.3 taken as ft
    print(f"observations: feet {in_feet.count.sum()}, metres {in_metres.count.sum()}, "
          f"0.3 ft {old.count.sum()}")
    assert in_feet.count.sum() > 10_000
    # The same physical scene gives the same result: 0.3 m behaved as 0.984 ft.
    same = in_feet.count == in_metres.count
    assert same.mean() > 0.999
    seen = same & (in_feet.count > 0)
    np.testing.assert_allclose(in_feet.mean[seen], in_metres.mean[seen], atol=1e-3)
    # thermal_range comes back in metres: camera distances of 140–190 m, not 460–620 ft.
    np.testing.assert_allclose(in_feet.range[seen], in_metres.range[seen], rtol=1e-4)
    assert 130 < np.nanmedian(in_feet.range) < 200
    # The threshold matters here: taking 0.3 as feet drops observations.
    assert old.count.sum() < 0.99 * in_metres.count.sum()
    assert in_feet.summary()["crs_units"] == {"horizontal": "foot", "vertical": "foot",
                                               "metres_per_unit": FT}
    assert in_feet.summary()["max_distance"] == 0.3
    # The threshold sweep converts each threshold the same way.
    swept = fuse_sweep(cloud, feet, thresholds=(0.3, 0.3 * FT), max_incidence=None)
    np.testing.assert_array_equal(swept[0.3].count, in_feet.count)
    assert swept[0.3 * FT].count.sum() < 0.99 * in_feet.count.sum()


def test_corrections_on_a_feet_cloud_keep_metres(shared_data, tmp_path):
    # The corrections work on the core's single observations: their gaps and ranges come back
    # in metres too, so 0.3 m keeps what the plain fusion keeps and ranges read in metres.
    cloud, feet, cloud_m, metric = _autzen_scene(shared_data, tmp_path)
    plain = fuse(cloud, feet, max_distance=0.3, max_incidence=None)
    med = fuse(cloud, feet, max_distance=0.3, max_incidence=None, corrections="median")
    np.testing.assert_array_equal(med.count, plain.count)
    seen = plain.count > 0
    np.testing.assert_allclose(med.range[seen], plain.range[seen], rtol=1e-4)
    assert med.summary()["crs_units"]["horizontal"] == "foot"
    assert med.summary()["corrections"] == ["median"]


def test_fuse_cli_writes_the_crs_unit_and_metre_ranges_for_a_feet_cloud(shared_data, tmp_path):
    cloud, feet, cloud_m, metric = _autzen_scene(shared_data, tmp_path)
    write_cameras(tmp_path / "cameras.json", feet)
    out = tmp_path / "fused.laz"
    r = CliRunner().invoke(main, ["fuse", "--cloud", str(shared_data / "las" / "autzen_trim.laz"),
                                  "--cameras", str(tmp_path / "cameras.json"), "--out", str(out),
                                  "--max-distance", "0.3", "--max-incidence", "none",
                                  "--max-range", "170", "--quiet"])
    assert r.exit_code == 0, r.output
    las = laspy.read(out)
    summary = json.loads(next(v for v in las.vlrs if v.record_id == 3).record_data.rstrip(b"\0"))
    assert summary["crs_units"]["horizontal"] == "foot" and summary["max_distance"] == 0.3
    ref = fuse(cloud_m, metric, max_distance=0.3, max_incidence=None, max_range=170)
    seen = las["thermal_count"] > 0
    assert abs(int(seen.sum()) - int((ref.count > 0).sum())) <= 0.001 * len(seen)
    assert np.asarray(las["thermal_range"])[seen].max() <= 170.01  # metres, --max-range kept


@pytest.mark.parametrize("sample, message", [
    ("simple1_4.las", "is geographic (degrees)"),
    ("simple.copc.laz", "horizontal unit metre but heights in US survey foot"),
])
def test_fuse_refuses_clouds_without_one_length_unit_in_one_line(shared_data, tmp_path, sample,
                                                                 message):
    cams = CameraSet(sensors={"t": Sensor(16, 16, 10.0, 10.0, 7.5, 7.5)}, root=tmp_path,
                     images=[ImageEntry(id="0", sensor="t", path="0.tiff", R=np.eye(3),
                                        t=np.zeros(3))])
    write_cameras(tmp_path / "cameras.json", cams)
    r = CliRunner().invoke(main, ["fuse", "--cloud", str(shared_data / "las" / sample),
                                  "--cameras", str(tmp_path / "cameras.json"),
                                  "--out", str(tmp_path / "o.laz"), "--quiet"])
    assert r.exit_code == 2, r.output
    lines = [ln for ln in r.output.splitlines() if ln.strip() and not ln.startswith("warning")]
    assert len(lines) == 1 and lines[0].startswith(f"error: {shared_data / 'las' / sample}: ")
    assert message in lines[0]
    assert not (tmp_path / "o.laz").exists()
