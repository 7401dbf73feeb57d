"""Per-observation fusion for the evaluation: the core's single observations.

Every (point, image) pair the Rust core keeps, with its gap to the visible surface, incidence
angle and range (:func:`thermogis.fusion.observe`, both methods, the product's defaults); any
distance threshold is then a mask (:meth:`Observations.within`), so a sweep fuses once.
"""

from __future__ import annotations

from ..fusion import iter_observations, observe
from ..observations import Observations

__all__ = ["Observations", "iter_observations", "observe"]
