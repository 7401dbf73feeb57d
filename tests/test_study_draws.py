"""The study over many draws of the per-frame offsets (issue 19): draw 0 is the single run, the
other draws move every observation by its frame's new offset and nothing else, and Hou 2021's
orderings are read off the paired draws."""

import json

import numpy as np
import pytest
from click.testing import CliRunner

from thermogis.cli import main
from thermogis.corrections import fuse_observations
from thermogis.evaluate.quality import BUILDINGS
from thermogis.study import parse_experiment, run_study
from thermogis.study.draws import default_offset_draws, draw_offsets, frame_offsets, orderings

DRAWS = 6


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("draws")
    exp = parse_experiment("campus:45:grid:80:0.3:0.2")
    doc = run_study(out, [exp], quick=True, preset="realistic", offset_draws=DRAWS,
                    thresholds=(0.3, None))
    return out, doc


def test_draw_zero_is_the_single_run(study):
    _, doc = study
    e = doc["experiments"][0]
    d = e["offset_draws"]
    assert d["draws"] == DRAWS
    for t in ("0.3", "none"):
        q, single = d["thresholds"][t], e["sweep"][t][BUILDINGS]
        assert len(q["sav"]) == len(q["rmse"]) == DRAWS
        assert q["sav"][0] == pytest.approx(single["sav"], abs=1e-12)
        assert q["rmse"][0] == pytest.approx(single["truth"]["rmse"], abs=1e-9)
        assert q["sav_mean"] == pytest.approx(np.mean(q["sav"]), abs=1e-12)
        # the offsets (sigma 5.6 K) make most of the SAV: draws differ by tenths of a kelvin
        assert 0.05 < q["sav_sd"] < 2.0


def test_a_draw_moves_each_observation_by_its_frames_new_offset(study):
    import thermogis
    from thermogis.evaluate.quality import subgroups
    from thermogis.fusion import DEFAULT_MAX_INCIDENCE, DEFAULT_SPLAT_SCALE, observe
    from thermogis.simulate.survey import load_truth

    out, doc = study
    e = doc["experiments"][0]
    survey = out / "surveys" / e["survey"]
    obs = observe(thermogis.read_cloud(survey / "cloud.laz"),
                  thermogis.read_cameras(survey / "cameras.json"), "zbuffer", None,
                  splat_scale=DEFAULT_SPLAT_SCALE, max_incidence=DEFAULT_MAX_INCIDENCE)
    times, frame, recorded = frame_offsets(survey, obs)
    truth = load_truth(survey)
    mask = subgroups(len(truth), truth["building"].astype(np.int64),
                     truth["component"])[BUILDINGS]
    noise = parse_experiment("campus:45:grid:80:0.3:0.2").survey_config(
        0, True, True, "realistic").noise
    for d in (1, DRAWS - 1):
        new = draw_offsets(noise, times, 0, d)
        assert new.std() > 3.0 and not np.allclose(new, recorded)
        values = obs.value.astype(np.float64) - recorded[frame] + new[frame]
        r = fuse_observations(obs, 0.3, values=values)
        sav = float(np.nanmean(r.sd[mask & (r.count >= 2)]))
        assert e["offset_draws"]["thresholds"]["0.3"]["sav"][d] == pytest.approx(sav, rel=1e-6)


def test_without_offsets_every_draw_is_the_single_run(tmp_path):
    exp = parse_experiment("campus:45:grid:80:0.3:0.2")
    doc = run_study(tmp_path / "ideal", [exp], quick=True, preset="ideal", offset_draws=3,
                    thresholds=(0.3,))
    sav = doc["experiments"][0]["offset_draws"]["thresholds"]["0.3"]["sav"]
    assert sav[1] == pytest.approx(sav[0], abs=1e-9) and sav[2] == pytest.approx(sav[0], abs=1e-9)


def test_the_report_has_the_draws_and_the_orderings_section(study):
    out, doc = study
    text = (out / "report.md").read_text()
    assert f"## Over {DRAWS} draws of the per-frame offsets" in text
    assert json.loads((out / "report.json").read_text())["offset_draws"] == DRAWS
    # one experiment, not the seed's: no pair of Hou 2021's, but the threshold step is there
    assert doc["orderings"]["pairs"] == {}
    step = doc["orderings"]["threshold_steps"]["campus"][0]
    q = doc["experiments"][0]["offset_draws"]["thresholds"]
    assert step["from"] == "none" and step["to"] == "0.3"
    assert step["change_k"] == pytest.approx(q["0.3"]["sav_mean"] - q["none"]["sav_mean"])


def test_orderings_on_the_mean_in_the_single_run_and_per_draw():
    def exp(head, sav):
        return {"experiment": {"name": f"{head} x"},
                "offset_draws": {"thresholds": {t: {"sav": v, "sav_mean": float(np.mean(v))}
                                                for t, v in sav.items()}}}

    docs = [exp("E1", {"0.3": [4.0, 3.0, 3.0, 3.0], "none": [4.0, 4.0, 4.0, 4.0]}),
            exp("E2", {"0.3": [3.5, 4.0, 4.0, 2.0], "none": [5.0, 5.0, 5.0, 5.0]})]
    o = orderings(docs)
    c = o["pairs"]["35 m < 60 m"]["thresholds"]
    assert c["0.3"] == {"single_run": False, "on_mean": True, "share_of_draws": 0.5}
    assert c["none"] == {"single_run": True, "on_mean": True, "share_of_draws": 1.0}
    assert set(o["pairs"]) == {"35 m < 60 m"}  # E3, E4, E5 absent
    s1 = o["threshold_steps"]["E1"]
    assert [(s["from"], s["to"], s["falls"]) for s in s1] == [("none", "0.3", True)]
    assert s1[0]["change_k"] == pytest.approx(3.25 - 4.0)


def test_default_draws_and_bad_values():
    assert default_offset_draws("realistic") == 64
    assert default_offset_draws("default") == default_offset_draws("ideal") == 1
    res = CliRunner().invoke(main, ["study", "--out", "x", "--offset-draws", "0"])
    assert res.exit_code == 2 and "--offset-draws" in res.output
    # --budget takes --offset-draws (its rows with offsets), not a preset of its own
    res = CliRunner().invoke(main, ["study", "--out", "x", "--budget", "--preset", "ideal"])
    assert res.exit_code == 2 and "--preset" in res.output
