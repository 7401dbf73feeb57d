"""Lazy import of the thermogis package, with an install hint when it is missing.

The provider and its algorithms load without thermogis; each algorithm imports the package only
when it runs (or checks its parameters) and then says how to install it.
"""

from __future__ import annotations

import importlib
import sys
from types import ModuleType

INSTALL_HINT = (
    "thermogis is not installed in the Python that QGIS runs ({python}). On Debian/Ubuntu, make a "
    "venv that also sees QGIS: '/usr/bin/python3 -m venv --system-site-packages "
    "~/.local/share/thermogis/venv', then '~/.local/share/thermogis/venv/bin/pip install "
    "thermogis' (or the wheel), and start QGIS with PYTHONPATH set to that venv's site-packages "
    "folder (see docs/qgis.md). Then restart QGIS."
)


class MissingPackage(ImportError):
    """thermogis (or one of its modules) cannot be imported."""


def install_hint(error: BaseException | None = None) -> str:
    """The message an algorithm shows when thermogis is missing."""
    hint = INSTALL_HINT.format(python=sys.executable or "python3")
    if error is not None:
        hint += f" (import failed: {error})"
    return hint


def thermogis(module: str = "") -> ModuleType:
    """Import ``thermogis`` or ``thermogis.<module>``; :class:`MissingPackage` with the hint."""
    try:
        package = importlib.import_module("thermogis")
    except ImportError as e:
        raise MissingPackage(install_hint(e)) from e
    if not module:
        return package
    try:
        return importlib.import_module(f"thermogis.{module}")
    except ImportError as e:
        version = getattr(package, "__version__", "?")
        raise MissingPackage(
            f"the installed thermogis {version} cannot import 'thermogis.{module}' ({e}); "
            "install a thermogis version that has this step"
        ) from e


def available() -> bool:
    """Whether ``import thermogis`` works."""
    try:
        thermogis()
    except MissingPackage:
        return False
    return True
