"""Threshold sweep: one pass equals separate fusions at every threshold (issue 7, item 2)."""

from __future__ import annotations

import numpy as np
import pytest

import thermogis
from support.scene import box_mesh, make_box_scene, thermal_sensor
from thermogis.errors import InputError
from thermogis.fusion import fuse, fuse_sweep

ARRAYS = ("mean", "sd", "count", "min", "max", "angle", "range")


@pytest.fixture(scope="module")
def box(tmp_path_factory):
    d = tmp_path_factory.mktemp("sweep")
    # A half-size sensor keeps the ray method's 6 separate fusions fast.
    make_box_scene(d, spacing=0.3, n_cameras=6, sensor=thermal_sensor(320, 256, 545.0))
    return thermogis.read_cloud(d / "cloud.laz"), thermogis.read_cameras(d / "cameras.json")


@pytest.mark.parametrize("method, with_mesh", [("zbuffer", False), ("ray", False), ("ray", True)])
def test_the_sweep_equals_separate_fusions(box, method, with_mesh):
    cloud, cameras = box
    mesh = None
    if with_mesh:
        v, f = box_mesh()
        mesh = (v + cameras.offset, f)
    thresholds = (0.1, 0.2, 0.3, 0.4, 0.5, None)
    sweep = fuse_sweep(cloud, cameras, method=method, mesh=mesh, batch_size=4)
    assert list(sweep) == list(thresholds)
    totals = []
    for t in thresholds:
        one = fuse(cloud, cameras, method=method, max_distance=t, mesh=mesh, batch_size=4)
        s = sweep[t]
        assert s.max_distance == t and s.method == method
        for name in ARRAYS:
            np.testing.assert_array_equal(getattr(s, name), getattr(one, name),
                                          err_msg=f"{method} {t} {name}")
        assert s.observations_per_image == one.observations_per_image
        assert (s.sav, s.emd) == (one.sav, one.emd) or (np.isnan(s.emd) and np.isnan(one.emd))
        totals.append(int(s.count.sum()))
    # Every threshold keeps at least the observations of a tighter one, and the thresholds do
    # cut: with none, occluded points take the box's values. (On the mesh a pixel's hit lies on
    # the visible face, so the ray method picks hidden points only at the box's foot and edges:
    # there the cut barely moves the spread.)
    assert totals == sorted(totals)
    assert totals[0] < totals[-1]
    if not with_mesh:
        assert sweep[None].sav > sweep[0.1].sav


def test_sweep_arguments(box):
    cloud, cameras = box
    r = fuse_sweep(cloud, cameras, thresholds=[0.3, 0.3, None])
    assert list(r) == [0.3, None]
    with pytest.raises(InputError, match="max_distance must be a non-negative"):
        fuse_sweep(cloud, cameras, thresholds=[0.2, -1.0])
    with pytest.raises(InputError, match="no thresholds"):
        fuse_sweep(cloud, cameras, thresholds=[])
