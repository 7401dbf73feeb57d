"""The installed package must not depend on the tests' oracle or analytic scene (issue 12 item 5):
``reference.py`` and ``scene.py`` live in tests/support; no product module imports them."""

import ast
import json
import os
import subprocess
import sys
from pathlib import Path

import thermogis

PACKAGE = Path(thermogis.__file__).parent
PLUGIN = Path(__file__).resolve().parents[1] / "qgis_plugin"
TEST_ONLY = {"reference", "scene", "support"}


def _imported_names(path: Path) -> set[str]:
    """Every module name an ``import`` / ``from … import`` in ``path`` mentions (lazy ones too)."""
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = "." * node.level + (node.module or "")
            names.add(base)
            names.update(f"{base}.{a.name}" if base else a.name for a in node.names)
    return names


def test_no_product_module_imports_the_oracle_or_the_test_scene():
    files = sorted(PACKAGE.rglob("*.py")) + sorted(PLUGIN.rglob("*.py"))
    assert len(files) > 50
    offenders = {}
    for f in files:
        bad = {n for n in _imported_names(f) if TEST_ONLY & set(n.lstrip(".").split("."))}
        if bad:
            offenders[str(f)] = sorted(bad)
    assert offenders == {}
    assert not (PACKAGE / "reference.py").exists() and not (PACKAGE / "scene.py").exists()


def test_importing_every_product_module_loads_neither_reference_nor_scene():
    # a fresh interpreter without the tests folder on its path: every module of the package
    code = """
import json, pkgutil, sys, importlib, thermogis
failed = {}
for m in pkgutil.walk_packages(thermogis.__path__, "thermogis."):
    try:
        importlib.import_module(m.name)
    except ImportError as e:
        failed[m.name] = str(e)
bad = sorted(n for n in sys.modules if n.split(".")[-1] in ("reference", "scene")
             or n.split(".")[0] == "support")
print(json.dumps({"modules": sorted(n for n in sys.modules if n.startswith("thermogis")),
                  "failed": failed, "bad": bad}))
"""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["PYTHONPATH"] = str(PACKAGE.parent)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                         cwd=PACKAGE.parent, check=True)
    doc = json.loads(out.stdout.strip().splitlines()[-1])
    assert doc["failed"] == {}
    assert {"thermogis.fusion", "thermogis.corrections", "thermogis.study.run",
            "thermogis.evaluate.observations", "thermogis.cli.demo"} <= set(doc["modules"])
    assert doc["bad"] == []
