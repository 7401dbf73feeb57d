"""Render docs/img/qgis-*.png from the real QGIS desktop, under Xvfb.

Run with any Python that has Pillow: ``python3 scripts/qgis_screenshots.py`` (needs ``qgis`` and
``xvfb-run``: ``apt-get install qgis xvfb``, and thermogis importable by QGIS' Python, e.g.
``PYTHONPATH=<venv>/lib/python3.11/site-packages``). It makes a throw-away QGIS profile holding the
plugin from this checkout, starts ``xvfb-run qgis --profiles-path … --code <this file>``, and
inside the desktop this same file runs the analyst's walk-through of docs/qgis.md through the
provider: Demo survey (RGB cloud added, zoomed to), Fuse (the fused EPT added, styled by
thermal_mean, legend in the Layers panel), the Processing Toolbox and the Fuse dialog at its
default size. Each window is grabbed; the PNGs are reduced to 256 colours to stay small.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

# Inside QGIS (``--code``) this file is run from a string: no __file__; the launcher says where.
ROOT = Path(__file__).resolve().parents[1] if "__file__" in globals() else \
    Path(os.environ["THERMOGIS_SHOTS_ROOT"])
IMG = ROOT / "docs" / "img"
SHOTS = ("qgis-toolbox.png", "qgis-rgb-map.png", "qgis-fused-map.png", "qgis-fuse-dialog.png")
SCREEN = (1440, 900)
WINDOW = (1280, 800)


# ------------------------------------------------------------------ outside QGIS: the launcher

def make_profile(base: Path) -> None:
    """A fresh QGIS profile with the checkout's plugin installed and enabled."""
    profile = base / "profiles" / "default"
    plugins = profile / "python" / "plugins"
    plugins.mkdir(parents=True)
    shutil.copytree(ROOT / "qgis_plugin" / "thermogis_qgis", plugins / "thermogis_qgis",
                    ignore=shutil.ignore_patterns("__pycache__"))
    (profile / "QGIS").mkdir()
    (profile / "QGIS" / "QGIS3.ini").write_text(
        "[PythonPlugins]\nthermogis_qgis=true\nprocessing=true\n\n"
        "[qgis]\ncheckVersion=false\nshowTips=false\nshowTips322=false\n"
        "newProjectDefault=false\n\n[core]\nNewsFeed\\httpsfeedqgisorg\\disabled=true\n")


def shrink(path: Path) -> None:
    """Reduce a screenshot to 256 colours (a desktop grab has few): a small PNG."""
    from PIL import Image

    image = Image.open(path).convert("RGB")
    image.quantize(256, method=Image.Quantize.MEDIANCUT).save(path, optimize=True)


def launch() -> int:
    """Start the desktop on a virtual screen with this file as its startup code."""
    if not shutil.which("qgis") or not shutil.which("xvfb-run"):
        print("needs the QGIS desktop and Xvfb: apt-get install qgis xvfb", file=sys.stderr)
        return 2
    base = Path(tempfile.mkdtemp(prefix="thermogis-qgis-profile-"))
    work = Path(tempfile.mkdtemp(prefix="thermogis-shots-"))
    make_profile(base)
    env = dict(os.environ, THERMOGIS_SHOTS_OUT=str(work), THERMOGIS_SHOTS_ROOT=str(ROOT),
               PROJ_DATA="/usr/share/proj")
    env.pop("QT_QPA_PLATFORM", None)
    cmd = ["xvfb-run", "-a", "-s", f"-screen 0 {SCREEN[0]}x{SCREEN[1]}x24",
           "qgis", "--noversioncheck", "--nologo", "--profiles-path", str(base),
           "--code", str(ROOT / "scripts" / "qgis_screenshots.py")]
    desktop = subprocess.Popen(cmd, env=env, start_new_session=True)
    try:
        desktop.wait(timeout=1200)
    except subprocess.TimeoutExpired:
        os.killpg(desktop.pid, signal.SIGTERM)  # xvfb-run, Xvfb and QGIS: one session
        desktop.wait()
    finally:
        shutil.rmtree(base, ignore_errors=True)
    missing = [s for s in SHOTS if not (work / s).is_file()]
    if missing:
        print(f"QGIS did not write {', '.join(missing)}; see {work}/error.txt", file=sys.stderr)
        return 1
    IMG.mkdir(parents=True, exist_ok=True)
    for name in SHOTS:
        shutil.copyfile(work / name, IMG / name)
        shrink(IMG / name)
        print(f"{IMG / name}: {(IMG / name).stat().st_size // 1024} kB")
    print((work / "log.txt").read_text())
    shutil.rmtree(work, ignore_errors=True)
    return 0


# ------------------------------------------------------------------ inside the QGIS desktop

def settle(seconds: float) -> None:
    """Let the desktop repaint (map canvases render in the background)."""
    import time

    from qgis.PyQt.QtWidgets import QApplication

    end = time.time() + seconds
    while time.time() < end:
        QApplication.processEvents()
        time.sleep(0.05)


def wait_for_canvas(canvas: Any) -> None:
    """Wait until the canvas has finished rendering."""
    settle(1.0)
    for _ in range(600):
        if not canvas.isDrawing():
            break
        settle(0.1)
    settle(1.0)


def show_only(project: Any, iface: Any, layer: Any) -> None:
    """Make ``layer`` the only visible layer, current in the Layers panel, and zoom to it."""
    root = project.layerTreeRoot()
    for node in root.findLayers():
        node.setItemVisibilityChecked(node.layerId() == layer.id())
    iface.setActiveLayer(layer)
    iface.layerTreeView().expandAll()  # the legend (colour ramp in °C) shows under the layer
    canvas = iface.mapCanvas()
    canvas.setExtent(layer.extent().buffered(2.0))
    canvas.refresh()
    wait_for_canvas(canvas)


def walk_through(out: Path) -> None:
    """The analyst's steps of docs/qgis.md, with a screenshot after each."""
    import processing
    import qgis.utils
    from qgis.core import QgsProcessingContext, QgsProcessingFeedback, QgsProject
    from qgis.PyQt.QtWidgets import QApplication, QDialog, QDockWidget, QLineEdit, QTreeView

    iface = qgis.utils.iface
    log = open(out / "log.txt", "w", encoding="utf-8")  # noqa: SIM115 - closed at the end
    window = iface.mainWindow()
    window.showNormal()
    window.move(0, 0)
    window.resize(*WINDOW)
    for w in QApplication.topLevelWidgets():  # tips, news: whatever a fresh profile pops up
        if isinstance(w, QDialog) and w.isVisible():
            w.close()
    if "thermogis_qgis" not in qgis.utils.active_plugins:
        qgis.utils.loadPlugin("thermogis_qgis")
        qgis.utils.startPlugin("thermogis_qgis")
    browser = window.findChild(QDockWidget, "Browser")
    if browser is not None:  # room for the Layers panel and its legend
        browser.setVisible(False)
    settle(2.0)

    toolbox = window.findChild(QDockWidget, "ProcessingToolbox")
    toolbox.setVisible(True)
    toolbox.setFloating(True)
    toolbox.resize(460, 540)
    toolbox.findChild(QLineEdit).setText("thermogis")
    settle(1.0)
    tree = toolbox.findChild(QTreeView)
    tree.expandAll()
    tree.clearSelection()
    settle(1.0)
    toolbox.grab().save(str(out / "qgis-toolbox.png"))
    toolbox.setFloating(False)
    toolbox.setVisible(False)

    project = QgsProject.instance()
    context = QgsProcessingContext()
    context.setProject(project)
    feedback = QgsProcessingFeedback()
    survey = processing.run("thermogis:demosurvey", {"STYLE": 0, "OUTPUT": str(out / "survey")},
                            context=context, feedback=feedback)
    (rgb,) = project.mapLayersByName("demo survey cloud")
    show_only(project, iface, rgb)
    window.grab().save(str(out / "qgis-rgb-map.png"))
    print(f"RGB cloud: {rgb.pointCount()} points, {rgb.crs().authid()}, "
          f"renderer {type(rgb.renderer()).__name__}", file=log)

    fused = processing.run("thermogis:fuse", {"CLOUD": survey["CLOUD"],
                                              "CAMERAS": survey["CAMERAS"],
                                              "OUTPUT": str(out / "fused.laz")},
                           context=context, feedback=feedback)
    (layer,) = project.mapLayersByName("fused")
    show_only(project, iface, layer)
    window.grab().save(str(out / "qgis-fused-map.png"))
    r = layer.renderer()
    print(f"fused: {layer.pointCount()} points, {fused['OBSERVED']} observed, SAV "
          f"{fused['SAV']:.3f} K; colours {r.minimum():.2f} … {r.maximum():.2f} °C", file=log)

    dialog = processing.createAlgorithmDialog("thermogis:fuse", {
        "CLOUD": survey["CLOUD"], "CAMERAS": survey["CAMERAS"]})
    dialog.show()
    settle(2.0)
    dialog.grab().save(str(out / "qgis-fuse-dialog.png"))
    print(f"fuse dialog at its default size {dialog.width()}×{dialog.height()}", file=log)
    dialog.close()
    log.close()


def in_qgis() -> None:
    """Entry point when QGIS runs this file (``--code``): shoot, then leave without asking."""
    import traceback

    from qgis.PyQt.QtCore import QTimer

    out = Path(os.environ["THERMOGIS_SHOTS_OUT"])

    def run() -> None:
        try:
            walk_through(out)
        except Exception:  # noqa: BLE001 - report, then quit the desktop anyway
            (out / "error.txt").write_text(traceback.format_exc())
        finally:
            os._exit(0)  # no "save the project?" question

    QTimer.singleShot(4000, run)


if os.environ.get("THERMOGIS_SHOTS_OUT") and "qgis.utils" in sys.modules \
        and getattr(sys.modules["qgis.utils"], "iface", None) is not None:
    in_qgis()
elif __name__ == "__main__":
    sys.exit(launch())
