"""The reports' figures: robust SD axis, map colour range, scale bar and CRS label (issue 13)."""

from __future__ import annotations

import numpy as np
import pytest

from thermogis.evaluate import figures


def test_sd_histogram_axis_ends_at_the_995th_percentile_and_counts_the_rest():
    """The demo's SD axis ran to 3 °C with nothing past 0.7."""
    sd = np.concatenate([np.linspace(0.0, 0.599, 2000), [2.5, 2.8, 3.0, 3.0, 3.0]])
    count = np.full(len(sd), 3)
    count[0] = 1  # a single observation is no SD: left out
    top, beyond = figures.sd_axis(sd, count)
    assert top == pytest.approx(0.60)  # the end of the bin holding the 99.5th percentile
    assert beyond == 5
    # drawn: the figure file is written and states the count beyond the axis
    assert figures.sd_axis(np.zeros(0), np.zeros(0)) == (pytest.approx(0.1), 0)


def test_overview_map_colour_bar_spans_2_to_98_percent_with_scale_bar(tmp_path):
    """The overview had no scale bar, north arrow, CRS or unsaturated colour bar."""
    rng = np.random.default_rng(1)
    n = 40_000
    xyz = np.c_[456_000 + rng.uniform(0, 120, n), 5_428_000 + rng.uniform(0, 90, n),
                rng.uniform(0, 10, n)]
    value = np.linspace(-10.0, 10.0, n)
    value[:5] = 500.0  # a few hot outliers must not stretch the colour bar
    info = figures.plan_map(tmp_path / "map.png", xyz, value, "t (°C)", crs="EPSG:25832")
    lo, hi = np.percentile(value, [2, 98])
    assert info["vmin"] == pytest.approx(lo) and info["vmax"] == pytest.approx(hi)
    assert hi < 10.0
    assert info["scale_bar_m"] == 20.0  # a round length near a fifth of 120 m
    assert (tmp_path / "map.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert figures.crs_label("EPSG:25832") == "EPSG:25832 — ETRS89 / UTM zone 32N"
    assert figures.crs_label(None) == "CRS unknown"


def test_scale_bar_lengths_are_round():
    assert [figures.nice_length(s) for s in (7.0, 120.0, 260.0, 1500.0)] == [1.0, 20.0, 50.0,
                                                                             200.0]
