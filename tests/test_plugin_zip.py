"""`make plugin`: the installable zip holds the plugin folder at its root, no tests, no caches."""

from __future__ import annotations

import ast
import configparser
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PLUGIN = ROOT / "qgis_plugin" / "thermogis_qgis"
# Fields plugins.qgis.org requires in metadata.txt (QGIS cookbook, "Releasing your plugin").
REQUIRED = ("name", "qgisMinimumVersion", "description", "about", "version", "author", "email",
            "repository")


def _metadata(text: str) -> configparser.SectionProxy:
    meta = configparser.ConfigParser()
    meta.read_string(text)
    return meta["general"]


def _algorithm_modules() -> list[str]:
    tree = ast.parse((PLUGIN / "processing_provider" / "provider.py").read_text())
    for node in tree.body:
        if isinstance(node, ast.Assign) and node.targets[0].id == "ALGORITHMS":
            return list(ast.literal_eval(node.value))
    raise AssertionError("provider.py has no ALGORITHMS")


def test_metadata_fields():
    meta = _metadata((PLUGIN / "metadata.txt").read_text(encoding="utf-8"))
    for key in REQUIRED:
        assert meta.get(key, "").strip(), key
    assert meta["qgisMinimumVersion"] == "3.22"
    assert meta["hasProcessingProvider"] == "yes"
    assert (PLUGIN / meta["icon"]).is_file()
    assert "GNU GENERAL PUBLIC LICENSE" in (PLUGIN / "LICENSE").read_text()
    assert "Version 2" in (PLUGIN / "LICENSE").read_text()


def test_make_plugin_builds_a_clean_zip(tmp_path: Path):
    # Build from a copy with the litter a developer's tree has: caches and tests stay out.
    src = tmp_path / "thermogis_qgis"
    shutil.copytree(PLUGIN, src)
    (src / "__pycache__").mkdir(exist_ok=True)
    (src / "__pycache__" / "plugin.cpython-311.pyc").write_bytes(b"\0")
    (src / "processing_provider" / "stale.pyc").write_bytes(b"\0")
    (src / "tests").mkdir()
    (src / "tests" / "test_x.py").write_text("")
    out = subprocess.run(
        ["make", "-s", "-f", "qgis.mk", "plugin", f"PLUGIN_SRC={src}",
         f"PLUGIN_DIST={tmp_path / 'dist'}", f"PLUGIN_PYTHON={sys.executable}"],
        cwd=ROOT, capture_output=True, text=True, check=True)
    meta = _metadata((PLUGIN / "metadata.txt").read_text(encoding="utf-8"))
    zip_path = tmp_path / "dist" / f"thermogis_qgis-{meta['version']}-nowheels.zip"
    assert out.stdout.strip() == str(zip_path)
    with zipfile.ZipFile(zip_path) as zf:
        names = zf.namelist()
        assert zf.testzip() is None
        assert zf.read("thermogis_qgis/metadata.txt") == (PLUGIN / "metadata.txt").read_bytes()
    assert all(n.startswith("thermogis_qgis/") for n in names)
    assert not [n for n in names if "__pycache__" in n or n.endswith(".pyc") or "/tests/" in n]
    for need in ("__init__.py", "plugin.py", "LICENSE", "icon.png", "metadata.txt",
                 "processing_provider/provider.py", "processing_provider/compat.py",
                 *(f"processing_provider/{m}.py" for m in _algorithm_modules())):
        assert f"thermogis_qgis/{need}" in names, need
    # The archive holds exactly the plugin's own files.
    expected = {f"thermogis_qgis/{p.relative_to(PLUGIN).as_posix()}" for p in PLUGIN.rglob("*")
                if p.is_file() and "__pycache__" not in p.parts and p.suffix != ".pyc"}
    assert set(names) == expected
