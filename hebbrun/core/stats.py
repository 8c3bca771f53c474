"""Summary statistics valid for the small samples of the theses (n = 5 or 10 runs).

- the mean with its Student t interval: mean +- t(1 - alpha / 2, n - 1) * SD / sqrt(n)
  (exact for normal data; a percentile bootstrap is far too narrow at n = 5);
- a share k of n with its Clopper-Pearson ("exact") binomial interval: the
  ``alpha / 2`` quantile of Beta(k, n - k + 1) and the ``1 - alpha / 2`` quantile of
  Beta(k + 1, n - k), with 0 and 1 at k = 0 and k = n;
- the median.

The quantiles come from ``scipy.stats``. The method strings below are printed under every
table that shows an interval.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
from scipy import stats as scipy_stats

CONFIDENCE = 0.95

MEAN_CI_METHOD = ("95% CI of the mean: Student t interval, mean ± t(0.975, n − 1) · SD / √n "
                  "(SD with ddof = 1; none for n < 2)")
SHARE_CI_METHOD = "95% CI of a share: Clopper-Pearson (exact binomial) interval"


@dataclass(frozen=True)
class Summary:
    """n of the finite values, mean, SD (ddof = 1), t interval of the mean, median, range."""

    n: int
    mean: float
    sd: float
    ci_low: float
    ci_high: float
    median: float
    minimum: float
    maximum: float


@dataclass(frozen=True)
class Share:
    """``k`` of ``n`` with the Clopper-Pearson interval (fractions in [0, 1])."""

    k: int
    n: int
    low: float
    high: float

    @property
    def value(self) -> float:
        """k / n (NaN for n = 0)."""
        return self.k / self.n if self.n else math.nan

    def text(self) -> str:
        """``3 of 15`` as printed in the tables."""
        return f"{self.k} of {self.n}"


def finite_values(values: Iterable[float]) -> np.ndarray:
    """The finite entries of ``values`` as float64 (empty CSV fields become NaN and drop out)."""
    array = np.asarray(list(values) if not isinstance(values, np.ndarray) else values,
                       dtype=float).ravel()
    return array[np.isfinite(array)]


def t_interval(values: Iterable[float], confidence: float = CONFIDENCE) -> tuple[float, float]:
    """Student t interval of the mean; NaN bounds for fewer than two values."""
    data = finite_values(values)
    n = data.size
    if n < 2:
        return (math.nan, math.nan)
    mean = float(data.mean())
    half = float(scipy_stats.t.ppf(0.5 + confidence / 2.0, n - 1)) * float(
        data.std(ddof=1)) / math.sqrt(n)
    return (mean - half, mean + half)


def clopper_pearson(k: int, n: int, confidence: float = CONFIDENCE) -> Share:
    """The share ``k`` of ``n`` with its exact binomial interval (NaN bounds for n = 0)."""
    if not 0 <= k <= n:
        raise ValueError(f"share needs 0 <= k <= n, got {k} of {n}")
    if n == 0:
        return Share(0, 0, math.nan, math.nan)
    alpha = 1.0 - confidence
    low = 0.0 if k == 0 else float(scipy_stats.beta.ppf(alpha / 2.0, k, n - k + 1))
    high = 1.0 if k == n else float(scipy_stats.beta.ppf(1.0 - alpha / 2.0, k + 1, n - k))
    return Share(int(k), int(n), low, high)


def share_of(flags: Iterable[bool]) -> Share:
    """Clopper-Pearson share of the True entries of ``flags``."""
    array = np.asarray(list(flags), dtype=bool)
    return clopper_pearson(int(array.sum()), int(array.size))


def summarize(values: Iterable[float]) -> Summary:
    """Summary of the finite ``values`` (NaN fields for an empty input, SD and CI NaN at n = 1)."""
    data = finite_values(values)
    n = int(data.size)
    if n == 0:
        return Summary(0, *(math.nan,) * 7)
    low, high = t_interval(data)
    return Summary(
        n=n,
        mean=float(data.mean()),
        sd=float(data.std(ddof=1)) if n > 1 else math.nan,
        ci_low=low,
        ci_high=high,
        median=float(np.median(data)),
        minimum=float(data.min()),
        maximum=float(data.max()),
    )


STATISTICS = {"mean": np.mean, "median": np.median, "min": np.min, "max": np.max}


def statistic(values: Iterable[float], name: str) -> float:
    """``mean``, ``median``, ``min`` or ``max`` of the finite values (NaN when there are none)."""
    if name not in STATISTICS:
        raise ValueError(f"unknown statistic {name!r} (known: {', '.join(STATISTICS)})")
    data = finite_values(values)
    if data.size == 0:
        return math.nan
    return float(STATISTICS[name](data))


def per_group(values_by_group: dict[int, np.ndarray]) -> dict[str, np.ndarray]:
    """Per group key (e.g. episode), sorted: ``keys``, ``mean``, ``ci_low``, ``ci_high`` (t
    interval), ``median``, ``q25``, ``q75`` (numpy's linear quantiles) and ``n``."""
    keys = sorted(values_by_group)
    summaries = [summarize(values_by_group[k]) for k in keys]
    quartiles = [np.quantile(finite_values(values_by_group[k]), [0.25, 0.75])
                 if finite_values(values_by_group[k]).size else (math.nan, math.nan)
                 for k in keys]
    return {
        "keys": np.array(keys, dtype=float),
        "mean": np.array([s.mean for s in summaries]),
        "ci_low": np.array([s.ci_low for s in summaries]),
        "ci_high": np.array([s.ci_high for s in summaries]),
        "median": np.array([s.median for s in summaries]),
        "q25": np.array([q[0] for q in quartiles], dtype=float),
        "q75": np.array([q[1] for q in quartiles], dtype=float),
        "n": np.array([s.n for s in summaries]),
    }
