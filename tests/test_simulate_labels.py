"""The simulated survey's per-pixel class truth (truth/labels) against the renderer."""

from __future__ import annotations

import numpy as np

from thermogis.classes import CLASS_NAMES, NO_SURFACE
from thermogis.simulate.survey import read_labels


def test_thermal_labels_are_the_hit_faces_components(tiny_survey):
    comp = np.load(tiny_survey / "truth" / "faces.npz")["component"]
    frames = sorted((tiny_survey / "truth" / "pixels").glob("*.npz"))
    assert len(frames) == 3  # frames 1, 7, 13
    for f in frames:
        face = np.load(f)["face"]
        lab = read_labels(tiny_survey / "truth" / "labels" / "thermal" / f"{f.stem}.png")
        assert lab.shape == (512, 640)
        np.testing.assert_array_equal(lab, np.where(face >= 0, comp[np.maximum(face, 0)],
                                                    NO_SURFACE))


def test_rgb_labels_match_a_fresh_render_of_the_true_pose(tiny_survey):
    from thermogis import _fusion
    from thermogis.camera import sensor_array
    from thermogis.cameras import read_cameras
    from thermogis.simulate import district

    cams = read_cameras(tiny_survey / "truth" / "cameras.json")
    rgb = [im for im in cams.images if im.sensor == "rgb"]
    n_rgb = len(list((tiny_survey / "rgb").glob("*.jpg")))
    assert len(rgb) == n_rgb == len(list((tiny_survey / "truth" / "labels" / "rgb").iterdir()))
    d = district("campus", 3)
    scene = _fusion.RenderScene(d.vertices, d.triangles)
    im = rgb[len(rgb) // 2]
    _, face, _, _ = scene.render(sensor_array(cams.sensors["rgb"]), im.R, im.t)
    lab = read_labels(tiny_survey / "truth" / "labels" / "rgb" / f"{im.path[-8:-4]}.png")
    assert lab.shape == (96, 128)
    np.testing.assert_array_equal(lab, np.where(face >= 0, d.component[np.maximum(face, 0)],
                                                NO_SURFACE))
    codes = set(np.unique(lab).tolist())
    assert codes <= set(CLASS_NAMES) | {NO_SURFACE} and len(codes) >= 4
