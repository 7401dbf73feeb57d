"""The flight-plan study through the provider: one quick experiment, and bad parameters."""

from __future__ import annotations

import json

import pytest

pytest.importorskip("qgis.core", reason="needs QGIS' Python bindings (Debian: python3-qgis)")
pytest.importorskip("thermogis.study", reason="the study (issue 7) is not in this thermogis yet")
from qgis.core import QgsProcessingException  # noqa: E402

from conftest import run_alg  # noqa: E402


def test_one_quick_experiment(tmp_path):
    results, _ = run_alg("thermogis:study", {
        "EXPERIMENTS": "campus:45:grid:60", "THRESHOLDS": "0.3,none", "QUICK": True,
        "OUTPUT": str(tmp_path / "study")})
    assert results["COUNT"] == 1
    doc = json.loads((tmp_path / "study" / "report.json").read_text())
    assert doc["quick"] is True and doc["thresholds"] == ["0.3", "none"]
    (exp,) = doc["experiments"]
    e = exp["experiment"]
    assert (e["style"], e["camera_angle_deg"], e["pattern"], e["altitude_m"]) == \
        ("campus", 45.0, "grid", 60.0)
    assert set(exp["sweep"]) == {"0.3", "none"} and exp["images"] > 0
    assert "campus" in results["RECOMMENDATION"]
    assert (tmp_path / "study" / "report.md").is_file()


def test_bad_study_parameters(tmp_path):
    with pytest.raises(QgsProcessingException, match="Study: bad experiment 'campus:45'"):
        run_alg("thermogis:study", {"EXPERIMENTS": "campus:45", "OUTPUT": str(tmp_path / "s")})
    with pytest.raises(QgsProcessingException,
                       match="Study: 'x' is not a number of metres or 'none'"):
        run_alg("thermogis:study", {"THRESHOLDS": "0.3,x", "OUTPUT": str(tmp_path / "s")})
    assert not (tmp_path / "s").exists()


def test_evaluate_errors(tmp_path):
    with pytest.raises(QgsProcessingException, match="Evaluate: the fused cloud .* does not"):
        run_alg("thermogis:evaluate", {"INPUT": str(tmp_path / "fused.laz"),
                                       "OUTPUT": str(tmp_path / "ev")})
    (tmp_path / "fused.laz").write_bytes(b"not a point cloud")
    with pytest.raises(QgsProcessingException, match="Evaluate a fused cloud: .*fused.laz"):
        run_alg("thermogis:evaluate", {"INPUT": str(tmp_path / "fused.laz"),
                                       "OUTPUT": str(tmp_path / "ev")})
    assert not (tmp_path / "ev").exists()
