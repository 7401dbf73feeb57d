"""A headless QGIS (Debian's python3-qgis) with the Thermogis provider registered.

Run with the QGIS venv (scripts/qgis-env.sh):
``QT_QPA_PLATFORM=offscreen .venv-qgis/bin/python -m pytest tests/qgis``. Skipped where
``qgis.core`` does not import (any other interpreter).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")
# Debian's pyproj inside a venv does not find PROJ's data by itself (REFERENCE.md §1.1).
if Path("/usr/share/proj/proj.db").is_file():
    os.environ.setdefault("PROJ_DATA", "/usr/share/proj")

pytest.importorskip("qgis.core", reason="needs QGIS' Python bindings (Debian: python3-qgis)")

from qgis.core import (  # noqa: E402
    QgsApplication,
    QgsProcessingContext,
    QgsProcessingFeedback,
    QgsProject,
)
from qgis.testing import start_app  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "qgis_plugin"))

QGIS_APP = start_app()
sys.path.append(os.path.join(QgsApplication.pkgDataPath(), "python", "plugins"))
from processing.core.Processing import Processing  # noqa: E402

Processing.initialize()
import processing  # noqa: E402
from thermogis_qgis.processing_provider.provider import Provider  # noqa: E402

PROVIDER: Provider | None = None


def register_provider() -> Provider:
    """Register a fresh provider, kept at module level (the registry does not keep it alive)."""
    global PROVIDER
    PROVIDER = Provider()
    assert QgsApplication.processingRegistry().addProvider(PROVIDER)
    return PROVIDER


register_provider()


def run_alg(alg_id: str, params: dict, feedback: QgsProcessingFeedback | None = None):
    """processing.run with a context bound to the project; returns (results, context)."""
    ctx = QgsProcessingContext()
    ctx.setProject(QgsProject.instance())
    fb = feedback or QgsProcessingFeedback()
    return processing.run(alg_id, params, context=ctx, feedback=fb), ctx


@pytest.fixture()
def project():
    """The project instance, emptied before and after the test."""
    QgsProject.instance().removeAllMapLayers()
    yield QgsProject.instance()
    QgsProject.instance().removeAllMapLayers()
