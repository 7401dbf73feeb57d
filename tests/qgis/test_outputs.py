"""The plugin writes through the package's guarded writer: a folder holding a user's notes and an
earlier result is refused by the algorithms (through processing.run) and left byte-identical."""

from __future__ import annotations

import hashlib
from pathlib import Path

import laspy
import numpy as np
import pytest

pytest.importorskip("qgis.core", reason="needs QGIS' Python bindings (Debian: python3-qgis)")
from qgis.core import QgsProcessingException  # noqa: E402

import thermogis  # noqa: E402
from conftest import run_alg  # noqa: E402
from support.scene import make_box_scene  # noqa: E402


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    out = tmp_path_factory.mktemp("scene")
    make_box_scene(out, spacing=1.0, n_cameras=3)
    cloud = thermogis.read_cloud(out / "cloud.laz")
    thermogis.write_cloud(out / "fused.laz", cloud,
                          thermogis.fuse(cloud, thermogis.read_cameras(out / "cameras.json")))
    return out


@pytest.fixture()
def earlier(tmp_path) -> Path:
    """A folder holding the user's notes and an earlier fused.laz."""
    d = tmp_path / "earlier"
    d.mkdir()
    (d / "notes.txt").write_text("my notes")
    (d / "fused.laz").write_bytes(b"an earlier result")
    return d


def snapshot(root: Path) -> dict[str, str]:
    return {str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
            if p.is_file() else "<dir>" for p in sorted(root.rglob("*"))}


def test_demo_survey_into_a_folder_with_notes_and_an_earlier_file_is_refused(earlier, project):
    before = snapshot(earlier)
    with pytest.raises(QgsProcessingException, match="already holds fused.laz, notes.txt"):
        run_alg("thermogis:demosurvey", {"STYLE": 0, "LOAD": False, "OUTPUT": str(earlier)})
    assert snapshot(earlier) == before


def test_fuse_onto_an_earlier_result_is_refused(scene, earlier, project):
    before, inputs = snapshot(earlier), snapshot(scene)
    with pytest.raises(QgsProcessingException, match="fused.laz: already exists"):
        run_alg("thermogis:fuse", {"CLOUD": str(scene / "cloud.laz"),
                                   "CAMERAS": str(scene / "cameras.json"), "LOAD": False,
                                   "OUTPUT": str(earlier / "fused.laz")})
    # its EPT copy into the folder is refused as well, before any fusion
    with pytest.raises(QgsProcessingException, match="already holds fused.laz, notes.txt"):
        run_alg("thermogis:fuse", {"CLOUD": str(scene / "cloud.laz"),
                                   "CAMERAS": str(scene / "cameras.json"), "LOAD": False,
                                   "OUTPUT": str(earlier.parent / "new.laz"),
                                   "EPT": str(earlier)})
    assert snapshot(earlier) == before and snapshot(scene) == inputs
    assert not (earlier.parent / "new.laz").exists()


def test_export_ept_into_a_folder_with_notes_and_an_earlier_file_is_refused(scene, earlier,
                                                                          project):
    before = snapshot(earlier)
    with pytest.raises(QgsProcessingException, match="already holds fused.laz, notes.txt"):
        run_alg("thermogis:exportept", {"INPUT": str(scene / "fused.laz"), "LOAD": False,
                                        "OUTPUT": str(earlier)})
    assert snapshot(earlier) == before


def test_a_cancelled_evaluate_removes_only_what_it_wrote(scene, earlier, project):
    from qgis.core import QgsProcessingFeedback

    class CancelAtFigures(QgsProcessingFeedback):
        def setProgress(self, value):  # noqa: N802 - QGIS API
            super().setProgress(value)
            if value >= 100:  # evaluate reports 1.0 after writing every file
                self.cancel()

    before = snapshot(earlier)
    with pytest.raises(QgsProcessingException, match="cancelled"):
        run_alg("thermogis:evaluate", {"INPUT": str(scene / "fused.laz"),
                                       "OUTPUT": str(earlier)}, feedback=CancelAtFigures())
    assert snapshot(earlier) == before


def test_fuse_with_overwrite_replaces_the_earlier_result_and_nothing_else(scene, earlier,
                                                                          project):
    import laspy

    notes = (earlier / "notes.txt").read_bytes()
    params = {"CLOUD": str(scene / "cloud.laz"), "CAMERAS": str(scene / "cameras.json"),
              "LOAD": False, "OUTPUT": str(earlier / "fused.laz")}
    results, _ = run_alg("thermogis:fuse", {**params, "OVERWRITE": True})
    fused = laspy.read(earlier / "fused.laz")  # the earlier bytes were not a LAZ
    assert results["OBSERVED"] == int((fused.thermal_count > 0).sum()) > 0
    assert (earlier / "notes.txt").read_bytes() == notes
    assert sorted(p.name for p in earlier.iterdir()) == ["fused.laz", "notes.txt"]
    # a folder is never replaced: the EPT copy into the folder is still refused
    with pytest.raises(QgsProcessingException, match="already holds fused.laz, notes.txt"):
        run_alg("thermogis:fuse", {**params, "OUTPUT": str(earlier.parent / "new.laz"),
                                   "EPT": str(earlier), "OVERWRITE": True})


def test_classify_onto_an_earlier_result_is_refused_and_overwrite_replaces_it(scene, earlier,
                                                                               project):
    before = snapshot(earlier)
    params = {"INPUT": str(scene / "fused.laz"), "LOAD": False,
              "OUTPUT": str(earlier / "fused.laz")}
    with pytest.raises(QgsProcessingException, match="fused.laz: already exists"):
        run_alg("thermogis:classify", params)
    assert snapshot(earlier) == before
    # the EPT copy into a folder holding other files is refused before any work
    with pytest.raises(QgsProcessingException, match="already holds fused.laz, notes.txt"):
        run_alg("thermogis:classify", {**params, "OUTPUT": str(earlier.parent / "c.laz"),
                                       "EPT": str(earlier)})
    assert snapshot(earlier) == before and not (earlier.parent / "c.laz").exists()
    results, _ = run_alg("thermogis:classify", {**params, "OVERWRITE": True})
    las = laspy.read(earlier / "fused.laz")  # the earlier bytes were not a LAZ
    assert results["BUILDINGS"] == int(np.asarray(las["building_id"]).max())
    assert sorted(p.name for p in earlier.iterdir()) == ["fused.laz", "notes.txt"]
