"""The radiometric chain against published scalar values (Thermimage README, SC660 constants)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from thermogis.thermal import planck

SC660 = dict(planck_r1=21106.77, planck_r2=0.012545258, planck_b=1501.0, planck_f=1.0,
             planck_o=-7340.0)


def params(**kw):
    base = dict(emissivity=1.0, distance=0.0, reflected_temperature=20.0, air_temperature=20.0,
                humidity=50.0, window_temperature=20.0, window_transmission=1.0,
                model="thermimage", **SC660)
    base.update(kw)
    return planck.RadiometricParams(**base)


def test_temp2raw_published():
    # Thermimage README: temp2raw(23, E=1, OD=0, 20/20/20, IRT=1, RH=50) = 17994.06
    assert planck.celsius_to_raw(23.0, params()) == pytest.approx(17994.06, abs=0.01)


def test_raw2temp_published_with_window():
    # Thermimage README: raw2temp(17994.06, E=0.95, OD=1, 20/20/20, IRT=0.96, RH=50) = 23.31223
    p = params(emissivity=0.95, distance=1.0, window_transmission=0.96)
    t = planck.raw_to_celsius(np.array([17994.06]), p)
    assert t[0] == pytest.approx(23.31223, abs=2e-5)


@pytest.mark.parametrize("model", planck.MODELS)
def test_blackbody_at_zero_distance_is_plain_planck(model):
    p = params(model=model)
    assert planck.transmission(p) == pytest.approx(1.0)
    s = planck.signal(p, np.array([-20.0, 0.0, 23.0, 80.0]))
    np.testing.assert_allclose(planck.raw_to_celsius(s, p), [-20, 0, 23, 80], atol=1e-4)


def test_models_differ_by_path_split():
    # Thermimage attenuates twice over d/2: total exponent √2 larger than FLIR Tools' √d
    d = 5.0
    pf, pt = params(distance=d, model="flir"), params(distance=d, model="thermimage")
    h2o = planck.water_content(50.0, 20.0)
    k = (pf.atm_x * (pf.alpha1 + pf.beta1 * np.sqrt(h2o))
         + (1 - pf.atm_x) * (pf.alpha2 + pf.beta2 * np.sqrt(h2o)))
    # first order: τ ≈ 1 − k·√d (FLIR) and 1 − 2k·√(d/2) (Thermimage)
    assert 1 - planck.transmission(pf) == pytest.approx(k * np.sqrt(d), rel=0.02)
    assert 1 - planck.transmission(pt) == pytest.approx(2 * k * np.sqrt(d / 2), rel=0.02)


def test_water_content_formula():
    # h2o = RH/100 · exp(1.5587 + 0.06939 T − 0.00027816 T² + 0.00000068455 T³)
    assert planck.water_content(50.0, 20.0) == pytest.approx(
        0.5 * np.exp(1.5587 + 0.06939 * 20 - 0.00027816 * 400 + 0.00000068455 * 8000))


@settings(max_examples=60, deadline=None)
@given(t=st.floats(-30, 150), e=st.floats(0.5, 1.0), d=st.floats(0, 50),
       rh=st.floats(10, 100), ta=st.floats(-20, 40), tr=st.floats(-30, 40),
       tw=st.floats(0.7, 1.0), model=st.sampled_from(planck.MODELS))
def test_chain_inverts(t, e, d, rh, ta, tr, tw, model):
    p = params(emissivity=e, distance=d, humidity=rh, air_temperature=ta,
               reflected_temperature=tr, window_transmission=tw, window_temperature=ta,
               model=model)
    raw = planck.celsius_to_raw(t, p)
    assert float(planck.raw_to_celsius(np.array([raw]), p)[0]) == pytest.approx(t, abs=2e-3)


def test_out_of_calibration_is_nan():
    p = params()
    t = planck.raw_to_celsius(np.array([0.0, 7340.0 - 100]), p)   # S + O ≤ 0
    assert np.isnan(t).all()


@pytest.mark.parametrize("model", planck.MODELS)
def test_per_observation_matches_scalar_chain(model):
    p = params(emissivity=0.95, distance=1.0, model=model)
    raw = np.array([17000.0, 18000.0, 20000.0, 25000.0])
    eps = np.array([0.90, 0.95, 0.80, 0.98])
    dist = np.array([3.0, 12.0, 40.0, 0.5])
    got = planck.observed_celsius(raw, p, emissivity=eps, distance=dist)
    for i in range(4):
        one = planck.raw_to_celsius(raw[i:i + 1], p.with_overrides(emissivity=float(eps[i]),
                                                                    distance=float(dist[i])))
        assert got[i] == pytest.approx(float(one[0]), abs=1e-5)
    back = planck.celsius_to_raw(got.astype(np.float64), p, emissivity=eps, distance=dist)
    np.testing.assert_allclose(back, raw, atol=0.02)


def test_lookup_table_is_exact():
    p = params(emissivity=0.9, distance=7.0, model="flir")
    raw = np.random.default_rng(1).integers(9000, 40000, size=(200, 300), dtype=np.uint16)
    np.testing.assert_array_equal(planck.raw_to_celsius(raw, p),
                                  planck.observed_celsius(raw, p))
