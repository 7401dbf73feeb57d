"""Lazy import of the thermogis package, with an install hint when it is missing.

The provider and its algorithms load without thermogis; each algorithm imports the package only
when it runs (or checks its parameters) and then says how to install it.
"""

from __future__ import annotations

import importlib
from types import ModuleType

INSTALL_HINT = (
    "thermogis is not installed for this QGIS profile (in {venv}). {source} It installs "
    "offline: a venv made with '{python} -m venv --system-site-packages {venv}', thermogis with "
    "numpy=={numpy} (Debian's, never upgraded) and {opencv}; see {docs}."
)
FROM_RELEASE = (
    "Install it from the wheels of the plugin's release zip: restart QGIS and accept the offer, "
    "or run 'from thermogis_qgis.install import install; install()' in the QGIS Python console, "
    "or '{python} {script} --profile {profile}' in a terminal and restart QGIS."
)
NO_WHEELS = (
    "This copy of the plugin carries no wheels: install the release zip "
    "thermogis_qgis-<version>.zip (Plugins > Manage and Install Plugins > Install from ZIP), "
    "and accept the install offer it then shows."
)


class MissingPackage(ImportError):
    """thermogis (or one of its modules) cannot be imported."""


def install_hint(error: BaseException | None = None) -> str:
    """The message an algorithm shows when thermogis is missing: the installer, exactly."""
    from .. import install

    profile = install.default_profile()
    try:
        python = str(install.system_python())
    except install.InstallError:
        python = "/usr/bin/python3"
    try:
        import numpy

        numpy_version = numpy.__version__
    except ImportError:
        numpy_version = "<Debian's version>"
    with_wheels = any(install.WHEELS.glob("thermogis-*.whl"))
    source = (FROM_RELEASE if with_wheels else NO_WHEELS).format(
        python=python, script=install.HERE / "install.py", profile=profile)
    hint = INSTALL_HINT.format(venv=install.venv_dir(profile), source=source, python=python,
                               numpy=numpy_version, opencv=install.OPENCV_PIN,
                               docs=install.HERE / "INSTALL.md")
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
