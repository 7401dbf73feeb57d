"""The plugin zip as a user installs it: unpacked into a plugin folder, loaded by qgis.utils."""

from __future__ import annotations

import subprocess
import sys
import zipfile

import pytest

pytest.importorskip("qgis.core", reason="needs QGIS' Python bindings (Debian: python3-qgis)")
import qgis.utils  # noqa: E402
from qgis.core import QgsApplication  # noqa: E402

import conftest  # noqa: E402


def test_zip_installs_and_registers_the_provider(tmp_path, monkeypatch):
    out = subprocess.run([sys.executable, str(conftest.ROOT / "scripts" / "plugin_zip.py"),
                          "--out", str(tmp_path / "dist")],
                         capture_output=True, text=True, check=True).stdout.strip()
    plugins = tmp_path / "profile" / "python" / "plugins"
    with zipfile.ZipFile(out) as zf:
        zf.extractall(plugins)
    # Import the installed copy, not the repository's.
    cached = {k: v for k, v in sys.modules.items() if k.split(".")[0] == "thermogis_qgis"}
    for k in cached:
        monkeypatch.delitem(sys.modules, k)
    monkeypatch.syspath_prepend(str(plugins))
    monkeypatch.setattr(qgis.utils, "plugin_paths", [str(plugins)])
    qgis.utils.updateAvailablePlugins()
    assert "thermogis_qgis" in qgis.utils.available_plugins
    meta = qgis.utils.plugins_metadata_parser["thermogis_qgis"]
    assert meta.get("general", "hasProcessingProvider") == "yes"
    registry = QgsApplication.processingRegistry()
    registry.removeProvider(conftest.PROVIDER)
    try:
        assert qgis.utils.loadPlugin("thermogis_qgis")
        assert sys.modules["thermogis_qgis"].__file__.startswith(str(plugins))
        # The qgis_process route (hasProcessingProvider=yes): initProcessing only.
        assert qgis.utils.startProcessingPlugin("thermogis_qgis")
        provider = registry.providerById("thermogis")
        assert provider is qgis.utils.plugins["thermogis_qgis"].provider
        assert {a.name() for a in provider.algorithms()} >= {"fuse", "exportept", "demosurvey"}
        assert qgis.utils.unloadPlugin("thermogis_qgis")
        assert registry.providerById("thermogis") is None
    finally:
        for k in [k for k in sys.modules if k.split(".")[0] == "thermogis_qgis"]:
            del sys.modules[k]
        sys.modules.update(cached)
        conftest.register_provider()
