"""The common frame of every Thermogis algorithm.

An algorithm file declares its name, group, help, parameters (``initAlgorithm``), an optional
``check_values`` of parameter values and ``run_step``, which translates the parameters into one
call of the thermogis API. This class supplies the rest: the import guard, the progress/cancel
bridge from the API's ``progress(fraction, message)`` callback to ``QgsProcessingFeedback``, and
the translation of thermogis' user errors into ``QgsProcessingException``.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Callable
from typing import Any

from qgis.core import (
    QgsProcessingAlgorithm,
    QgsProcessingContext,
    QgsProcessingException,
    QgsProcessingFeedback,
)
from qgis.PyQt.QtGui import QIcon

from . import guard

ICON = os.path.join(os.path.dirname(os.path.dirname(__file__)), "icon.png")

# groupId -> display name: one group per stage of the pipeline.
GROUPS = {
    "survey": "1 · Survey and simulation",
    "calibration": "2 · Calibration",
    "poses": "3 · Poses and georeferencing",
    "fusion": "4 · Thermal fusion",
    "evaluation": "5 · Evaluation",
    "pointcloud": "6 · Point clouds",
}


class ThermogisAlgorithm(QgsProcessingAlgorithm):
    """Base class: subclasses set NAME, DISPLAY_NAME, GROUP_ID, HELP and implement ``run_step``."""

    NAME = ""
    DISPLAY_NAME = ""
    GROUP_ID = ""
    HELP = ""

    def name(self) -> str:
        """The algorithm id inside the provider (``thermogis:<name>``)."""
        return self.NAME

    def displayName(self) -> str:  # noqa: N802 - QGIS API
        """The name shown in the toolbox."""
        return self.DISPLAY_NAME

    def group(self) -> str:
        """The stage this step belongs to."""
        return GROUPS[self.GROUP_ID]

    def groupId(self) -> str:  # noqa: N802 - QGIS API
        """Stable id of the group."""
        return self.GROUP_ID

    def shortHelpString(self) -> str:  # noqa: N802 - QGIS API
        """Help shown beside the parameters."""
        return self.HELP

    def icon(self) -> QIcon:
        """The plugin's icon."""
        return QIcon(ICON)

    def createInstance(self) -> ThermogisAlgorithm:  # noqa: N802 - QGIS API
        """A fresh instance (QGIS runs each execution on its own copy)."""
        return type(self)()

    # ----------------------------------------------------------------- hooks for subclasses

    def check_values(self, parameters: dict[str, Any], context: QgsProcessingContext) -> str | None:
        """A message when the parameter values cannot work, else None."""
        return None

    def run_step(self, parameters: dict[str, Any], context: QgsProcessingContext,
            feedback: QgsProcessingFeedback) -> dict[str, Any]:
        """Call the thermogis API; return the outputs."""
        raise NotImplementedError

    # ----------------------------------------------------------------- the frame

    def checkParameterValues(  # noqa: N802 - QGIS API
        self, parameters: dict[str, Any], context: QgsProcessingContext
    ) -> tuple[bool, str]:
        """Refuse to start when thermogis is missing or a value is wrong, with our own message."""
        try:
            guard.thermogis()
        except guard.MissingPackage as e:
            return False, str(e)
        message = self.check_values(parameters, context)
        if message:
            return False, message
        return super().checkParameterValues(parameters, context)

    def processAlgorithm(  # noqa: N802 - QGIS API
        self, parameters: dict[str, Any], context: QgsProcessingContext,
        feedback: QgsProcessingFeedback,
    ) -> dict[str, Any]:
        """Run the step; thermogis user errors and cancellation become QgsProcessingException."""
        try:
            errors = guard.thermogis("errors")
        except guard.MissingPackage as e:
            raise QgsProcessingException(str(e)) from e
        if feedback is not None and feedback.isCanceled():
            raise QgsProcessingException(f"{self.displayName()}: cancelled before it started")
        try:
            # one output run: a failed or cancelled step removes what it wrote, nothing else
            with guard.thermogis("atomic").output_run(), \
                    warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                try:
                    return self.run_step(parameters, context, feedback)
                finally:
                    _log_warnings(feedback, caught)
        except errors.Cancelled as e:
            raise QgsProcessingException(
                f"{self.displayName()}: cancelled; no output was written") from e
        except errors.ThermogisError as e:
            raise QgsProcessingException(f"{self.displayName()}: {e.one_line()}") from e
        except guard.MissingPackage as e:
            raise QgsProcessingException(str(e)) from e

    def optional_double(self, parameters: dict[str, Any], name: str,
                        context: QgsProcessingContext) -> float | None:
        """An optional number without default: None when not given (the API's default)."""
        if parameters.get(name) in (None, ""):
            return None
        return self.parameterAsDouble(parameters, name, context)

    @staticmethod
    def warn(feedback: QgsProcessingFeedback | None, messages: list[str]) -> None:
        """Show warnings the API returned (not raised) in the Processing log."""
        if feedback is None:
            return
        for text in messages:
            if hasattr(feedback, "pushWarning"):
                feedback.pushWarning(text)
            else:
                feedback.reportError(text, False)

    @staticmethod
    def progress(feedback: QgsProcessingFeedback | None) -> Callable[[float, str], bool]:
        """The API's progress callback, feeding ``feedback`` and polling its cancel flag."""
        last = {"message": None}

        def callback(fraction: float, message: str) -> bool:
            if feedback is None:
                return True
            if message != last["message"]:
                last["message"] = message
                feedback.setProgressText(message)
            feedback.setProgress(100.0 * fraction)
            return not feedback.isCanceled()

        return callback


def _log_warnings(feedback: QgsProcessingFeedback | None, caught: list[Any]) -> None:
    """Show the API's warnings in the Processing log (once each) instead of on stderr."""
    if feedback is None:
        return
    seen: set[str] = set()
    for w in caught:
        text = str(w.message)
        if text in seen:
            continue
        seen.add(text)
        if hasattr(feedback, "pushWarning"):
            feedback.pushWarning(text)
        else:
            feedback.reportError(text, False)
