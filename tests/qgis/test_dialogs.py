"""The dialogs and the toolbox as an analyst sees them (issue 20 item 5), rendered headless.

QGIS' own ``AlgorithmDialog`` is built offscreen for every algorithm: labels and browse buttons
must fit its default size, help texts must show whole, and the toolbox must list the steps in
workflow order.
"""

from __future__ import annotations

import html
import importlib
import re

import pytest

pytest.importorskip("qgis.core", reason="needs QGIS' Python bindings (Debian: python3-qgis)")
from processing.gui.AlgorithmDialog import AlgorithmDialog  # noqa: E402
from qgis.core import QgsApplication, QgsProcessing, QgsProcessingFeedback  # noqa: E402
from qgis.gui import QgsProcessingToolboxModel, QgsProcessingToolboxProxyModel  # noqa: E402
from qgis.PyQt.QtCore import QPoint  # noqa: E402
from qgis.PyQt.QtGui import QTextDocument  # noqa: E402
from qgis.PyQt.QtWidgets import QLabel, QLineEdit, QScrollArea, QToolButton  # noqa: E402
from thermogis_qgis.processing_provider import base, provider  # noqa: E402

from conftest import run_alg  # noqa: E402
from support.scene import make_box_scene  # noqa: E402


def algorithms():
    return QgsApplication.processingRegistry().providerById("thermogis").algorithms()


def open_dialog(alg):
    dialog = AlgorithmDialog(alg.create(), False, None)
    dialog.show()
    QgsApplication.processEvents()
    return dialog


def parameter_areas(dialog):
    """The visible scroll areas that hold parameter labels."""
    return [a for a in dialog.findChildren(QScrollArea)
            if a.isVisible() and a.widget() is not None and a.widget().findChildren(QLabel)]


def test_safe_html_escapes_text_and_keeps_the_markup():
    assert base.safe_html("id (< 0: none) & <b>bold</b><br>&lt;stem&gt; a>b") == \
        "id (&lt; 0: none) &amp; <b>bold</b><br>&lt;stem&gt; a&gt;b"


def test_help_with_a_less_than_sign_is_shown_whole():
    for alg in algorithms():
        doc = QTextDocument()
        doc.setHtml(alg.shortHelpString())
        shown = "".join(doc.toPlainText().split())
        # the help's text: its real tags removed, its escapes read back
        text = html.unescape(re.sub(r"<[^>]*>", " ", alg.shortHelpString()))
        assert shown == "".join(text.split()), alg.name()
    evaluate = QgsApplication.processingRegistry().algorithmById("thermogis:evaluate")
    doc = QTextDocument()
    doc.setHtml(evaluate.shortHelpString())
    plain = doc.toPlainText()
    assert "building id (< 0: not a building)" in plain and "Report folder" in plain
    assert "the seed" not in plain and "Hou (2021)" in plain


def test_no_parameter_label_says_optional_itself():
    # QGIS appends "[optional]"; "(optional)" in the label showed "(optional) [optional]"
    labels = [f"{alg.name()}: {p.description()}" for alg in algorithms()
              for p in alg.parameterDefinitions() if "optional" in p.description().lower()]
    assert labels == []


def test_no_help_or_label_says_the_seed():
    texts = [alg.shortHelpString() for alg in algorithms()]
    texts += [p.description() for alg in algorithms() for p in alg.parameterDefinitions()]
    assert [t for t in texts if "seed's" in t or "the seed" in t] == []


def test_toolbox_lists_the_algorithms_in_workflow_order():
    model = QgsProcessingToolboxProxyModel(None, QgsApplication.processingRegistry())
    model.setFilters(QgsProcessingToolboxProxyModel.FilterToolbox)
    root = [model.index(r, 0) for r in range(model.rowCount())]
    (node,) = [i for i in root if model.data(i) == "Thermogis"]
    shown = []
    for g in range(model.rowCount(node)):
        group = model.index(g, 0, node)
        for a in range(model.rowCount(group)):
            alg_id = model.data(model.index(a, 0, group), QgsProcessingToolboxModel.RoleAlgorithmId)
            shown.append((model.data(group), alg_id))
    workflow = [importlib.import_module(f"{provider.__package__}.{m}").Algorithm.NAME
                for m in provider.ALGORITHMS]
    assert [alg_id for _, alg_id in shown] == [f"thermogis:{n}" for n in workflow]
    assert [g for g, _ in shown][:3] == ["1 · Simulated survey", "2 · Thermal images",
                                         "2 · Thermal images"]


class Log(QgsProcessingFeedback):
    def __init__(self):
        super().__init__()
        self.lines = []

    def setProgressText(self, text):  # noqa: N802 - QGIS API
        self.lines.append(text)


def test_progress_log_gets_about_ten_lines_for_103_frames():
    log = Log()
    callback = base.ThermogisAlgorithm.progress(log)
    for i in range(103):
        assert callback(i / 103, f"simulating frame {i + 1} of 103")
    callback(1.0, "writing cameras.json")
    frames = [line for line in log.lines if line.startswith("simulating")]
    assert 10 <= len(frames) <= 11 and frames[0] == "simulating frame 1 of 103"
    assert log.lines[-1] == "writing cameras.json"  # a new message is logged at once
    assert log.progress() == pytest.approx(100.0)


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    out = tmp_path_factory.mktemp("scene")
    make_box_scene(out, spacing=1.0, n_cameras=3)
    return out


def test_temporary_fused_cloud_is_not_added_as_output(scene, project):
    results, _ = run_alg("thermogis:fuse", {
        "CLOUD": str(scene / "cloud.laz"), "CAMERAS": str(scene / "cameras.json"),
        "OUTPUT": QgsProcessing.TEMPORARY_OUTPUT})
    assert results["OUTPUT"].endswith("OUTPUT.laz")  # QGIS names the temporary file so
    assert [layer.name() for layer in project.mapLayers().values()] == ["fused cloud"]


def test_ept_copy_shows_no_skip_output():
    fuse = QgsApplication.processingRegistry().algorithmById("thermogis:fuse")
    assert not fuse.parameterDefinition("EPT").isDestination()
    dialog = open_dialog(fuse)
    try:
        shown = [e.placeholderText() for e in dialog.findChildren(QLineEdit)]
        assert "[Skip output]" not in shown and "[Save to temporary file]" in shown
    finally:
        dialog.close()


def test_every_dialog_fits_800x600_with_whole_labels_and_browse_buttons(tmp_path):
    for alg in algorithms():
        dialog = open_dialog(alg)
        try:
            hint = dialog.minimumSizeHint()
            assert hint.width() <= 800 and hint.height() <= 600, alg.name()
            assert dialog.width() <= 800 and dialog.height() <= 600, alg.name()
            areas = parameter_areas(dialog)
            assert areas, alg.name()
            for area in areas:
                view = area.viewport()
                assert not area.horizontalScrollBar().isVisible(), alg.name()
                cut = [label.text() for label in area.widget().findChildren(QLabel)
                       if label.isVisible() and label.sizeHint().width() > view.width()]
                assert cut == [], alg.name()
                for button in area.widget().findChildren(QToolButton):
                    if button.isVisible():
                        right = button.mapTo(view, QPoint(button.width(), 0)).x()
                        assert right <= view.width(), (alg.name(), button.toolTip())
            if alg.name() == "fuse":
                assert dialog.grab().save(str(tmp_path / "fuse.png"))
        finally:
            dialog.close()
    assert (tmp_path / "fuse.png").stat().st_size > 10_000
