"""Fusion: the analytic box scene (occlusion), the NumPy oracle on random scenes, bad input."""

import warnings

import numpy as np
import pytest
import tifffile

import thermogis
from support.reference import fuse_reference
from support.scene import (
    BOX_HI,
    BOX_LO,
    GROUND,
    ROOF,
    WALL,
    box_mesh,
    look_at,
    make_box_scene,
    random_box_scene,
)
from thermogis.cameras import CameraSet, ImageEntry
from thermogis.cloud import Cloud
from thermogis.errors import Cancelled, InputError


@pytest.fixture(scope="module")
def box(tmp_path_factory):
    d = tmp_path_factory.mktemp("box")
    scene = make_box_scene(d, spacing=0.25, n_cameras=10)
    cloud = thermogis.read_cloud(d / "cloud.laz")
    cameras = thermogis.read_cameras(d / "cameras.json")
    return scene, cloud, cameras


def near_box_edge(p, margin):
    """Points within ``margin`` of two box faces at once (its edges), where pixels mix faces."""
    close = [np.abs(p[:, k] - BOX_LO[k]) < margin for k in range(3)]
    close += [np.abs(p[:, k] - BOX_HI[k]) < margin for k in range(3)]
    inside = np.all((p >= BOX_LO - margin) & (p <= BOX_HI + margin), axis=1)
    return inside & (np.sum(close, axis=0) >= 2)


@pytest.mark.parametrize("method, with_mesh, margin, tolerance", [
    ("zbuffer", False, 0.3, 0.01),
    ("ray", True, 0.3, 0.02),
    # Without a mesh, rays meet the cloud's splats, which blur the surface near edges.
    ("ray", False, 1.0, 0.3),
])
def test_box_scene_means_match_the_true_temperatures(box, method, with_mesh, margin, tolerance):
    scene, cloud, cameras = box
    mesh = None
    if with_mesh:
        v, f = box_mesh()
        mesh = (v + cameras.offset, f)
    r = thermogis.fuse(cloud, cameras, method=method, max_distance=0.3, mesh=mesh)
    assert r.method == method and r.max_distance == 0.3
    away = ~near_box_edge(scene.local, margin)
    for part in (GROUND, ROOF, WALL):
        sel = (scene.part == part) & away & (r.count > 0)
        assert sel.sum() > 0.8 * ((scene.part == part) & away).sum()
        err = np.abs(r.mean[sel] - scene.truth[sel])
        assert err.max() < tolerance, (part, err.max())
    # The ground around the box, hidden from some cameras, never takes the walls' temperature
    # (walls are ≥ 9 °C, the ground ≤ 3.2 °C); only its foot, within the 0.3 m threshold of
    # the wall, may.
    gap = np.maximum(np.abs(scene.local[:, 0]) - BOX_HI[0], np.abs(scene.local[:, 1]) - BOX_HI[1])
    ground = (scene.part == GROUND) & (r.count > 0) & (gap > 0.5)
    hidden = ground & (gap < 6)
    assert hidden.sum() > 500
    assert r.max[ground].max() < 4.0
    # Coverage: every roof and wall point is seen from the ring.
    assert (r.count[scene.part == ROOF] > 0).all()
    np.testing.assert_array_equal(np.isnan(r.mean), r.count == 0)


def test_without_threshold_hidden_points_take_occluders_values(box):
    scene, cloud, cameras = box
    r = thermogis.fuse(cloud, cameras, max_distance=None)
    ground = (scene.part == GROUND) & (r.count > 0)
    # With no threshold, ground behind the box (from some camera) receives wall values.
    assert r.max[ground].max() > 8.0
    assert r.sav > thermogis.fuse(cloud, cameras, max_distance=0.3).sav


def test_viewing_geometry(box):
    scene, cloud, cameras = box
    r = thermogis.fuse(cloud, cameras)
    # (PCA normals are vertical away from the roof's edges)
    roof = (scene.part == ROOF) & (r.count > 0) & ~near_box_edge(scene.local, 0.3)
    centres = np.array([im.center for im in cameras.images])
    # Mean range over the cameras that saw a roof point lies between the nearest and farthest.
    d = np.linalg.norm(scene.local[roof][:, None] - centres[None], axis=2)
    assert np.all(r.range[roof] >= d.min(axis=1) - 1e-3)
    assert np.all(r.range[roof] <= d.max(axis=1) + 1e-3)
    # Roof normal is vertical: incidence = angle between the view ray and the vertical.
    cosines = (centres[None, :, 2] - scene.local[roof][:, None, 2]) / d
    angles = np.degrees(np.arccos(cosines))
    assert np.all(r.angle[roof] >= angles.min(axis=1) - 0.5)
    assert np.all(r.angle[roof] <= angles.max(axis=1) + 0.5)


def random_scene(tmp_path, seed):
    """Random points on the box scene's surfaces (no grid ties), images rendered analytically."""
    return random_box_scene(tmp_path, seed, ground=6000, face=1500, cameras=5, nodata=0.01,
                            sensor=thermogis.Sensor(160, 128, 180.0, 181.0, 80.3, 63.2))


@pytest.mark.parametrize("method", ["zbuffer", "ray"])
@pytest.mark.parametrize("max_distance, splat_scale, seed", [
    (0.3, 2.0, 1), (None, 2.0, 1), (0.3, 2.0, 2), (None, 2.0, 2), (0.3, 1.0, 3), (0.3, 4.0, 3)])
def test_rust_core_matches_the_numpy_reference(tmp_path, method, max_distance, splat_scale, seed):
    pts, cameras = random_scene(tmp_path, seed)
    r = thermogis.fuse(Cloud(xyz=pts), cameras, method=method, max_distance=max_distance,
                       splat_scale=splat_scale, max_incidence=None)
    ref = fuse_reference(pts, cameras, method, max_distance, splat_scale=splat_scale)
    same = r.count == ref["count"]
    assert same.mean() > 0.999
    both = same & (r.count > 0)
    assert both.sum() > 0.5 * len(pts)
    for k in ("mean", "min", "max"):
        np.testing.assert_allclose(getattr(r, k)[both], ref[k][both], atol=1e-4, err_msg=k)
    np.testing.assert_allclose(r.sd[both], ref["sd"][both], atol=2e-3)
    np.testing.assert_allclose(r.range[both], ref["range"][both], rtol=1e-5)
    np.testing.assert_allclose(r.angle[both], ref["angle"][both], atol=0.05)


def test_image_size_must_match_its_sensor(box, tmp_path):
    _, cloud, cameras = box
    bad = tmp_path / "small.tiff"
    tifffile.imwrite(bad, np.zeros((10, 10), np.float32))
    im = cameras.images[0]
    cams = CameraSet(cameras.sensors, [ImageEntry(im.id, im.sensor, str(bad), im.R, im.t)],
                     crs=cameras.crs, offset=cameras.offset, root=cameras.root)
    with pytest.raises(InputError, match=r"small.tiff: image is 10×10 but sensor 'thermal' is 640×512"):
        thermogis.fuse(cloud, cams)


def test_a_camera_that_sees_nothing_warns(box):
    _, cloud, cameras = box
    im = cameras.images[0]
    away = ImageEntry("away", im.sensor, im.path, *look_at(np.array([0, 0, 50.0]),
                                                              np.array([0, 0, 100.0])))
    cams = CameraSet(cameras.sensors, [im, away], crs=cameras.crs, offset=cameras.offset,
                     root=cameras.root)
    with pytest.warns(UserWarning, match="sees no point"):
        r = thermogis.fuse(cloud, cams)
    assert r.observations_per_image["away"] == 0 and r.observations_per_image[im.id] > 0


def test_progress_and_cancellation(box):
    _, cloud, cameras = box
    seen = []
    thermogis.fuse(cloud, cameras, progress=lambda f, m: seen.append(f), batch_size=3)
    assert seen[0] == 0.0 and seen[-1] == 1.0 and seen == sorted(seen) and len(seen) >= 5
    calls = []

    def stop(fraction, message):
        calls.append(fraction)
        return len(calls) < 3

    with pytest.raises(Cancelled):
        thermogis.fuse(cloud, cameras, progress=stop, batch_size=2)
    assert len(calls) == 3


def test_bad_parameters(box):
    _, cloud, cameras = box
    with pytest.raises(InputError, match="unknown fusion method"):
        thermogis.fuse(cloud, cameras, method="magic")
    with pytest.raises(InputError, match="non-negative"):
        thermogis.fuse(cloud, cameras, max_distance=-1)
    other = Cloud(xyz=cloud.xyz, crs=__import__("pyproj").CRS.from_epsg(4326))
    with pytest.raises(InputError, match="differs from the cameras"):
        thermogis.fuse(other, cameras)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(InputError, match="NaN"):
            thermogis.fuse(Cloud(xyz=np.array([[np.nan, 0, 0]])), cameras)
