"""The one class table (DESIGN.md "Classes") that the LAS writer, evaluation and simulator share."""

import importlib

import laspy
import numpy as np

from thermogis.classes import CLASS_NAMES, class_name, lookup_name
from thermogis.cloud import Cloud, write_cloud
from thermogis.evaluate.quality import subgroups

district = importlib.import_module("thermogis.simulate.district")

# DESIGN.md "Classes", verbatim codes.
DESIGN_CODES = {1, 2, 3, 4, 5, 6, 7, 18, 9, 64, 65, 66, 67, 68, 69, 70}


def test_class_table_holds_exactly_the_design_codes():
    assert set(CLASS_NAMES) == DESIGN_CODES
    assert [CLASS_NAMES[c] for c in range(64, 71)] == [
        "roof", "facade", "roof equipment", "glazing", "ground equipment", "vehicle",
        "other structure"]
    assert class_name(42) == "class 42"


def test_vegetation_subgroups_are_not_merged_into_one_overwritten_mask():
    # The old evaluation table named 3, 4 and 5 all "vegetation": each overwrote the last mask.
    cls = np.array([3, 3, 4, 5, 5, 5, 64], np.uint8)
    g = subgroups(len(cls), classification=cls)
    assert g["low vegetation"].sum() == 2 and g["medium vegetation"].sum() == 1
    assert g["high vegetation"].sum() == 3 and g["roof"].sum() == 1
    assert g["all buildings"].tolist() == [False] * 6 + [True]


def test_simulator_codes_come_from_the_shared_table():
    assert (district.ROOF, district.FACADE, district.ROOF_EQUIPMENT, district.GLAZING,
            district.GROUND_EQUIPMENT, district.VEHICLE, district.GROUND,
            district.VEGETATION) == (64, 65, 66, 67, 68, 69, 2, 5)
    assert {m.component for m in district.MATERIALS} <= set(CLASS_NAMES)


def test_lookup_vlr_names_every_class_within_15_characters(tmp_path):
    write_cloud(tmp_path / "a.las", Cloud(xyz=np.array([[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]])))
    vlr = next(v for v in laspy.read(tmp_path / "a.las").vlrs if v.record_id == 0)
    named = {c: t for c, t in vlr.lookups.items() if t}  # the unused entries are zero bytes
    assert named == {c: lookup_name(c) for c in CLASS_NAMES}
    assert all(len(lookup_name(c)) <= 15 for c in CLASS_NAMES)
    assert vlr.lookups[68] == "ground equip" and vlr.lookups[70] == "other structure"
