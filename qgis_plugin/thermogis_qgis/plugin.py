"""The plugin object: registers the Processing provider for the plugin's lifetime."""

from __future__ import annotations

from typing import Any

from qgis.core import QgsApplication

from .processing_provider.provider import Provider


class ThermogisPlugin:
    """Holds the provider: a provider created inline would be garbage-collected."""

    def __init__(self, iface: Any) -> None:
        self.iface = iface
        self.provider: Provider | None = None

    def initProcessing(self) -> None:  # noqa: N802 - QGIS plugin API
        """Register the provider (also called by ``qgis_process``: hasProcessingProvider=yes)."""
        if self.provider is None:
            self.provider = Provider()
            QgsApplication.processingRegistry().addProvider(self.provider)

    def initGui(self) -> None:  # noqa: N802 - QGIS plugin API
        """Called when QGIS loads the plugin with a GUI."""
        self.initProcessing()

    def unload(self) -> None:
        """Remove the provider when the plugin is unloaded."""
        if self.provider is not None:
            QgsApplication.processingRegistry().removeProvider(self.provider)
            self.provider = None
