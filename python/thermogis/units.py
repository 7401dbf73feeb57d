"""Length units of a CRS: the fusion works in the CRS's unit, its parameters are metres.

The core is unit-free except for lengths given to it (``max_distance``, ``max_range``) and the
lengths it returns (``thermal_range``); :class:`CrsUnits` converts them. The unit comes from
pyproj's axis information (``CRS.axis_info``: ``unit_name``, ``unit_conversion_factor`` = metres
per unit; https://pyproj4.github.io/pyproj/stable/api/crs/coordinate_system.html), so the
international foot (0.3048 m) and the US survey foot (1200/3937 m) are told apart.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .errors import InputError

if TYPE_CHECKING:
    import pyproj

#: Horizontal and vertical units closer than this (relative) count as one unit: the
#: international and US survey foot differ by 2e-6, 0.2 mm in 100 m, far below any survey's
#: accuracy, and real CRSs pair them (e.g. Oregon GIC Lambert (ft) + NAVD88 height (ftUS)).
SAME_UNIT_TOLERANCE = 1e-5


@dataclass(frozen=True)
class CrsUnits:
    """The CRS's length unit: its name, metres per unit, and the vertical unit's name."""

    name: str = "metre"
    metres: float = 1.0
    vertical: str | None = None
    """Name of the vertical axis's unit; ``None`` when the CRS has no vertical axis (heights
    are then taken in the horizontal unit, as LAS files usually store them)."""

    def to_crs(self, metres: float | None) -> float | None:
        """A length in metres (or ``None``) in CRS units."""
        return None if metres is None else metres / self.metres

    def summary(self) -> dict[str, Any]:
        """For the run summary: the unit names and metres per unit."""
        return {"horizontal": self.name, "vertical": self.vertical or self.name,
                "metres_per_unit": self.metres}


METRES = CrsUnits()


def crs_units(crs: pyproj.CRS | None, path: Path | None = None) -> CrsUnits:
    """The length unit of ``crs`` (metres when there is no CRS).

    Raises :class:`InputError` for a geographic CRS (degrees are no length) and for
    horizontal and vertical units that differ (the core needs one length unit).
    """
    if crs is None:
        return METRES
    flat, up = _length_axes(crs, path, "distances in it are not lengths",
                            "reproject the cloud and the cameras to a projected CRS (e.g. UTM)")
    if not flat:
        raise InputError(f"the CRS {crs.name!r} has no horizontal axes", path=path,
                         fix="give a projected CRS")
    unit = flat[0]
    if any(not _same(a.unit_conversion_factor, unit.unit_conversion_factor) for a in flat):
        raise InputError(f"the CRS {crs.name!r} has horizontal axes in different units",
                         path=path, fix="give a projected CRS with one length unit")
    vertical = up[0].unit_name if up else None
    if up and not _same(up[0].unit_conversion_factor, unit.unit_conversion_factor):
        raise InputError(
            f"the CRS {crs.name!r} has horizontal unit {unit.unit_name} but heights in "
            f"{vertical}: the fusion needs one length unit", path=path,
            fix=f"convert the heights to {unit.unit_name} (e.g. PDAL filters.reprojection to a "
                f"vertical CRS in {unit.unit_name}) or give the CRS the heights are really in")
    return CrsUnits(name=unit.unit_name, metres=float(unit.unit_conversion_factor),
                    vertical=vertical)


def _length_axes(crs: pyproj.CRS, path: Path | None, why: str, fix: str
                 ) -> tuple[list[Any], list[Any]]:
    """The horizontal and the vertical axes of ``crs``; a geographic CRS is refused (``why``:
    what degrees cannot give, ``fix``: the way out)."""
    horizontal = crs.sub_crs_list[0] if crs.is_compound else crs
    if horizontal.is_geographic:
        raise InputError(f"the CRS {crs.name!r} is geographic (degrees): {why}", path=path,
                         fix=fix)
    axes = crs.axis_info
    return ([a for a in axes if a.direction not in ("up", "down")],
            [a for a in axes if a.direction in ("up", "down")])


def _same(a: float, b: float) -> bool:
    return math.isclose(a, b, rel_tol=SAME_UNIT_TOLERANCE)


def axis_metres(crs: pyproj.CRS | None, path: Path | None = None) -> tuple[float, float]:
    """Metres per horizontal unit and per vertical unit of ``crs`` (the horizontal unit when it
    has no vertical axis; 1, 1 without a CRS). Unlike :func:`crs_units`, the two may differ
    (Oregon LCC in metres + NAVD88 height in US feet); a geographic CRS is refused."""
    if crs is None:
        return 1.0, 1.0
    flat, up = _length_axes(crs, path, "a spacing in metres has no size in it",
                            "reproject to a projected CRS (e.g. --reproject with a UTM zone)")
    h = float(flat[0].unit_conversion_factor) if flat else 1.0
    return h, float(up[0].unit_conversion_factor) if up else h
