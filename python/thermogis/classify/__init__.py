"""Point classification: ground, vegetation, building parts, vehicles, equipment.

``thermogis.classify(cloud, method="geometric", …)`` (:func:`.api.classify`) returns a
:class:`.result.Classification`; :func:`.output.write_classified` writes it as LAS/LAZ.
This package is itself callable (``thermogis.classify(cloud)``), so the public name works
whether the package or the function was imported first.
"""

from __future__ import annotations

import sys
import types
from typing import Any

from .api import METHODS, classify
from .geometric import GeometricOptions
from .result import Classification

__all__ = ["METHODS", "Classification", "GeometricOptions", "classify"]


class _CallableModule(types.ModuleType):
    def __call__(self, *args: Any, **kwargs: Any) -> Classification:
        return classify(*args, **kwargs)


sys.modules[__name__].__class__ = _CallableModule
