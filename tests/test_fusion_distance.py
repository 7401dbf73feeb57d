"""One meaning for ``max_distance`` in both methods (issue 12, item 3).

Both measure how far a point lies behind the surface the camera sees, along the point's line of
sight; the ray method gives a pixel to the point nearest its hit whose splat footprint covers
it. A point on the visible surface is then at distance ≈ 0 however sparse the cloud is.
"""

import numpy as np
import pytest
import tifffile

import thermogis
from support.reference import fuse_reference
from support.scene import ROOF, box_mesh, look_at, make_box_scene, render
from thermogis.cameras import CameraSet, ImageEntry
from thermogis.cloud import Cloud
from thermogis.fusion import fuse_sweep


@pytest.fixture(scope="module")
def sparse_box(tmp_path_factory):
    d = tmp_path_factory.mktemp("sparse")
    scene = make_box_scene(d, spacing=1.0)
    return scene, thermogis.read_cloud(d / "cloud.laz"), thermogis.read_cameras(d / "cameras.json")


@pytest.mark.parametrize("method, with_mesh", [("zbuffer", False), ("ray", False), ("ray", True)])
def test_max_distance_keeps_the_roof_observations_of_a_1m_spaced_cloud(sparse_box, method,
                                                                         with_mesh):
    # The ray method kept 86 % (cloud) and 28 % (mesh) of its roof observations at 0.3 m, as it
    # measured the 3-D distance from the hit to the nearest point (up to 0.7 m on a 1 m grid).
    scene, cloud, cameras = sparse_box
    v, f = box_mesh()
    mesh = (v + cameras.offset, f) if with_mesh else None
    r = fuse_sweep(cloud, cameras, thresholds=(0.3, None), method=method, mesh=mesh)
    roof = scene.part == ROOF
    kept, every = r[0.3].count[roof].sum(), r[None].count[roof].sum()
    print(f"{method} mesh={with_mesh}: {kept} of {every} roof observations within 0.3 m")
    assert every > (400 if method == "zbuffer" else 50_000)
    assert kept >= 0.9 * every
    # and the roof keeps its true temperature
    seen = roof & (r[0.3].count > 0)
    assert np.median(np.abs(r[0.3].mean[seen] - scene.truth[seen])) < 0.1


def random_box(tmp_path, seed):
    """Random points (no grid ties) on the ground, the roof and one wall of the box scene,
    three cameras rendered analytically."""
    rng = np.random.default_rng(seed)
    ground = np.column_stack([rng.uniform(-12, 12, 5000), rng.uniform(-12, 12, 5000), np.zeros(5000)])
    ground = ground[~((np.abs(ground[:, 0]) < 4) & (np.abs(ground[:, 1]) < 3))]
    roof = np.column_stack([rng.uniform(-4, 4, 800), rng.uniform(-3, 3, 800), np.full(800, 6.0)])
    wall = np.column_stack([rng.uniform(-4, 4, 800), np.full(800, -3.0), rng.uniform(0, 6, 800)])
    pts = np.concatenate([ground, roof, wall])
    sensor = thermogis.Sensor(120, 96, 140.0, 141.0, 60.3, 47.2)
    images = []
    (tmp_path / "t").mkdir()
    for k in range(3):
        a = rng.uniform(0, 2 * np.pi)
        c = np.array([18 * np.cos(a), 18 * np.sin(a), rng.uniform(12, 20)])
        R, t = look_at(c, rng.normal(0, 1, 3) + [0, 0, 2])
        img, _ = render(sensor, R, t)
        tifffile.imwrite(tmp_path / f"t/{k}.tiff", img)
        images.append(ImageEntry(str(k), "thermal", f"t/{k}.tiff", R, t))
    return pts, CameraSet({"thermal": sensor}, images, root=tmp_path)


@pytest.mark.parametrize("max_distance", [0.3, None])
def test_ray_method_on_a_mesh_matches_the_numpy_reference(tmp_path, max_distance):
    pts, cameras = random_box(tmp_path, 5)
    mesh = box_mesh()
    r = thermogis.fuse(Cloud(xyz=pts), cameras, method="ray", max_distance=max_distance,
                       mesh=mesh, max_incidence=None)
    ref = fuse_reference(pts, cameras, "ray", max_distance, mesh=mesh)
    same = r.count == ref["count"]
    assert same.mean() > 0.999
    both = same & (r.count > 0)
    assert both.sum() > 0.5 * len(pts)
    for k in ("mean", "min", "max"):
        np.testing.assert_allclose(getattr(r, k)[both], ref[k][both], atol=1e-4, err_msg=k)
    np.testing.assert_allclose(r.range[both], ref["range"][both], rtol=1e-5)
