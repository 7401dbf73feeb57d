"""Class codes and names: the one table every module uses (DESIGN.md "Classes").

ASPRS codes where they exist (ASPRS LAS 1.4 R15, Table 17; REFERENCE.md §2.4) and the user range
for the seed's components. ``CLASS_NAMES`` is the display name (reports, evaluation subgroups);
``lookup_name`` the at most 15-character text of the LAS Classification Lookup VLR.
"""

from __future__ import annotations

import numpy as np

UNCLASSIFIED, GROUND = 1, 2
LOW_VEGETATION, MEDIUM_VEGETATION, HIGH_VEGETATION = 3, 4, 5
BUILDING, LOW_NOISE, WATER, HIGH_NOISE = 6, 7, 9, 18
ROOF, FACADE, ROOF_EQUIPMENT, GLAZING = 64, 65, 66, 67
GROUND_EQUIPMENT, VEHICLE, OTHER_STRUCTURE = 68, 69, 70
NO_SURFACE = 0
"""Label of an image pixel that sees no surface (the sky) in per-pixel class images and
segmentation models; never a point class (not in ``CLASS_NAMES``)."""

CLASS_NAMES: dict[int, str] = {
    UNCLASSIFIED: "unclassified", GROUND: "ground", LOW_VEGETATION: "low vegetation",
    MEDIUM_VEGETATION: "medium vegetation", HIGH_VEGETATION: "high vegetation",
    BUILDING: "building", LOW_NOISE: "low noise", WATER: "water", HIGH_NOISE: "high noise",
    ROOF: "roof", FACADE: "facade", ROOF_EQUIPMENT: "roof equipment", GLAZING: "glazing",
    GROUND_EQUIPMENT: "ground equipment", VEHICLE: "vehicle", OTHER_STRUCTURE: "other structure",
}
"""Code → name for every class thermogis writes or reads."""

CLASS_COLOURS: dict[int, str] = {
    UNCLASSIFIED: "#bdbdbd", GROUND: "#a1887f", LOW_VEGETATION: "#aed581",
    MEDIUM_VEGETATION: "#7cb342", HIGH_VEGETATION: "#33691e", BUILDING: "#e57373",
    LOW_NOISE: "#f06292", WATER: "#4fc3f7", HIGH_NOISE: "#ad1457",
    ROOF: "#d32f2f", FACADE: "#fbc02d", ROOF_EQUIPMENT: "#7b1fa2", GLAZING: "#00acc1",
    GROUND_EQUIPMENT: "#f57c00", VEHICLE: "#1e88e5", OTHER_STRUCTURE: "#5d4037",
}
"""Code → display colour (``#rrggbb``) of every named class: the 3-D views and the reports'
class pictures use this one table."""
OTHER_CLASS_COLOUR = "#424242"
"""The colour of a code thermogis does not name (0 = never classified among them)."""

BUILDING_CODES: tuple[int, ...] = (BUILDING, ROOF, FACADE, ROOF_EQUIPMENT, GLAZING)
"""Classes counted as building points (building of unknown part and the envelope's parts)."""

ASPRS_OF: dict[int, int] = {
    ROOF: BUILDING, FACADE: BUILDING, ROOF_EQUIPMENT: BUILDING, GLAZING: BUILDING,
    GROUND_EQUIPMENT: UNCLASSIFIED, VEHICLE: UNCLASSIFIED, OTHER_STRUCTURE: UNCLASSIFIED,
}
"""Fine code → ASPRS-compatible code (DESIGN.md: 6 for building parts, equipment standing on a
roof included as in :data:`BUILDING_CODES`; 1 for vehicles and ground equipment); codes not
listed are ASPRS codes already."""

# The lookup VLR holds 15 characters; words stay separated by spaces because some readers,
# laspy among them, drop other punctuation.
_SHORT = {MEDIUM_VEGETATION: "medium veg", GROUND_EQUIPMENT: "ground equip"}


def class_name(code: int) -> str:
    """The display name of ``code`` (``"class <code>"`` for a code thermogis does not name)."""
    return CLASS_NAMES.get(int(code), f"class {int(code)}")


def class_colour(code: int) -> tuple[int, int, int]:
    """The display colour of ``code`` as 8-bit RGB (:data:`OTHER_CLASS_COLOUR` when unnamed)."""
    h = CLASS_COLOURS.get(int(code), OTHER_CLASS_COLOUR)
    return int(h[1:3], 16), int(h[3:5], 16), int(h[5:7], 16)


def lookup_name(code: int) -> str:
    """The Classification Lookup VLR text of a named code (at most 15 ASCII characters)."""
    return _SHORT.get(code, CLASS_NAMES[code])


def to_asprs(codes: np.ndarray) -> np.ndarray:
    """``codes`` (uint8) with the fine user codes replaced by their ASPRS codes."""
    table = np.arange(256, dtype=np.uint8)
    for fine, asprs in ASPRS_OF.items():
        table[fine] = asprs
    return table[np.asarray(codes, dtype=np.uint8)]
