"""Class codes and names: the one table every module uses (DESIGN.md "Classes").

ASPRS codes where they exist (ASPRS LAS 1.4 R15, Table 17; REFERENCE.md §2.4) and the user range
for the seed's components. ``CLASS_NAMES`` is the display name (reports, evaluation subgroups);
``lookup_name`` the at most 15-character text of the LAS Classification Lookup VLR.
"""

from __future__ import annotations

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

BUILDING_CODES: tuple[int, ...] = (BUILDING, ROOF, FACADE, ROOF_EQUIPMENT, GLAZING)
"""Classes counted as building points (building of unknown part and the envelope's parts)."""

# The lookup VLR holds 15 characters; words stay separated by spaces because some readers,
# laspy among them, drop other punctuation.
_SHORT = {MEDIUM_VEGETATION: "medium veg", GROUND_EQUIPMENT: "ground equip"}


def class_name(code: int) -> str:
    """The display name of ``code`` (``"class <code>"`` for a code thermogis does not name)."""
    return CLASS_NAMES.get(int(code), f"class {int(code)}")


def lookup_name(code: int) -> str:
    """The Classification Lookup VLR text of a named code (at most 15 ASCII characters)."""
    return _SHORT.get(code, CLASS_NAMES[code])
