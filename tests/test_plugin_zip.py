"""`make plugin`: the installable zip holds the plugin folder at its root, no tests, no caches."""

from __future__ import annotations

import ast
import configparser
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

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


def _release():
    import importlib.util

    spec = importlib.util.spec_from_file_location("release", ROOT / "scripts" / "release.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_release_refuses_wheels_debian12_cannot_install():
    release = _release()
    for ok in ("thermogis-0.1.0-cp39-abi3-manylinux_2_34_x86_64.whl",
               "thermogis-0.1.0-cp39-abi3-manylinux_2_17_x86_64.manylinux2014_x86_64.whl",
               "thermogis-0.1.0-cp311-cp311-manylinux_2_36_x86_64.whl"):
        release.check_wheel_tag(Path(ok))
    for bad, why in [
        ("thermogis-0.1.0-cp39-abi3-manylinux_2_39_x86_64.whl", "needs glibc 2.39, Debian 12 has 2.36"),
        ("thermogis-0.1.0-cp39-abi3-linux_x86_64.whl", "is not manylinux x86_64"),
        ("thermogis-0.1.0-cp312-cp312-manylinux_2_34_x86_64.whl", "ABI cp312"),
        ("thermogis-0.1.0-cp39-abi3-macosx_11_0_arm64.whl", "is not manylinux x86_64"),
    ]:
        with pytest.raises(release.ReleaseError, match=why):
            release.check_wheel_tag(Path(bad))


def test_release_zip_stores_the_wheels_beside_the_installer(tmp_path: Path):
    # The layout install.py relies on: <plugin>/wheels/*.whl next to install.py, stored as is.
    sys.path.insert(0, str(ROOT / "scripts"))
    try:
        import plugin_zip
    finally:
        sys.path.remove(str(ROOT / "scripts"))
    wheel = tmp_path / "laspy-2.7.0-py3-none-any.whl"
    with zipfile.ZipFile(wheel, "w") as zf:
        zf.writestr("laspy/__init__.py", "x = 1\n" * 1000)
    out = plugin_zip.build(PLUGIN, tmp_path / "dist", [wheel])
    meta = _metadata((PLUGIN / "metadata.txt").read_text(encoding="utf-8"))
    assert out == tmp_path / "dist" / f"thermogis_qgis-{meta['version']}.zip"
    with zipfile.ZipFile(out) as zf:
        info = zf.getinfo(f"thermogis_qgis/wheels/{wheel.name}")
        assert info.compress_type == zipfile.ZIP_STORED
        assert zf.read(info) == wheel.read_bytes()
        assert "thermogis_qgis/install.py" in zf.namelist()
        assert "thermogis_qgis/INSTALL.md" in zf.namelist()
