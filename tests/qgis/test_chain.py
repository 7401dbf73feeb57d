"""The user's chain in QGIS: demo survey → fuse, through processing.run (needs the simulator)."""

from __future__ import annotations

import dataclasses
import json
import math

import pytest

pytest.importorskip("qgis.core", reason="needs QGIS' Python bindings (Debian: python3-qgis)")
survey = pytest.importorskip("thermogis.simulate.survey",
                             reason="the simulator (issue 3) is not in this thermogis yet")
import laspy  # noqa: E402
from qgis.core import QgsPointCloudAttributeByRampRenderer, QgsProcessingFeedback  # noqa: E402

from conftest import run_alg  # noqa: E402


@pytest.fixture()
def quick_survey(monkeypatch):
    """The demo's survey with a coarser cloud, fewer images and no RGB images: test speed."""
    quick = dataclasses.make_dataclass(
        "QuickSurveyConfig",
        [("spacing", float, 1.0), ("write_rgb", bool, False), ("front_overlap", float, 0.5),
         ("side_overlap", float, 0.4)],
        bases=(survey.SurveyConfig,))
    monkeypatch.setattr(survey, "SurveyConfig", quick)


def test_demo_survey_then_fuse(quick_survey, tmp_path, project):
    results, _ = run_alg("thermogis:demosurvey", {"STYLE": 0, "OUTPUT": str(tmp_path / "survey")})
    assert results["CLOUD"] == str(tmp_path / "survey" / "cloud.laz")
    assert (tmp_path / "survey" / "cameras.json").is_file()
    (rgb,) = project.mapLayersByName("demo survey cloud")
    assert rgb.isValid() and rgb.crs().authid() == "EPSG:25832"
    assert "Red" in [a.name() for a in rgb.attributes().attributes()]
    n = len(laspy.read(results["CLOUD"]).points)
    assert rgb.pointCount() == n

    feedback = QgsProcessingFeedback()
    fused, _ = run_alg("thermogis:fuse", {"CLOUD": results["CLOUD"],
                                          "CAMERAS": results["CAMERAS"],
                                          "OUTPUT": str(tmp_path / "fused.laz")}, feedback)
    assert fused["OBSERVED"] > 0.5 * n
    assert math.isfinite(fused["SAV"]) and fused["SAV"] >= 0
    (layer,) = project.mapLayersByName("fused")
    assert layer.isValid() and layer.crs().authid() == "EPSG:25832"
    assert layer.pointCount() == n
    assert isinstance(layer.renderer(), QgsPointCloudAttributeByRampRenderer)
    assert "SAV" in feedback.textLog()

    # … → evaluate, against the simulation's truth
    ev, _ = run_alg("thermogis:evaluate", {"INPUT": str(tmp_path / "fused.laz"),
                                           "TRUTH": str(tmp_path / "survey"),
                                           "OUTPUT": str(tmp_path / "evaluation")})
    assert ev["POINTS"] == n
    assert ev["SAV"] == pytest.approx(fused["SAV"], rel=1e-4)  # the same SAV as fuse reports
    assert 0.0 < ev["RMSE"] < 3.0 and abs(ev["BIAS"]) < ev["RMSE"] + 1e-9
    report = json.loads((tmp_path / "evaluation" / "report.json").read_text())
    assert report["groups"]["all buildings with surroundings"]["sav"] == pytest.approx(ev["SAV"])
    assert (tmp_path / "evaluation" / "report.md").is_file()


def test_demo_survey_then_check_poses(quick_survey, tmp_path, project):
    """The simulator's true poses see the simulated cloud: every image looks at the district."""
    from thermogis.cameras import read_cameras

    results, _ = run_alg("thermogis:demosurvey", {"STYLE": 0, "LOAD": False,
                                                  "OUTPUT": str(tmp_path / "survey")})
    check, _ = run_alg("thermogis:checkposes", {
        "INPUT": results["CAMERAS"], "CLOUD": results["CLOUD"],
        "POSITIONS": str(tmp_path / "cameras.gpkg")})
    cams = read_cameras(results["CAMERAS"])
    assert check["CHECKED"] == len(cams.images) > 0
    assert 0.0 < check["MIN_IN_FRAME"] <= 1.0
    (layer,) = project.mapLayersByName("checked cameras")
    assert layer.crs().authid() == "EPSG:25832" and layer.featureCount() == len(cams.images)
    assert layer.renderer().classAttribute() == "in_frame"
    heights = [f.geometry().constGet().z() for f in layer.getFeatures()]
    centres = [im.center + cams.offset for im in cams.images]
    assert sorted(heights) == pytest.approx(sorted(c[2] for c in centres), abs=1e-6)
