"""Statistics for comparing learners: censored times to success, ranks, shares, aggregates.

What a comparison of two learners over repeated seeds needs, and nothing that assumes normal
counts:

- **Time to success is censored data.** A run that never succeeded within its budget is a
  censored observation at that budget, never dropped: :func:`kaplan_meier` (product-limit
  estimate), :func:`km_median` (median time to success with the interval where the pointwise
  log-log interval of S(t) crosses 1/2, as lifelines and R's survival do) and :func:`logrank`
  (scipy's log-rank test).
- **Outcomes as ranks**: :func:`mann_whitney` (two-sided U test and the probability of
  improvement P(X > Y) + P(X = Y) / 2), :func:`median_interval` (distribution-free,
  from order statistics, with the coverage it actually has at small n).
- **Shares**: :func:`fisher_shares` (Fisher's exact test on two shares).
- **Many comparisons in one table**: :func:`holm` (Holm's step-down adjusted p-values).
- **Aggregates**: :func:`iqm` (interquartile mean) and :func:`bootstrap_iqm` (its percentile
  interval from a bootstrap stratified by task, as Agarwal et al. 2021, "Deep RL at the edge
  of the statistical precipice", recommend for few runs).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import stats

CONFIDENCE = 0.95


@dataclass(frozen=True)
class SurvivalCurve:
    """A Kaplan-Meier estimate: S(t) just after each distinct event time."""

    times: np.ndarray       #: distinct times with at least one event (ascending)
    survival: np.ndarray    #: S(t) after the events at ``times``
    at_risk: np.ndarray     #: runs still at risk just before ``times``
    events: np.ndarray      #: events at ``times``
    #: sum of d / (n (n - d)) up to each time (Greenwood's variance of log S)
    greenwood: np.ndarray


@dataclass(frozen=True)
class MedianEstimate:
    """A median with its interval; ``None`` where the data do not reach it (censoring)."""

    median: float | None
    low: float | None
    high: float | None
    n: int
    #: the interval's coverage (order statistics: the exact binomial coverage at this n)
    coverage: float


def _as_times(times: Sequence[float], events: Sequence[bool]) -> tuple[np.ndarray, np.ndarray]:
    t = np.asarray(times, dtype=float)
    e = np.asarray(events, dtype=bool)
    if t.shape != e.shape or t.ndim != 1:
        raise ValueError("times and events must be 1-d and of equal length")
    if not np.isfinite(t).all():
        raise ValueError("times must be finite (a censored run is an event=False at its budget)")
    return t, e


def kaplan_meier(times: Sequence[float], events: Sequence[bool]) -> SurvivalCurve:
    """The product-limit estimate S(t) = prod_{t_i <= t} (1 - d_i / n_i).

    Args:
        times: each run's time to success, or its budget when it never succeeded.
        events: True where the run succeeded at ``times``, False where it was censored.
    """
    t, e = _as_times(times, events)
    event_times = np.unique(t[e])
    at_risk = np.array([(t >= u).sum() for u in event_times], dtype=float)
    deaths = np.array([((t == u) & e).sum() for u in event_times], dtype=float)
    survival = np.cumprod(1.0 - deaths / at_risk)
    with np.errstate(divide="ignore", invalid="ignore"):
        terms = np.where(at_risk > deaths, deaths / (at_risk * (at_risk - deaths)), np.inf)
    return SurvivalCurve(event_times, survival, at_risk, deaths, np.cumsum(terms))


def km_median(times: Sequence[float], events: Sequence[bool],
              confidence: float = CONFIDENCE) -> MedianEstimate:
    """Median time to success (the first t with S(t) <= 1/2) and its interval.

    The interval is where the pointwise log-log interval of S(t) (exponential Greenwood,
    Kalbfleisch and Prentice) crosses 1/2: low = the first t whose lower band is <= 1/2,
    high = the first t whose upper band is <= 1/2. ``None`` where S (or its band) stays above
    1/2, i.e. too many runs never succeeded to bound it.
    """
    t, _ = _as_times(times, events)
    curve = kaplan_meier(times, events)
    z = stats.norm.ppf(0.5 + confidence / 2)
    s = curve.survival
    with np.errstate(divide="ignore", invalid="ignore"):
        log_s = np.log(s)
        spread = z * np.sqrt(curve.greenwood) / np.abs(log_s)
        upper = np.where(s > 0, s ** np.exp(-spread), 0.0)
        lower = np.where(s > 0, s ** np.exp(spread), 0.0)
    upper = np.where(np.isnan(upper), 0.0, upper)
    lower = np.where(np.isnan(lower), 0.0, lower)

    def first_at_or_below_half(curve_values: np.ndarray) -> float | None:
        below = np.flatnonzero(curve_values <= 0.5)
        return float(curve.times[below[0]]) if below.size else None

    return MedianEstimate(first_at_or_below_half(s), first_at_or_below_half(lower),
                          first_at_or_below_half(upper), int(t.size), confidence)


def logrank(times_a: Sequence[float], events_a: Sequence[bool], times_b: Sequence[float],
            events_b: Sequence[bool]) -> float:
    """Two-sided p-value of the log-rank test that two samples of censored times to success
    come from one survival distribution (scipy.stats.logrank)."""
    ta, ea = _as_times(times_a, events_a)
    tb, eb = _as_times(times_b, events_b)
    a = stats.CensoredData(uncensored=ta[ea], right=ta[~ea])
    b = stats.CensoredData(uncensored=tb[eb], right=tb[~eb])
    return float(stats.logrank(a, b).pvalue)


@dataclass(frozen=True)
class RankComparison:
    """A two-sided Mann-Whitney U test of X against Y."""

    u: float
    p_value: float
    #: P(X > Y) + P(X = Y) / 2 over all pairs (= U / (n_x n_y)), the probability of improvement
    probability_of_improvement: float
    n_x: int
    n_y: int


def mann_whitney(x: Sequence[float], y: Sequence[float]) -> RankComparison:
    """Two-sided Mann-Whitney U test (exact for small samples without ties, as scipy picks)."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    result = stats.mannwhitneyu(x, y, alternative="two-sided")
    return RankComparison(float(result.statistic), float(result.pvalue),
                          float(result.statistic) / (x.size * y.size), int(x.size), int(y.size))


def median_interval(values: Sequence[float], confidence: float = CONFIDENCE) -> MedianEstimate:
    """The sample median with a distribution-free interval [x_(j), x_(n + 1 - j)] from order
    statistics: the largest j whose coverage 1 - 2 P(Binom(n, 1/2) < j) is at least
    ``confidence``; below n = 6 no j reaches 95 %, so the interval is the range and
    ``coverage`` says what it actually covers (1 - 2^(1 - n))."""
    x = np.sort(np.asarray(values, dtype=float))
    n = x.size
    if n == 0:
        return MedianEstimate(None, None, None, 0, 0.0)
    j, coverage = 1, 1.0 - 2.0 * stats.binom.cdf(0, n, 0.5)
    for k in range(1, n // 2 + 1):
        covers = 1.0 - 2.0 * stats.binom.cdf(k - 1, n, 0.5)
        if covers < confidence:
            break
        j, coverage = k, covers
    return MedianEstimate(float(np.median(x)), float(x[j - 1]), float(x[n - j]), int(n),
                          float(coverage))


def fisher_shares(k_a: int, n_a: int, k_b: int, n_b: int) -> float:
    """Two-sided p-value of Fisher's exact test that two shares k_a / n_a and k_b / n_b
    (e.g. failed runs) are equal."""
    table = [[k_a, n_a - k_a], [k_b, n_b - k_b]]
    return float(stats.fisher_exact(table, alternative="two-sided").pvalue)


def holm(p_values: Sequence[float]) -> np.ndarray:
    """Holm's step-down adjusted p-values (same order as given): the i-th smallest p becomes
    max over j <= i of min(1, (m - j + 1) p_(j))."""
    p = np.asarray(p_values, dtype=float)
    order = np.argsort(p, kind="stable")
    m = p.size
    scaled = np.minimum(1.0, (m - np.arange(m)) * p[order])
    adjusted = np.empty(m)
    adjusted[order] = np.maximum.accumulate(scaled)
    return adjusted


def iqm(values: Sequence[float]) -> float:
    """Interquartile mean: the mean of the middle 50 % of the values (25 % trimmed each side)."""
    return float(stats.trim_mean(np.asarray(values, dtype=float), 0.25))


def bootstrap_iqm(values_by_task: Sequence[Sequence[float]], confidence: float = CONFIDENCE,
                  resamples: int = 2000, seed: int = 0) -> tuple[float, float, float]:
    """(IQM, low, high): the IQM over every task's runs pooled, and its percentile interval
    from a bootstrap that resamples runs within each task (stratified), with a seeded
    generator so that the interval is reproducible."""
    tasks = [np.asarray(v, dtype=float) for v in values_by_task]
    point = iqm(np.concatenate(tasks))
    rng = np.random.default_rng(seed)
    draws = np.empty(resamples)
    for r in range(resamples):
        draws[r] = iqm(np.concatenate([task[rng.integers(0, task.size, task.size)]
                                       for task in tasks]))
    tail = (1.0 - confidence) / 2
    return point, float(np.quantile(draws, tail)), float(np.quantile(draws, 1.0 - tail))
