"""Thermogis QGIS plugin: the thermogis pipeline as a Processing provider.

Copyright (C) 2026 the thermogis authors. This plugin is free software: you can redistribute it
and/or modify it under the terms of the GNU General Public License as published by the Free
Software Foundation, either version 2 of the License, or (at your option) any later version.
"""

from __future__ import annotations

from typing import Any


def classFactory(iface: Any) -> Any:  # noqa: N802 - the name QGIS looks for
    """Create the plugin object (called by QGIS when it loads the plugin)."""
    from . import install

    install.activate()  # the profile's thermogis venv, when the installer made one
    from .plugin import ThermogisPlugin

    return ThermogisPlugin(iface)
