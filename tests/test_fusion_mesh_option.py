"""A mesh given to the zbuffer method is ignored, and the user is told (issue 12, item 11)."""

import warnings

import numpy as np
import pytest
from click.testing import CliRunner

import thermogis
from support.scene import box_mesh, make_box_scene
from thermogis.cli import main
from thermogis.ply import write_ply


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    d = tmp_path_factory.mktemp("mesh_option")
    make_box_scene(d, spacing=1.0, n_cameras=3)
    cloud, cameras = thermogis.read_cloud(d / "cloud.laz"), thermogis.read_cameras(d / "cameras.json")
    v, f = box_mesh()
    write_ply(d / "mesh.ply", {"x": v[:, 0] + cameras.offset[0], "y": v[:, 1] + cameras.offset[1],
                               "z": v[:, 2] + cameras.offset[2]}, f)
    return d, cloud, cameras, (v + cameras.offset, f)


def test_zbuffer_with_a_mesh_warns_and_ignores_it(scene):
    _, cloud, cameras, mesh = scene
    with pytest.warns(UserWarning, match="mesh is ignored.*ray"):
        with_mesh = thermogis.fuse(cloud, cameras, method="zbuffer", mesh=mesh)
    plain = thermogis.fuse(cloud, cameras, method="zbuffer")
    np.testing.assert_array_equal(with_mesh.count, plain.count)
    np.testing.assert_array_equal(with_mesh.mean, plain.mean)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the ray method uses it: no warning
        thermogis.fuse(cloud, cameras, method="ray", mesh=mesh)


def test_fuse_command_tells_that_zbuffer_ignores_the_mesh(scene, tmp_path):
    d, *_ = scene
    r = CliRunner().invoke(main, ["fuse", "--cloud", str(d / "cloud.laz"), "--cameras",
                                  str(d / "cameras.json"), "--mesh", str(d / "mesh.ply"),
                                  "--out", str(tmp_path / "out.laz"), "--quiet"])
    assert r.exit_code == 0, r.output
    lines = [ln for ln in r.output.splitlines() if ln.startswith("warning:")]
    assert len(lines) == 1 and "mesh is ignored" in lines[0], r.output
