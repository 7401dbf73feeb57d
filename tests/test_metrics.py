"""SAV, SD histogram and EMD on hand-made distributions, EMD cross-checked with cv2.EMD."""

import cv2
import numpy as np
import pytest

from thermogis import metrics


def cv2_emd(p, q, bin_width=0.01):
    """cv2.EMD rescaled to Rubner's normalisation.

    OpenCV finds the same optimal flow but divides its cost by the *larger* total mass
    (cv2.EMD of [1, 0] vs [0, 2] is 0.005 for a single unit moved 0.01); Rubner's EMD divides by
    the total flow, i.e. the smaller mass.
    """
    pos = np.arange(len(p), dtype=np.float32) * bin_width
    s1 = np.column_stack([p, pos]).astype(np.float32)
    s2 = np.column_stack([q, pos]).astype(np.float32)
    value = cv2.EMD(s1, s2, cv2.DIST_L1)[0]
    return value * max(p.sum(), q.sum()) / min(p.sum(), q.sum())


def test_opencv_normalises_by_the_larger_mass():
    pos = np.zeros((2, 1), np.float32) + [[0.0], [0.01]]
    one = np.column_stack([[1.0, 0.0], pos]).astype(np.float32)
    two = np.column_stack([[0.0, 2.0], pos]).astype(np.float32)
    assert cv2.EMD(one, two, cv2.DIST_L1)[0] == pytest.approx(0.005)
    assert metrics.emd_1d(np.array([1.0, 0.0]), np.array([0.0, 2.0])) == pytest.approx(0.01)


def test_sav_and_histogram_ignore_single_observations():
    sd = np.array([0.0, 0.005, 0.015, 0.25, 9.0, np.nan], np.float32)
    count = np.array([2, 3, 2, 5, 1, 0])
    assert metrics.sav(sd, count) == pytest.approx((0.0 + 0.005 + 0.015 + 0.25) / 4)
    h = metrics.sd_histogram(sd, count)
    assert h.tolist()[:3] == [2, 1, 0] and h[25] == 1 and h.sum() == 4


def test_ideal_histogram_is_add_one_smoothed():
    q = metrics.ideal_histogram(5, 100.0, smoothing="add-one")
    assert q.tolist() == [100.0, 1.0, 1.0, 1.0, 1.0]


def test_ideal_histogram_relative_smoothing_is_one_percent_of_the_mass():
    q = metrics.ideal_histogram(5, 100.0)
    assert q.tolist() == [100.0, 0.25, 0.25, 0.25, 0.25]
    with pytest.raises(ValueError, match="add-one"):
        metrics.ideal_histogram(5, 100.0, smoothing="laplace")


def test_emd_does_not_depend_on_the_number_of_points():
    # One SD distribution (gamma, mean 0.3 K), sampled with 50, 1 000 and 200 000 points: the
    # default EMD agrees within 10 % (50 points: the mean over 40 independent draws, since one
    # draw of 50 has a sampling error of its own of about 7 %). The add-one reading does not:
    # 50 points read about 30× less than 200 000.
    rng = np.random.default_rng(7)
    population = rng.gamma(2.0, 0.15, 200_000)
    two = np.full(200_000, 2)

    def emd_of(n, smoothing, draws):
        return float(np.mean([metrics.emd(rng.choice(population, n, replace=False), two[:n],
                                          smoothing=smoothing) for _ in range(draws)]))

    big = metrics.emd(population, two)
    for n, draws in ((50, 40), (1000, 10)):
        assert emd_of(n, "relative", draws) == pytest.approx(big, rel=0.10), n
    assert big == pytest.approx(metrics.sav(population, two) - 0.005, abs=0.01)
    literal_small = emd_of(50, "add-one", 40)
    literal_big = metrics.emd(population, two, smoothing="add-one")
    assert literal_big > 10 * literal_small


@pytest.mark.parametrize("seed", range(6))
def test_emd_1d_matches_cv2_emd_with_unequal_masses(seed):
    rng = np.random.default_rng(seed)
    k = int(rng.integers(3, 60))
    p = rng.integers(0, 50, k).astype(float)
    q = rng.integers(0, 50, k).astype(float)
    p[0] += 1
    q[0] += 1
    assert metrics.emd_1d(p, q) == pytest.approx(cv2_emd(p, q), rel=1e-4, abs=1e-7)


def test_emd_against_the_ideal_on_known_cases():
    # Everything at SD 0: nothing moves.
    sd, count = np.zeros(100, np.float32), np.full(100, 3)
    assert metrics.emd(sd, count) == 0.0
    # 10 points in bin 3; the ideal has 10 at bin 0 and one add-one unit on bins 1, 2, 3:
    # one point stays (0), one moves to bin 2 (0.01), one to bin 1 (0.02), seven to bin 0
    # (7 · 0.03) → EMD = 0.24 / 10.
    sd = np.full(10, 0.035, np.float32)
    assert metrics.emd(sd, np.full(10, 2), smoothing="add-one") == pytest.approx(0.024)
    # Relative smoothing: 0.1 spread over bins 1–3 (1/30 each): 1/30 stays, 1/30 → bin 2,
    # 1/30 → bin 1, 9.9 → bin 0: (0.01/30 + 0.02/30 + 9.9·0.03) / 10.
    assert metrics.emd(sd, np.full(10, 2)) == pytest.approx((0.03 / 30 + 0.297) / 10)
    h = metrics.sd_histogram(sd, np.full(10, 2))
    q = metrics.ideal_histogram(len(h), 10.0, smoothing="add-one")
    assert metrics.emd_1d(h.astype(float), q) == pytest.approx(cv2_emd(h.astype(float), q),
                                                               rel=1e-5)


def lp_emd(p, q, bin_width=0.01):
    """The transportation problem on the line of bins as a linear programme (scipy's HiGHS):
    flows right and left on each edge, each bin absorbing up to the larger histogram's weight.
    The reference for :func:`metrics.emd_1d`'s dynamic programme."""
    from scipy.optimize import linprog
    from scipy.sparse import coo_matrix

    if p.sum() > q.sum():
        p, q = q, p
    k = len(p)
    ne = k - 1
    e = np.arange(ne)
    rows = np.concatenate([e + 1, e, e, e + 1, np.arange(k)])
    cols = np.concatenate([e, e, ne + e, ne + e, 2 * ne + np.arange(k)])
    vals = np.concatenate([np.ones(ne), -np.ones(ne), np.ones(ne), -np.ones(ne), -np.ones(k)])
    a = coo_matrix((vals, (rows, cols)), shape=(k, 2 * ne + k)).tocsr()
    cost = np.concatenate([np.full(2 * ne, bin_width), np.zeros(k)])
    res = linprog(cost, A_eq=a, b_eq=-p, bounds=[(0, None)] * (2 * ne) + [(0, w) for w in q],
                  method="highs")
    assert res.success
    return res.fun / p.sum()


@pytest.mark.parametrize("seed", range(8))
def test_emd_1d_equals_the_linear_programme(seed):
    # real-valued weights, empty bins on both sides, either histogram the smaller
    rng = np.random.default_rng(100 + seed)
    for _ in range(25):
        k = int(rng.integers(2, 80))
        p = rng.random(k) * (rng.random(k) < 0.5) * rng.choice([0.3, 1.0, 4.0])
        q = rng.random(k) * (rng.random(k) < 0.5) * rng.choice([0.3, 1.0, 4.0])
        if p.sum() == 0 or q.sum() == 0:
            continue
        assert metrics.emd_1d(p, q) == pytest.approx(lp_emd(p, q), rel=1e-9, abs=1e-12)


def test_emd_of_a_realistic_sd_histogram_equals_the_linear_programme():
    # 200 000 SDs of a few kelvin: about 1 900 bins of 0.01 K, the size the study scores
    rng = np.random.default_rng(5)
    sd, count = np.abs(rng.normal(0.0, 4.0, 200_000)), np.full(200_000, 3)
    h = metrics.sd_histogram(sd, count).astype(float)
    q = metrics.ideal_histogram(len(h), h.sum())
    assert len(h) > 1500
    assert metrics.emd(sd, count) == pytest.approx(lp_emd(h, q), rel=1e-9)
    # all at one end and nothing to spare: the whole mass moves the whole way
    assert metrics.emd_1d(np.array([0.0, 0.0, 2.0]), np.array([2.0, 0.0, 0.0])) == \
        pytest.approx(0.02)
