"""Enum access across QGIS versions, kept in one place.

QGIS after 3.34 moved the Processing enums to scoped ``Qgis.Processing…`` enums (the old names stay
as aliases for a while); QGIS 4 (Qt 6) needs fully qualified enums. Algorithms take enums only from
here.
"""

from __future__ import annotations

from typing import Any

from qgis.core import (
    Qgis,
    QgsProcessingAlgorithm,
    QgsProcessingParameterFile,
    QgsProcessingParameterNumber,
)


def _pick(scoped: str, member: str, legacy: Any) -> Any:
    enum = getattr(Qgis, scoped, None)
    return getattr(enum, member) if enum is not None else legacy


NUMBER_DOUBLE = _pick("ProcessingNumberParameterType", "Double",
                      QgsProcessingParameterNumber.Double)
NUMBER_INTEGER = _pick("ProcessingNumberParameterType", "Integer",
                       QgsProcessingParameterNumber.Integer)
FILE_FILE = _pick("ProcessingFileParameterBehavior", "File", QgsProcessingParameterFile.File)
FILE_FOLDER = _pick("ProcessingFileParameterBehavior", "Folder",
                    QgsProcessingParameterFile.Folder)
FLAG_NO_THREADING = _pick("ProcessingAlgorithmFlag", "NoThreading",
                          QgsProcessingAlgorithm.FlagNoThreading)
INFO_LEVEL = _pick("MessageLevel", "Info", Qgis.Info)
WARNING_LEVEL = _pick("MessageLevel", "Warning", Qgis.Warning)
