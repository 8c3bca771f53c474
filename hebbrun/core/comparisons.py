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
  of the statistical precipice", recommend for few runs); with :func:`stratified_draws`
  (a bootstrap of any statistic, resampling runs within each task and group):
  :func:`stratified_iqm`, :func:`bootstrap_improvement` (the probability of improvement
  averaged over tasks, :func:`probability_of_improvement`, with its interval) and
  :func:`bootstrap_profile` (performance profiles, :func:`profile`, with pointwise bands).
- **Ratios only with an interval**: :func:`bootstrap_median_ratio` (the ratio of two
  Kaplan-Meier medians and its percentile interval; NaN where the data do not bound it).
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


def km_median_point(times: np.ndarray, events: np.ndarray) -> float:
    """The Kaplan-Meier median alone (as :func:`km_median`, NaN where not reached), vectorised
    for the bootstrap."""
    t, e = np.asarray(times, dtype=float), np.asarray(events, dtype=bool)
    event_times = np.unique(t[e])
    if event_times.size == 0:
        return float("nan")
    at_risk = t.size - np.searchsorted(np.sort(t), event_times, side="left")
    deaths = np.bincount(np.searchsorted(event_times, t[e]), minlength=event_times.size)
    below = np.flatnonzero(np.cumprod(1.0 - deaths / at_risk) <= 0.5)
    return float(event_times[below[0]]) if below.size else float("nan")


def logrank(times_a: Sequence[float], events_a: Sequence[bool], times_b: Sequence[float],
            events_b: Sequence[bool]) -> float:
    """Two-sided p-value of the log-rank test that two samples of censored times to success
    come from one survival distribution (scipy.stats.logrank)."""
    ta, ea = _as_times(times_a, events_a)
    tb, eb = _as_times(times_b, events_b)
    a = stats.CensoredData(uncensored=ta[ea], right=ta[~ea])
    b = stats.CensoredData(uncensored=tb[eb], right=tb[~eb])
    with np.errstate(invalid="ignore", divide="ignore"):  # no variance: NaN, said by the caller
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
    # scipy.stats.trim_mean(values, 0.25) without its per-call overhead (the bootstraps call
    # it thousands of times): int(n / 4) values cut from each end
    x = np.sort(np.asarray(values, dtype=float).ravel())
    cut = int(0.25 * x.size)
    return float(x[cut:x.size - cut].mean()) if x.size else float("nan")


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


# --- bootstrap of any statistic, stratified by task ------------------------------------------

def percentile_interval(draws: Sequence[float], confidence: float = CONFIDENCE
                        ) -> tuple[float, float]:
    """The percentile interval of bootstrap ``draws``. NaN draws are those where the statistic
    is not defined (a median not reached); when more than one tail's share ((1 - confidence)
    / 2) of the draws is undefined the data do not bound the statistic and both bounds are
    NaN, else the interval is taken over the defined draws."""
    values = np.asarray(draws, dtype=float)
    tail = (1.0 - confidence) / 2
    if values.size == 0 or np.isnan(values).mean() > tail:
        return (float("nan"), float("nan"))
    finite = values[~np.isnan(values)]
    return float(np.quantile(finite, tail)), float(np.quantile(finite, 1.0 - tail))


def stratified_draws(groups_by_task: Sequence[Sequence[Sequence[float]]],
                     statistic, resamples: int = 2000, seed: int = 0) -> np.ndarray:
    """Bootstrap draws of ``statistic(groups_by_task)``: each draw resamples the runs of every
    (task, group) cell with replacement, independently (stratified by task and group, as
    Agarwal et al. 2021 do), with a seeded generator so that the draws are reproducible.

    Args:
        groups_by_task: per task, per group (e.g. arm), the runs' values.
        statistic: ``(groups_by_task of arrays) -> float`` (NaN where it is not defined).
    """
    cells = [[np.asarray(group, dtype=float) for group in task] for task in groups_by_task]
    rng = np.random.default_rng(seed)
    draws = np.empty(resamples)
    for r in range(resamples):
        draws[r] = statistic([[group[rng.integers(0, group.size, group.size)]
                               if group.size else group for group in task] for task in cells])
    return draws


def probability_of_improvement(x_by_task: Sequence[Sequence[float]],
                               y_by_task: Sequence[Sequence[float]]) -> float:
    """P(X > Y) + P(X = Y) / 2 for a run of X and a run of Y on the same task, averaged over
    the tasks (rliable's probability of improvement); NaN when a task has no runs of one."""
    values = []
    for x, y in zip(x_by_task, y_by_task, strict=True):
        x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
        if x.size == 0 or y.size == 0:
            return float("nan")
        greater = (x[:, None] > y[None, :]).sum() + 0.5 * (x[:, None] == y[None, :]).sum()
        values.append(greater / (x.size * y.size))
    return float(np.mean(values)) if values else float("nan")


def bootstrap_improvement(x_by_task: Sequence[Sequence[float]],
                          y_by_task: Sequence[Sequence[float]],
                          confidence: float = CONFIDENCE, resamples: int = 2000,
                          seed: int = 0) -> tuple[float, float, float]:
    """(probability of improvement of X over Y, low, high): the percentile interval of a
    bootstrap stratified by task and arm."""
    point = probability_of_improvement(x_by_task, y_by_task)
    tasks = [[x, y] for x, y in zip(x_by_task, y_by_task, strict=True)]
    draws = stratified_draws(tasks, lambda t: probability_of_improvement(
        [c[0] for c in t], [c[1] for c in t]), resamples, seed)
    return (point, *percentile_interval(draws, confidence))


def stratified_iqm(values_by_task: Sequence[Sequence[float]], confidence: float = CONFIDENCE,
                   resamples: int = 2000, seed: int = 0) -> tuple[float, float, float]:
    """(IQM, low, high) as :func:`bootstrap_iqm`, from :func:`stratified_draws` (NaN for no
    runs)."""
    tasks = [np.asarray(v, dtype=float) for v in values_by_task]
    if not any(t.size for t in tasks):
        return (float("nan"), float("nan"), float("nan"))
    draws = stratified_draws([[t] for t in tasks],
                             lambda t: iqm(np.concatenate([c[0] for c in t])), resamples, seed)
    return (iqm(np.concatenate(tasks)), *percentile_interval(draws, confidence))


def profile(values_by_task: Sequence[Sequence[float]], thresholds: Sequence[float]) -> np.ndarray:
    """The performance profile: per threshold tau, the share of runs with a score above tau,
    averaged over the tasks (Agarwal et al. 2021's run-score distribution)."""
    taus = np.asarray(thresholds, dtype=float)
    shares = [(np.asarray(v, dtype=float)[:, None] > taus[None, :]).mean(axis=0)
              for v in values_by_task if len(v)]
    return np.mean(shares, axis=0) if shares else np.full(taus.size, np.nan)


def bootstrap_profile(values_by_task: Sequence[Sequence[float]], thresholds: Sequence[float],
                      confidence: float = CONFIDENCE, resamples: int = 1000, seed: int = 0
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(profile, low, high) per threshold: the pointwise percentile band of a bootstrap
    stratified by task (a share: the band lies in [0, 1])."""
    tasks = [np.asarray(v, dtype=float) for v in values_by_task]
    taus = np.asarray(thresholds, dtype=float)
    rng = np.random.default_rng(seed)
    draws = np.empty((resamples, taus.size))
    for r in range(resamples):
        draws[r] = profile([t[rng.integers(0, t.size, t.size)] for t in tasks if t.size], taus)
    tail = (1.0 - confidence) / 2
    return (profile(tasks, taus), np.quantile(draws, tail, axis=0),
            np.quantile(draws, 1.0 - tail, axis=0))


def bootstrap_median_ratio(times_a: Sequence[float], events_a: Sequence[bool],
                           times_b: Sequence[float], events_b: Sequence[bool],
                           confidence: float = CONFIDENCE, resamples: int = 2000,
                           seed: int = 0) -> tuple[float, float, float]:
    """(ratio, low, high) of the Kaplan-Meier median times to success of A and B (A / B),
    with the percentile interval of a bootstrap that resamples each arm's runs (time and
    censoring together). A draw in which either median is not reached is undefined; NaN
    bounds (and NaN ratio) where too many are (the data do not bound the ratio)."""
    ta, ea = _as_times(times_a, events_a)
    tb, eb = _as_times(times_b, events_b)

    def ratio(t1, e1, t2, e2) -> float:
        m1, m2 = km_median_point(t1, e1), km_median_point(t2, e2)
        return m1 / m2 if m2 > 0 else float("nan")  # NaN propagates a median not reached

    point = ratio(ta, ea, tb, eb)
    rng = np.random.default_rng(seed)
    draws = np.empty(resamples)
    for r in range(resamples):
        ia = rng.integers(0, ta.size, ta.size)
        ib = rng.integers(0, tb.size, tb.size)
        draws[r] = ratio(ta[ia], ea[ia], tb[ib], eb[ib])
    return (point, *percentile_interval(draws, confidence))
