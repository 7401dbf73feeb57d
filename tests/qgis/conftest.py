"""A headless QGIS (Debian's python3-qgis) with the Thermogis provider registered.

Run with the QGIS venv (scripts/qgis-env.sh):
``QT_QPA_PLATFORM=offscreen .venv-qgis/bin/python -m pytest tests/qgis``. In an interpreter
without ``qgis.core`` nothing is set up here and every test module skips itself.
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

ROOT = Path(__file__).resolve().parents[2]
PROVIDER = None

try:
    from qgis.core import (
        QgsApplication,
        QgsProcessingContext,
        QgsProcessingFeedback,
        QgsProject,
    )
except ImportError:
    HAVE_QGIS = False
else:
    HAVE_QGIS = True


def _start_qgis() -> None:
    from qgis.testing import start_app

    global QGIS_APP
    sys.path.insert(0, str(ROOT / "qgis_plugin"))
    QGIS_APP = start_app()
    sys.path.append(os.path.join(QgsApplication.pkgDataPath(), "python", "plugins"))
    from processing.core.Processing import Processing

    Processing.initialize()
    register_provider()


def register_provider():
    """Register a fresh provider, kept at module level (the registry does not keep it alive)."""
    from thermogis_qgis.processing_provider.provider import Provider

    global PROVIDER
    PROVIDER = Provider()
    assert QgsApplication.processingRegistry().addProvider(PROVIDER)
    return PROVIDER


def run_alg(alg_id: str, params: dict, feedback=None):
    """processing.run with a context bound to the project; returns (results, context)."""
    import processing

    ctx = QgsProcessingContext()
    ctx.setProject(QgsProject.instance())
    fb = feedback or QgsProcessingFeedback()
    return processing.run(alg_id, params, context=ctx, feedback=fb), ctx


if HAVE_QGIS:
    _start_qgis()


@pytest.fixture()
def project():
    """The project instance, emptied before and after the test."""
    QgsProject.instance().removeAllMapLayers()
    yield QgsProject.instance()
    QgsProject.instance().removeAllMapLayers()
