"""Statistics for comparing learners (hebbrun/core/comparisons.py) on hand-computed values."""

from __future__ import annotations

import numpy as np
import pytest

from hebbrun.core.comparisons import (
    bootstrap_iqm,
    fisher_shares,
    holm,
    iqm,
    kaplan_meier,
    km_median,
    logrank,
    mann_whitney,
    median_interval,
)

# five runs: successes at 1, 2, 3; censored (never succeeded) at 2 and 4
TIMES = [1, 2, 2, 3, 4]
EVENTS = [True, True, False, True, False]


def test_kaplan_meier_is_the_product_limit_estimate():
    curve = kaplan_meier(TIMES, EVENTS)
    np.testing.assert_array_equal(curve.times, [1, 2, 3])
    np.testing.assert_array_equal(curve.at_risk, [5, 4, 2])  # the run censored at 2 is at risk at 2
    np.testing.assert_allclose(curve.survival, [0.8, 0.8 * 0.75, 0.8 * 0.75 * 0.5])
    np.testing.assert_allclose(curve.greenwood, [1 / 20, 1 / 20 + 1 / 12, 1 / 20 + 1 / 12 + 1 / 2])


def test_the_km_median_counts_censored_runs_instead_of_dropping_them():
    estimate = km_median(TIMES, EVENTS)
    assert estimate.median == 3.0 and estimate.n == 5
    # the mean over the successful runs only would say 2.0
    assert km_median([10, 10, 10], [False, False, False]).median is None


def test_the_km_median_interval_brackets_it():
    rng = np.random.default_rng(0)
    times = rng.exponential(100.0, 40)
    events = times < 150
    estimate = km_median(np.minimum(times, 150), events)
    assert estimate.low <= estimate.median <= estimate.high


def test_logrank_of_one_sample_against_itself_is_one_and_symmetric():
    assert logrank(TIMES, EVENTS, TIMES, EVENTS) == pytest.approx(1.0)
    fast, slow = [1, 2, 3, 4, 5, 6], [20, 21, 22, 23, 30, 30]
    slow_events = [True, True, True, True, False, False]
    p = logrank(fast, [True] * 6, slow, slow_events)
    assert p < 0.01 and p == pytest.approx(logrank(slow, slow_events, fast, [True] * 6))


def test_mann_whitney_and_the_probability_of_improvement():
    result = mann_whitney([3, 4, 5], [1, 2])
    assert result.u == 6.0 and result.probability_of_improvement == 1.0
    assert result.p_value == pytest.approx(0.2)  # exact: 2 of the C(5, 2) = 10 rankings


def test_the_median_interval_from_order_statistics():
    estimate = median_interval(np.arange(1, 21))
    # P(Binom(20, 1/2) <= 5) = 0.0207, so j = 6: [x_(6), x_(15)], coverage 0.9586
    assert (estimate.low, estimate.median, estimate.high) == (6.0, 10.5, 15.0)
    assert estimate.coverage == pytest.approx(1 - 2 * 0.020694732666015625)
    small = median_interval([5, 1, 3, 2, 4])  # n = 5: no j reaches 95 %, the range at 93.75 %
    assert (small.low, small.high, small.coverage) == (1.0, 5.0, pytest.approx(0.9375))


def test_fisher_on_two_shares():
    assert fisher_shares(0, 10, 5, 10) == pytest.approx(0.032507739938080496)
    assert fisher_shares(3, 10, 3, 10) == pytest.approx(1.0)


def test_holm_adjusts_step_down_in_the_given_order():
    np.testing.assert_allclose(holm([0.01, 0.04, 0.03]), [0.03, 0.06, 0.06])
    np.testing.assert_allclose(holm([0.5, 0.9]), [1.0, 1.0])


def test_iqm_and_its_stratified_bootstrap():
    assert iqm(np.arange(1, 9)) == 4.5  # the middle four of 1..8
    point, low, high = bootstrap_iqm([np.arange(1, 9), np.arange(11, 19)], resamples=500)
    assert point == iqm(np.r_[np.arange(1, 9), np.arange(11, 19)])
    assert low <= point <= high
    assert bootstrap_iqm([np.arange(1, 9)], resamples=200) == bootstrap_iqm([np.arange(1, 9)],
                                                                             resamples=200)


def test_the_bootstrap_median_is_the_kaplan_meier_median():
    from hebbrun.core.comparisons import km_median, km_median_point

    rng = np.random.default_rng(3)
    for _ in range(50):
        times = rng.integers(1, 8, 9).astype(float)
        events = rng.random(9) < 0.6
        full = km_median(times, events).median
        point = km_median_point(times, events)
        assert (np.isnan(point) and full is None) or point == full
