"""Flight planner: headings, tilt, overlaps and footprints on flat ground."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from thermogis.errors import InputError
from thermogis.simulate.flight import camera_rotation, flight, footprint, spacings
from thermogis.simulate.sensor import thermal_sensor

AREA = (-60.0, -50.0, 60.0, 50.0)


def test_grid_has_four_headings_and_the_camera_tilt():
    f = flight(AREA, "grid", altitude=60, camera_angle=30)
    assert sorted(np.unique(f.heading).tolist()) == [0.0, 90.0, 180.0, 270.0]
    axis = f.R[:, 2, :]  # camera z in world coordinates
    tilt = np.degrees(np.arccos(-axis[:, 2]))
    assert np.allclose(tilt, 30.0)
    # The camera looks forward: its axis' horizontal part points along the heading.
    psi = np.radians(f.heading)
    fwd = np.column_stack([np.sin(psi), np.cos(psi)])
    assert np.allclose(np.einsum("ij,ij->i", axis[:, :2], fwd), math.sin(math.radians(30)))
    assert np.allclose(f.centers[:, 2], 60.0)
    assert np.all(np.diff(f.times) > 0)
    for R in f.R:
        assert np.allclose(R @ R.T, np.eye(3)) and np.linalg.det(R) == pytest.approx(1.0)


def test_y_pattern_headings():
    f = flight(AREA, "y", altitude=35, camera_angle=45)
    assert sorted(np.unique(f.heading).tolist()) == [0.0, 120.0, 240.0]


def test_overlaps_along_and_across_track():
    s = thermal_sensor()
    f = flight(AREA, "grid", altitude=60, camera_angle=30, front_overlap=0.8, side_overlap=0.7)
    front, side, along, across = spacings(s, 60, 30, 0.8, 0.7)
    # Published footprint of a 640 px, 13 mm (17 µm) camera at 60 m, nadir: 50.2 m wide.
    _, _, _, w_nadir = spacings(s, 60, 0, 0.0, 0.0)
    assert w_nadir == pytest.approx(640 * 0.017 / 13 * 60, rel=1e-9)
    assert 1 - front / along == pytest.approx(0.8)
    assert 1 - side / across == pytest.approx(0.7)
    # Consecutive images of one line are one front spacing apart.
    same = f.line[1:] == f.line[:-1]
    step = np.linalg.norm(np.diff(f.centers, axis=0), axis=1)[same]
    assert np.allclose(step, front)
    # Along-track footprint through the centre column, intersected with the next image.
    fp0 = footprint(s, f.R[0], f.t[0])
    fp1 = footprint(s, f.R[1], f.t[1])
    top0, bot0 = 0.5 * (fp0[0] + fp0[1]), 0.5 * (fp0[2] + fp0[3])
    top1 = 0.5 * (fp1[0] + fp1[1])
    length = np.linalg.norm(top0 - bot0)
    assert length == pytest.approx(along, rel=1e-6)
    assert 1 - np.linalg.norm(top1 - top0) / length == pytest.approx(0.8, abs=1e-6)
    # Adjacent lines of the same heading are one side spacing apart.
    c = f.centers
    lines = [c[f.line == k].mean(axis=0) for k in (0, 2)]
    assert np.linalg.norm(lines[1][:2] - lines[0][:2]) == pytest.approx(2 * side, rel=1e-6)


def test_footprint_corners_project_to_the_image_corners():
    s = thermal_sensor()
    R = camera_rotation(37.0, 30.0)
    t = -R @ np.array([5.0, -3.0, 60.0])
    fp = footprint(s, R, t)
    uv, _ = cv2.projectPoints(fp, cv2.Rodrigues(R)[0], t, s.K, np.zeros(5))
    expect = np.array([[-0.5, -0.5], [639.5, -0.5], [639.5, 511.5], [-0.5, 511.5]])
    assert np.allclose(uv.reshape(4, 2), expect, atol=1e-6)
    assert np.allclose(fp[:, 2], 0.0)


def test_every_ground_point_is_seen_from_every_heading():
    s = thermal_sensor()
    f = flight(AREA, "grid", altitude=60, camera_angle=30)
    g = np.stack(np.meshgrid(np.linspace(-60, 60, 13), np.linspace(-50, 50, 11)), -1).reshape(-1, 2)
    pts = np.column_stack([g, np.zeros(len(g))])
    for heading in (0.0, 90.0, 180.0, 270.0):
        seen = np.zeros(len(pts), int)
        for i in np.flatnonzero(f.heading == heading):
            uv, _ = cv2.projectPoints(pts, cv2.Rodrigues(f.R[i])[0], f.t[i], s.K, np.zeros(5))
            uv = uv.reshape(-1, 2)
            seen += ((uv[:, 0] > -0.5) & (uv[:, 0] < 639.5) & (uv[:, 1] > -0.5)
                     & (uv[:, 1] < 511.5))
        assert seen.min() >= 2


def test_bad_parameters_are_user_errors():
    with pytest.raises(InputError):
        flight(AREA, "spiral")
    with pytest.raises(InputError):
        flight(AREA, front_overlap=1.0)
    with pytest.raises(InputError, match="horizon"):
        flight(AREA, camera_angle=80)
