"""The plugin object: registers the Processing provider, and offers to install thermogis.

When the package is missing and the plugin comes from the release zip (its ``wheels/`` folder
holds the thermogis wheel), the desktop asks once per start whether to install it now
(:mod:`thermogis_qgis.install`: offline, into the profile's own venv); headless (``qgis_process``)
the message log says how. Either way the provider loads, and its algorithms give the same hint.
"""

from __future__ import annotations

from typing import Any

from qgis.core import Qgis, QgsApplication, QgsMessageLog

from . import install
from .processing_provider import guard
from .processing_provider.provider import Provider

LOG_TAG = "Thermogis"


class ThermogisPlugin:
    """Holds the provider: a provider created inline would be garbage-collected."""

    def __init__(self, iface: Any) -> None:
        self.iface = iface
        self.provider: Provider | None = None

    def initProcessing(self) -> None:  # noqa: N802 - QGIS plugin API
        """Register the provider (also called by ``qgis_process``: hasProcessingProvider=yes)."""
        install.activate()
        if self.provider is None:
            self.provider = Provider()
            QgsApplication.processingRegistry().addProvider(self.provider)
            if not guard.available():
                QgsMessageLog.logMessage(guard.install_hint(), LOG_TAG, Qgis.Warning)

    def initGui(self) -> None:  # noqa: N802 - QGIS plugin API
        """Called when QGIS loads the plugin with a GUI: offer the install when it is missing."""
        self.initProcessing()
        if install.pending() is not None:
            from qgis.PyQt.QtCore import QTimer

            QTimer.singleShot(0, self.offer_install)  # once the main window is up

    def offer_install(self) -> bool:
        """Ask, then install the bundled wheels; whether thermogis imports afterwards."""
        from qgis.PyQt.QtCore import Qt
        from qgis.PyQt.QtWidgets import QApplication, QMessageBox

        parent = self.iface.mainWindow() if self.iface is not None else None
        venv = install.venv_dir()
        update = install.pending() == "update"
        why = (f"This profile has thermogis {install.installed_version()}; the plugin carries "
               f"{install.wheel_version(install.bundled_wheel())}." if update else
               "The Thermogis algorithms need the thermogis Python package, which is not "
               "installed for this QGIS profile.")
        answer = QMessageBox.question(
            parent, "Thermogis: install the thermogis package",
            f"{why}\n\nInstall it now from the wheels this plugin carries? "
            f"It works offline and goes into\n{venv}\n(a venv on {install.system_python()} that "
            "keeps Debian's NumPy; see INSTALL.md in the plugin folder).",
            QMessageBox.Yes | QMessageBox.No, QMessageBox.Yes)
        if answer != QMessageBox.Yes:
            QgsMessageLog.logMessage(guard.install_hint(), LOG_TAG, Qgis.Warning)
            return False
        QApplication.setOverrideCursor(Qt.WaitCursor)
        try:
            install.install(log=lambda line: QgsMessageLog.logMessage(line, LOG_TAG, Qgis.Info))
        except install.InstallError as e:
            QApplication.restoreOverrideCursor()
            QMessageBox.warning(parent, "Thermogis: install failed", str(e))
            return False
        QApplication.restoreOverrideCursor()
        if self.provider is not None:
            self.provider.refreshAlgorithms()
        if self.iface is not None:
            restart = " — restart QGIS to use it" if update else ""
            self.iface.messageBar().pushSuccess(
                "Thermogis",
                f"thermogis {install.installed_version()} installed in {venv}{restart}")
        return guard.available()

    def unload(self) -> None:
        """Remove the provider when the plugin is unloaded."""
        if self.provider is not None:
            QgsApplication.processingRegistry().removeProvider(self.provider)
            self.provider = None
