"""Report statistics: the t interval of the mean and the Clopper-Pearson share interval
against values computed once with other scipy.stats functions (stats.t.interval and
stats.binomtest(k, n).proportion_ci(method="exact"), scipy 1.17) and stored here."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hebbrun.core.stats import (
    clopper_pearson,
    per_group,
    share_of,
    statistic,
    summarize,
    t_interval,
)

# values -> stats.t.interval(0.95, n - 1, loc=mean, scale=sd / sqrt(n))
T_INTERVALS = [
    ([9.0, 9.5, 8.5, 10.0], (8.22286987161974, 10.27713012838026)),
    ([8.0, 9.0, 8.8, 0.4], (-0.0101378869010178, 13.110137886901018)),
    ([6.9, 7.0, 6.8, 7.0, 5.2], (5.616609554941464, 7.543390445058536)),
    ([9.72, 9.80], (9.251751810553014, 10.26824818944699)),
]
# (k, n) -> stats.binomtest(k, n).proportion_ci(0.95, method="exact")
CLOPPER_PEARSON = [
    ((0, 5), (0.0, 0.5218237501049814)),
    ((1, 5), (0.005050763379468115, 0.7164179361180895)),
    ((2, 5), (0.05274495052631566, 0.8533672003653274)),
    ((4, 5), (0.28358206388191054, 0.9949492366205319)),
    ((5, 5), (0.47817624989501856, 1.0)),
    ((3, 15), (0.04331200510583602, 0.48089113380685317)),
]


@pytest.mark.parametrize(("values", "expected"), T_INTERVALS)
def test_t_interval_matches_stored_scipy_values(values, expected):
    assert t_interval(values) == pytest.approx(expected, abs=1e-12)
    summary = summarize(values)
    assert (summary.ci_low, summary.ci_high) == pytest.approx(expected, abs=1e-12)


def test_t_interval_is_wider_than_the_normal_one_at_small_n():
    # n = 4: t(0.975, 3) = 3.18 against z = 1.96: the half width is 1.62 times the normal one.
    low, high = t_interval([9.0, 9.5, 8.5, 10.0])
    se = math.sqrt(1.25 / 3) / 2
    assert (high - low) / 2 / se == pytest.approx(3.182446305, rel=1e-8)


@pytest.mark.parametrize(("counts", "expected"), CLOPPER_PEARSON)
def test_clopper_pearson_matches_stored_scipy_values(counts, expected):
    share = clopper_pearson(*counts)
    assert (share.low, share.high) == pytest.approx(expected, abs=1e-12)
    assert share.value == pytest.approx(counts[0] / counts[1])


def test_clopper_pearson_closed_forms_at_the_ends():
    # k = 0: upper bound 1 - (alpha / 2) ** (1 / n); k = n: lower bound (alpha / 2) ** (1 / n)
    assert clopper_pearson(0, 10).high == pytest.approx(1 - 0.025 ** (1 / 10))
    assert clopper_pearson(10, 10).low == pytest.approx(0.025 ** (1 / 10))
    assert share_of([True, False, False]).text() == "1 of 3"
    empty = clopper_pearson(0, 0)
    assert math.isnan(empty.value) and math.isnan(empty.low)
    with pytest.raises(ValueError, match="0 <= k <= n"):
        clopper_pearson(4, 3)


def test_mean_sd_and_median_by_hand():
    summary = summarize([9.0, 9.5, 8.5, 10.0])
    assert summary.n == 4
    assert summary.mean == pytest.approx(9.25)
    # squared deviations 0.0625 + 0.0625 + 0.5625 + 0.5625 = 1.25, / (n - 1) = 0.41667
    assert summary.sd == pytest.approx(math.sqrt(1.25 / 3))
    assert summary.median == pytest.approx(9.25)
    assert (summary.minimum, summary.maximum) == (8.5, 10.0)


def test_degenerate_inputs():
    assert t_interval([3.0, 3.0, 3.0]) == (3.0, 3.0)
    one = summarize([4.0])
    assert one.n == 1 and one.mean == 4.0 and one.median == 4.0
    assert math.isnan(one.sd) and math.isnan(one.ci_low)
    empty = summarize([float("nan")])
    assert empty.n == 0 and math.isnan(empty.mean)


def test_statistic_names():
    assert statistic([1.0, float("nan"), 3.0], "min") == 1.0
    assert statistic([1.0, 3.0], "mean") == 2.0
    assert statistic([1.0, 3.0, 10.0], "median") == 3.0
    with pytest.raises(ValueError, match="unknown statistic"):
        statistic([1.0], "mode")


def test_per_group_quartiles_and_intervals():
    curve = per_group({1: np.array([1.0, 2.0, 3.0, 4.0, 5.0]), 0: np.array([2.0, 2.0])})
    assert list(curve["keys"]) == [0.0, 1.0]
    assert list(curve["median"]) == [2.0, 3.0]
    assert list(curve["q25"]) == [2.0, 2.0] and list(curve["q75"]) == [2.0, 4.0]
    assert list(curve["n"]) == [2, 5]
    assert (curve["ci_low"][1], curve["ci_high"][1]) == pytest.approx(
        t_interval([1.0, 2.0, 3.0, 4.0, 5.0]))
