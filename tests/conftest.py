"""Shared fixtures: the public sample data and small generated scenes.

The sample data is read from ``$THERMOGIS_TEST_DATA`` when set, else from ``../shared/data``
beside the checkout.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SHARED_DATA = Path(os.environ.get("THERMOGIS_TEST_DATA") or ROOT.parent / "shared" / "data")


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """The sample-data folder; tests needing it skip with a reason when it is absent."""
    if not SHARED_DATA.is_dir():
        pytest.skip(f"sample data not found at {SHARED_DATA} (a user's checkout; set "
                    "THERMOGIS_TEST_DATA to its folder)")
    return SHARED_DATA
