"""THERMOGIS_TEST_DATA points the tests at the sample data wherever it lies."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from conftest import SHARED_DATA

TEST = "tests/test_cloudinfo.py::test_real_file_and_errors"
ROOT = Path(__file__).resolve().parents[1]


def _run(data: Path) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "THERMOGIS_TEST_DATA": str(data)}
    return subprocess.run([sys.executable, "-m", "pytest", TEST, "-q", "-rs", "-p",
                           "no:cacheprovider"], cwd=ROOT, env=env, capture_output=True,
                          text=True, timeout=300)


def test_missing_folder_skips_and_names_the_variable(tmp_path):
    r = _run(tmp_path / "nowhere")
    assert r.returncode == 0, r.stdout
    assert "1 skipped" in r.stdout and "THERMOGIS_TEST_DATA" in r.stdout


def test_a_copy_elsewhere_is_used(shared_data, tmp_path):
    (tmp_path / "las").symlink_to(SHARED_DATA / "las")
    r = _run(tmp_path)
    assert r.returncode == 0, r.stdout
    assert "1 passed" in r.stdout
