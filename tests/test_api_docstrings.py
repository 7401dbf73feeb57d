"""Every public API function documents what it returns and shows one example that runs.

The examples name the files a user would have (``cloud.laz``, ``cameras.json``,
``thermal/0000.tiff``, ``IR_2412.jpg``); they run here in a folder holding the analytic box scene
(tests/support) and FLIR's SC660 sample from the shared data.
"""

from __future__ import annotations

import doctest
import inspect
import os

import pytest

import thermogis
from thermogis.calibration.posing import derive_rig_poses

FUNCTIONS = [n for n in thermogis.__all__ if inspect.isfunction(getattr(thermogis, n))]


def test_the_public_functions_are_the_ones_documented_here():
    assert sorted(FUNCTIONS) == ["convert_cloud", "fuse", "read_cameras", "read_cloud", "read_temperature",
                                 "read_thermal", "write_cameras", "write_cloud"]


@pytest.mark.parametrize("name", FUNCTIONS)
def test_public_function_has_returns_and_an_example(name):
    doc = inspect.getdoc(getattr(thermogis, name))
    assert "\nReturns\n-------\n" in doc
    assert "\nExamples\n--------\n" in doc
    examples = doctest.DocTestParser().get_examples(doc)
    assert any(f"thermogis.{name}(" in e.source for e in examples)
    for e in examples:
        compile(e.source, f"{name} example", "single")


@pytest.fixture
def user_folder(shared_data, tmp_path):
    from support.scene import make_box_scene, thermal_sensor

    make_box_scene(tmp_path, spacing=0.5, n_cameras=4, sensor=thermal_sensor(160, 128, 272.5))
    (tmp_path / "IR_2412.jpg").symlink_to(shared_data / "thermal" / "flir-sc660" / "IR_2412.jpg")
    old = os.getcwd()
    os.chdir(tmp_path)
    yield tmp_path
    os.chdir(old)


def test_api_examples_run_as_written(user_folder):
    finder = doctest.DocTestFinder(recurse=False)
    runner = doctest.DocTestRunner(optionflags=doctest.NORMALIZE_WHITESPACE)
    ran = 0
    for f in [getattr(thermogis, n) for n in FUNCTIONS] + [derive_rig_poses]:
        for test in finder.find(f, f.__name__, globs={}):
            result = runner.run(test)
            assert result.failed == 0, f"{f.__name__}: {result.failed} example(s) failed"
            ran += result.attempted
    assert ran >= 20
    assert (user_folder / "fused.laz").is_file() and (user_folder / "two_images.json").is_file()
