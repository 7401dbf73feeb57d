"""Render the README's QGIS screenshots headless (QT_QPA_PLATFORM=offscreen) into docs/img/.

Run with the QGIS venv: ``.venv-qgis/bin/python scripts/qgis_screenshots.py``. It registers the
Thermogis provider, grabs the Processing toolbox and the fuse dialog off-screen, runs the demo
survey (the analytic box scene where the simulator is not installed) and the fuse algorithm
through ``processing.run``, and renders the fused EPT layer with QgsMapRendererParallelJob.
"""

from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path

os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")
if Path("/usr/share/proj/proj.db").is_file():
    os.environ.setdefault("PROJ_DATA", "/usr/share/proj")

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "qgis_plugin"))

from qgis.core import (  # noqa: E402
    QgsApplication,
    QgsMapRendererParallelJob,
    QgsMapSettings,
    QgsProcessingContext,
    QgsProcessingFeedback,
    QgsProject,
)
from qgis.PyQt.QtCore import QObject, QSize, pyqtSignal  # noqa: E402
from qgis.PyQt.QtGui import QColor  # noqa: E402
from qgis.testing import start_app  # noqa: E402

APP = start_app()
sys.path.append(os.path.join(QgsApplication.pkgDataPath(), "python", "plugins"))

from qgis.gui import QgsBrowserGuiModel, QgsMapCanvas, QgsMessageBar  # noqa: E402


class Iface(QObject):
    """Just enough of QgisInterface for the Processing toolbox and dialog."""

    currentLayerChanged = pyqtSignal(object)

    def __init__(self) -> None:
        super().__init__()
        self._canvas = QgsMapCanvas()
        self._bar = QgsMessageBar()
        self._browser = QgsBrowserGuiModel()

    def mapCanvas(self) -> QgsMapCanvas:  # noqa: N802
        """An off-screen canvas."""
        return self._canvas

    def messageBar(self) -> QgsMessageBar:  # noqa: N802
        """A message bar nobody sees."""
        return self._bar

    def browserModel(self) -> QgsBrowserGuiModel:  # noqa: N802
        """The browser model file widgets use."""
        return self._browser

    def iconSize(self, dock: bool = False) -> QSize:  # noqa: N802
        """Toolbar icon size."""
        return QSize(16, 16)

    def __getattr__(self, name: str):  # noqa: ANN204
        return lambda *a, **k: None


def main() -> None:
    """Render the three screenshots."""
    import qgis.utils

    qgis.utils.iface = Iface()
    from processing.core.Processing import Processing

    Processing.initialize()
    import processing
    from processing.gui.AlgorithmDialog import AlgorithmDialog
    from processing.gui.ProcessingToolbox import ProcessingToolbox
    from thermogis_qgis.processing_provider.provider import Provider

    provider = Provider()
    QgsApplication.processingRegistry().addProvider(provider)
    img = ROOT / "docs" / "img"
    img.mkdir(parents=True, exist_ok=True)

    toolbox = ProcessingToolbox()
    toolbox.searchBox.setText("thermogis")
    toolbox.resize(460, 340)
    toolbox.show()
    APP.processEvents()
    toolbox.algorithmTree.expandAll()
    APP.processEvents()
    toolbox.grab().save(str(img / "qgis-toolbox.png"))

    alg = QgsApplication.processingRegistry().createAlgorithmById("thermogis:fuse")
    dialog = AlgorithmDialog(alg, False, None)
    dialog.resize(900, 600)
    dialog.show()
    APP.processEvents()
    dialog.grab().save(str(img / "qgis-fuse-dialog.png"))

    work = Path(tempfile.mkdtemp(prefix="thermogis-shots-"))
    project = QgsProject.instance()
    context = QgsProcessingContext()
    context.setProject(project)
    feedback = QgsProcessingFeedback()
    try:
        survey = processing.run("thermogis:demosurvey",
                                {"OUTPUT": str(work / "survey"), "LOAD": False},
                                context=context, feedback=feedback)
        cloud, cameras = survey["CLOUD"], survey["CAMERAS"]
    except Exception as e:  # noqa: BLE001 - simulator not installed: the analytic scene
        print(f"demo survey unavailable ({e}); using the box scene")
        sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
        from support.scene import make_box_scene

        make_box_scene(work / "survey", spacing=0.15, n_cameras=16)
        cloud, cameras = str(work / "survey" / "cloud.laz"), str(work / "survey" / "cameras.json")
    processing.run("thermogis:fuse", {"CLOUD": cloud, "CAMERAS": cameras,
                                      "OUTPUT": str(work / "fused.laz")},
                   context=context, feedback=feedback)
    (layer,) = project.mapLayersByName("fused")
    layer.renderer().setPointSize(3)
    settings = QgsMapSettings()
    settings.setLayers([layer])
    settings.setDestinationCrs(layer.crs())
    settings.setExtent(layer.extent().buffered(1.0))
    settings.setOutputSize(QSize(720, 560))
    settings.setBackgroundColor(QColor("white"))
    job = QgsMapRendererParallelJob(settings)
    job.start()
    job.waitForFinished()
    job.renderedImage().save(str(img / "qgis-fused-map.png"))
    print(f"wrote {img}/qgis-toolbox.png, qgis-fuse-dialog.png, qgis-fused-map.png "
          f"({layer.name()}: {layer.pointCount()} points, {layer.crs().authid()})")


if __name__ == "__main__":
    main()
