"""One meaning for ``max_distance`` in both methods (issue 12, item 3).

Both measure how far a point lies behind the surface the camera sees, along the point's line of
sight; the ray method gives a pixel to the point nearest its hit whose splat footprint covers
it. A point on the visible surface is then at distance ≈ 0 however sparse the cloud is.
"""

import numpy as np
import pytest

import thermogis
from support.reference import fuse_reference
from support.scene import ROOF, box_mesh, make_box_scene, random_box_scene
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
    return random_box_scene(tmp_path, seed, ground=5000, face=800, cameras=3,
                            sensor=thermogis.Sensor(120, 96, 140.0, 141.0, 60.3, 47.2))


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
