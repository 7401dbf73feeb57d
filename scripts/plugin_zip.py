"""Build the QGIS plugin zip: the plugin folder at its root, no tests, no caches.

Usage: ``python3 scripts/plugin_zip.py [--src qgis_plugin/thermogis_qgis] [--out dist]``; prints the
zip's path, ``<folder>-<version>-nowheels.zip`` (version from ``metadata.txt``). That zip has no
thermogis package in it: it is for developers whose QGIS Python has thermogis already. Analysts
get the release zip, ``<folder>-<version>.zip`` from ``scripts/release.py`` (``make release``),
which calls :func:`build` with the wheels.
"""

from __future__ import annotations

import argparse
import configparser
import shutil
import sys
import zipfile
from pathlib import Path

EXCLUDED_DIRS = {"__pycache__", "wheels", "tests", "test", ".pytest_cache", ".mypy_cache",
                 ".ruff_cache"}
EXCLUDED_SUFFIXES = {".pyc", ".pyo", ".orig", ".rej", ".swp"}
FIXED_TIME = (2020, 1, 1, 0, 0, 0)  # reproducible archives


def plugin_version(src: Path) -> str:
    """The ``version`` of ``metadata.txt``."""
    meta = configparser.ConfigParser()
    meta.read(src / "metadata.txt", encoding="utf-8")
    return meta["general"]["version"]


def build(src: Path, out_dir: Path, wheels: list[Path] | None = None) -> Path:
    """Write the zip and return its path.

    Without ``wheels``: ``out_dir/<folder>-<version>-nowheels.zip``. With them (the release):
    ``out_dir/<folder>-<version>.zip`` with each wheel stored (already compressed) under
    ``<folder>/wheels/``, where ``install.py`` looks for them.
    """
    src = src.resolve()
    out_dir.mkdir(parents=True, exist_ok=True)
    suffix = "" if wheels else "-nowheels"
    target = out_dir / f"{src.name}-{plugin_version(src)}{suffix}.zip"
    tmp = target.with_name(target.name + ".part")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zf:
        for path in sorted(src.rglob("*")):
            rel = path.relative_to(src)
            if path.is_dir() or EXCLUDED_DIRS.intersection(rel.parts):
                continue
            if path.suffix in EXCLUDED_SUFFIXES or path.name.startswith("."):
                continue
            info = zipfile.ZipInfo(f"{src.name}/{rel.as_posix()}", FIXED_TIME)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            zf.writestr(info, path.read_bytes())
        for wheel in sorted(wheels or [], key=lambda p: p.name):
            info = zipfile.ZipInfo(f"{src.name}/wheels/{wheel.name}", FIXED_TIME)
            info.compress_type = zipfile.ZIP_STORED
            info.external_attr = 0o644 << 16
            with wheel.open("rb") as fh, zf.open(info, "w") as out:
                shutil.copyfileobj(fh, out, 1 << 20)
    tmp.replace(target)
    return target


def main(argv: list[str] | None = None) -> int:
    """Command-line entry."""
    root = Path(__file__).resolve().parents[1]
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--src", type=Path, default=root / "qgis_plugin" / "thermogis_qgis")
    ap.add_argument("--out", type=Path, default=root / "dist")
    args = ap.parse_args(argv)
    print(build(args.src, args.out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
