"""``thermogis study --budget`` (issue 19 item 3): each error source alone, none and all, on a
tiny campus; "none" is the ideal study's figures; NETD alone raises SAV as the noise predicts;
the seed's published figures and the side-by-side table."""

from __future__ import annotations

import csv
import json
from dataclasses import replace

import pytest
from click.testing import CliRunner

from thermogis.cli import main
from thermogis.evaluate.quality import BUILDINGS
from thermogis.simulate.sensor import SensorModel
from thermogis.study.experiments import Experiment

TINY = Experiment("tiny", "campus", 30.0, "grid", 80.0, 0.3, 0.2)
NETD = 1.0  # K: far above the ideal's own SD, so that the noise's share is measurable


@pytest.fixture(scope="module")
def budget(tmp_path_factory):
    from thermogis.study.budget import run_budget

    out = tmp_path_factory.mktemp("budget") / "b"
    loud = replace(SensorModel.realistic(), netd=NETD)  # the realistic preset, NETD 1 K
    doc = run_budget(out, [TINY], sources=("NETD",), quick=True, thresholds=(0.3,),
                     realistic=loud, offset_draws=DRAWS)
    return out, doc


DRAWS = 6


def test_one_row_per_source_with_none_and_all(budget):
    out, doc = budget
    (e,) = doc["experiments"]
    assert list(e["rows"]) == ["none", "NETD", "all"]
    with open(out / "budget.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 3 * 2  # sources × (plain, corrected) at the one threshold
    md = (out / "report.md").read_text()
    assert "| NETD |" in md and "| all |" in md
    assert not (out / "surveys").exists()
    assert json.loads((out / "report.json").read_text())["format"] == "thermogis.budget"
    # every error source on: far above the ideal; the corrections bring SAV back down
    none, every = e["rows"]["none"]["0.3"], e["rows"]["all"]["0.3"]
    assert every["plain"]["sav"] > 5 * none["plain"]["sav"]
    assert every["corrected"]["sav"] < 0.6 * every["plain"]["sav"]
    assert every["plain"]["rmse"] > none["plain"]["rmse"]


def test_rows_with_offsets_give_the_mean_over_offset_draws(budget):
    # "all" makes per-frame offsets: its plain figures over DRAWS draws, draw 0 the single run
    # (the survey's own offsets); NETD alone makes none: one draw, the single run itself.
    out, doc = budget
    rows = doc["experiments"][0]["rows"]
    every, netd = rows["all"]["0.3"], rows["NETD"]["0.3"]
    d = every["plain_draws"]
    assert d["draws"] == DRAWS and len(d["sav"]) == DRAWS
    assert d["sav"][0] == pytest.approx(every["plain"]["sav"], rel=1e-6)
    assert d["rmse"][0] == pytest.approx(every["plain"]["rmse"], rel=1e-6)
    assert d["sav_mean"] == pytest.approx(sum(d["sav"]) / DRAWS, rel=1e-12)
    # the realistic offsets (5.6 K per frame) move SAV from draw to draw
    assert d["sav_sd"] > 0.05 and len(set(d["sav"])) == DRAWS
    assert netd["plain_draws"]["draws"] == 1
    assert netd["plain_draws"]["sav_mean"] == netd["plain"]["sav"]
    with open(out / "budget.csv", newline="") as fh:
        (row,) = [r for r in csv.DictReader(fh) if r["source"] == "all" and r["fusion"] == "plain"]
    assert int(row["offset_draws"]) == DRAWS
    assert float(row["sav_draws_mean_k"]) == pytest.approx(d["sav_mean"], rel=1e-12)
    md = (out / "report.md").read_text()
    assert f"Mean of {DRAWS} draws" in md and "SAV, mean of draws" in md
    assert f"{d['sav_mean']:.3f} ± {d['sav_sd']:.3f}" in md


def test_netd_alone_raises_sav_by_the_noise(budget):
    # The fusion samples bilinearly: a reading's noise is σ·√(((1−a)² + a²)((1−b)² + b²)) at
    # fractional pixel offsets (a, b), between σ/2 and σ, RMS 2σ/3 for uniform offsets. The
    # fusion's SD is the population SD: for k ≥ 2 readings x + n, E[s] ≥ E[s(n)] ≥
    # √(1/2)·c4(2)·σ/2 = 0.28·σ (Anderson's inequality), and E[s] ≤ s(x) + E[s(n)] ≤ s(x) + 2σ/3
    # (triangle inequality, Jensen) on average.
    _, doc = budget
    rows = doc["experiments"][0]["rows"]
    ideal, noisy = rows["none"]["0.3"]["plain"], rows["NETD"]["0.3"]["plain"]
    assert noisy["n"] == ideal["n"] > 1000  # noise moves no observation
    assert ideal["sav"] < 0.2 * NETD
    assert 0.28 * NETD < noisy["sav"] < ideal["sav"] + 2 * NETD / 3
    # the same geometry: the mean is unbiased, its error grows
    assert noisy["rmse"] > ideal["rmse"]
    # Hou 2021's EMD ≈ SAV / 2 is the both-masses reading (a little under: the ideal's 1 %
    # smoothing absorbs some of the wide histogram's mass in place)
    assert 0.85 * noisy["sav"] / 2 < noisy["emd_both_masses"] < noisy["sav"] / 2


def test_none_is_the_ideal_study(budget, tmp_path):
    from thermogis.study import run_study

    _, doc = budget
    ideal = run_study(tmp_path / "s", [TINY], quick=True, thresholds=(0.3,), preset="ideal",
                      keep_surveys=False)
    q = ideal["experiments"][0]["sweep"]["0.3"][BUILDINGS]
    none = doc["experiments"][0]["rows"]["none"]["0.3"]["plain"]
    assert none["sav"] == pytest.approx(q["sav"], rel=1e-9)
    assert none["rmse"] == pytest.approx(q["truth"]["rmse"], rel=1e-9)
    assert none["n"] == q["multi"]
    # the study's report: the corrected fusion per threshold beside the plain one
    c = ideal["experiments"][0]["corrected_sweep"]["0.3"]
    assert c["n"] == q["multi"] and c["rmse"] is not None
    rec = ideal["recommendation"]
    assert rec["rows"][0]["corrected_rmse_k"] == c["rmse"]
    assert rec["districts"]["campus"]["lowest_error_corrected"] == TINY.name
    md = (tmp_path / "s" / "report.md").read_text()
    row = f"| {TINY.name} | 0.3 | — | — | {q['sav']:.3f} | — |"  # not one of Hou 2021's
    assert "## Hou 2021 vs thermogis" in md and row in md
    # under one of Hou 2021's names, its figures and our ratio to them
    from thermogis.study.tables import side_by_side

    ideal["experiments"][0]["experiment"]["name"] = "E3 campus 30° grid 60 m"
    (line,) = [r for r in side_by_side(ideal) if r.startswith("| E3")]
    assert line.startswith(f"| E3 campus 30° grid 60 m | 0.3 | 3.146 | 1.573 | {q['sav']:.3f} | "
                           f"{q['sav'] / 3.146:.2f} |")


def test_budget_refuses_presets_and_unknown_sources(tmp_path):
    from thermogis.errors import InputError
    from thermogis.study.budget import run_budget

    res = CliRunner().invoke(main, ["study", "--budget", "--preset", "realistic",
                                    "--out", str(tmp_path / "b")])
    assert res.exit_code == 2 and "--budget" in res.output and "Traceback" not in res.output
    with pytest.raises(InputError, match="unknown error source 'hail'"):
        run_budget(tmp_path / "c", [TINY], sources=("hail",))
    assert not (tmp_path / "b").exists() and not (tmp_path / "c").exists()
    # an output that is not a new or empty folder is refused before anything is simulated
    (tmp_path / "taken").write_text("mine")
    res = CliRunner().invoke(main, ["study", "--budget", "--quick", "--out",
                                    str(tmp_path / "taken")])
    assert res.exit_code == 2 and res.output.startswith("error: ")
    assert (tmp_path / "taken").read_text() == "mine"


def test_seed_figures_are_hou_2021s_tables(tmp_path):
    from conftest import ROOT
    from thermogis.study.seed import SEED_ALL_BUILDINGS, SEED_THRESHOLDS, seed_figures

    seed_dir = ROOT.parent / "shared" / "seed"
    if not seed_dir.is_dir():
        pytest.skip(f"the seed's tables are not at {seed_dir}")
    n = 0
    for table in ("table2.csv", "table3.csv"):
        with open(seed_dir / table, newline="", encoding="utf-8") as fh:
            for r in csv.DictReader(fh):
                if r["subgroup"] != "5":
                    continue
                t = "none" if r["threshold"] == "N" else r["threshold"]
                got = SEED_ALL_BUILDINGS[r["experiment"]][t][r["metric"].lower()]
                assert got == float(r["value"])
                n += 1
    assert n == 5 * len(SEED_THRESHOLDS) * 2
    assert seed_figures("E3 campus 30° grid 60 m", "0.3") == {"sav": 3.146, "emd": 1.573}
    assert seed_figures("campus 30° grid 60 m (0.7/0.6)", "0.3") is None
