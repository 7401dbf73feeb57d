"""Reprojection of point coordinates with pyproj, refusing what PROJ cannot do exactly here.

PROJ picks, among the operations between two CRSs, the most accurate one whose grids are
installed (``pyproj.transformer.TransformerGroup``; https://pyproj4.github.io/pyproj/stable/
api/transformer.html). No grid can be downloaded on the machines thermogis runs on, so a
conversion whose best operation needs a missing grid (e.g. NAD83 → WGS 84 in Oregon:
``us_noaa_WO.tif``; ellipsoidal heights → EGM96: ``us_nga_egm96_15.tif``) is refused with the
grid's name, and so is a "ballpark" operation (a datum shift or height change PROJ does not
know, which it would silently replace by none), as the Metashape importer does
(:mod:`thermogis.poses.chunkcrs`).

Heights: a target without a vertical axis (a plain projected CRS) transforms x, y and keeps z as
it is, in the source's height system, which the written CRS then names (the target + the source's
vertical CRS). A target with heights (compound, or 3-D) needs a source with heights.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..errors import InputError

if TYPE_CHECKING:
    import pyproj


def has_heights(crs: pyproj.CRS) -> bool:
    """Whether ``crs`` has a vertical axis (compound, or a 3-D geographic/projected CRS)."""
    return crs.is_compound or any(a.direction in ("up", "down") for a in crs.axis_info) or \
        crs.is_geocentric


def horizontal_part(crs: pyproj.CRS) -> pyproj.CRS:
    """The horizontal CRS of a compound CRS (``crs`` itself otherwise)."""
    return crs.sub_crs_list[0] if crs.is_compound else crs


@dataclass
class Reprojection:
    """A checked transformation: ``apply`` maps coordinates, ``crs`` is the CRS written."""

    source: pyproj.CRS
    crs: pyproj.CRS
    transformer: pyproj.Transformer
    heights: bool  # z is transformed too
    notes: list[str]

    def apply(self, x: np.ndarray, y: np.ndarray, z: np.ndarray,
              path: Path | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Transformed copies of ``x``, ``y``, ``z`` (float64)."""
        if self.heights:
            xo, yo, zo = self.transformer.transform(x, y, z)
        else:
            xo, yo = self.transformer.transform(x, y)
            zo = z
        xo, yo, zo = (np.asarray(v, dtype=np.float64) for v in (xo, yo, zo))
        bad = ~(np.isfinite(xo) & np.isfinite(yo) & np.isfinite(zo))
        if bad.any():
            raise InputError(f"{int(bad.sum())} points fall outside {self.crs.name!r} (PROJ "
                             "gives no coordinates for them)", path=path,
                             fix="choose a target CRS that covers the cloud, or check --crs")
        return xo, yo, zo


def _best(source: pyproj.CRS, target: pyproj.CRS, path: Path | None) -> pyproj.Transformer:
    from pyproj.transformer import TransformerGroup

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "best transformation is not available": said below
        group = TransformerGroup(source, target, always_xy=True)
    if not group.best_available and group.unavailable_operations:
        op = group.unavailable_operations[0]
        grids = [g.short_name for g in op.grids if not g.available] or ["a grid"]
        raise InputError(
            f"the best transformation from {source.name!r} to {target.name!r} ({op.name}) needs "
            f"the grid {', '.join(grids)}, which PROJ does not have here", path=path,
            fix=f"install it into PROJ's data folder (projsync --file {grids[0]}) and retry, "
                "or choose a target CRS on the same datum")
    if not group.transformers:
        raise InputError(f"PROJ knows no transformation from {source.name!r} to "
                         f"{target.name!r}", path=path, fix="choose another target CRS")
    best = group.transformers[0]
    if "ballpark" in best.description.lower():
        what = "heights" if "vertical" in best.description.lower() else "datums"
        raise InputError(
            f"PROJ knows no transformation between the {what} of {source.name!r} and "
            f"{target.name!r} (only a 'ballpark' one that leaves them unchanged)", path=path,
            fix="give --crs with the CRS the coordinates are really in, or a target on the "
                "same datum / height system")
    from pyproj import Transformer

    # PROJ's own choice among the operations checked above, per point by area of use
    # (proj_create_crs_to_crs), as pyproj.Transformer.from_crs gives it
    return Transformer.from_crs(source, target, always_xy=True)


def plan(source: pyproj.CRS | None, target: pyproj.CRS, path: Path | None = None) -> Reprojection:
    """A checked transformation of points in ``source`` to ``target`` (see the module notes)."""
    import pyproj

    if source is None:
        raise InputError("the cloud has no CRS to reproject from", path=path,
                         fix="give --crs with the CRS its coordinates are in")
    notes: list[str] = []
    if has_heights(target):
        if not has_heights(source):
            raise InputError(
                f"the target {target.name!r} has heights but the cloud's CRS {source.name!r} "
                "says nothing about its heights", path=path,
                fix="give --crs with a compound CRS naming the height system (e.g. "
                    "EPSG:32610+5703), or a target without heights")
        return Reprojection(source, target, _best(source, target, path), True, notes)
    written = target
    if source.is_compound and len(source.sub_crs_list) > 1:
        vertical = source.sub_crs_list[1]
        written = pyproj.CRS.from_json_dict({
            "type": "CompoundCRS", "name": f"{target.name} + {vertical.name}",
            "components": [target.to_json_dict(), vertical.to_json_dict()]})
        notes.append(f"heights are kept in {vertical.name!r} (the target has none): give a "
                     "compound target such as EPSG:32610+5703 to convert them")
    elif has_heights(source):
        written = target.to_3d()
    return Reprojection(source, written, _best(horizontal_part(source), target, path), False,
                        notes)
