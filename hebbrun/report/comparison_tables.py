"""Tables and figures that compare arms against a reference arm, on any protocol's outcomes.

The statistics are those of :mod:`hebbrun.core.comparisons`; what is compared is data the
caller (a protocol's report part) hands in as :class:`Outcome` entries, so this module names
no protocol, preset or arm:

- a **time to an event** (censored: a run that never got there is censored at the time it
  ran): Kaplan-Meier median with its interval, the log-rank test against the reference and
  the ratio of the medians with a bootstrap interval (never a mean over the runs that got
  there);
- a **value** per run (a count, laps): the median with its distribution-free interval and the
  two-sided Mann-Whitney test with the probability that a run of the arm is better than one
  of the reference;
- a **share** (k of n runs): the Clopper-Pearson interval and Fisher's exact test.

Every p-value of one table is Holm-adjusted over that table's comparisons, and every interval
is cut to the range the contract declares for its quantity.

:func:`aggregate_table` and :func:`profile_figure` are the rliable-style summary (Agarwal et
al. 2021): the IQM of a score with a stratified bootstrap interval, the probability of
improvement with its interval, and the performance profile (share of runs above tau).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from hebbrun.core import comparisons
from hebbrun.core.stats import SHARE_CI_METHOD, UNBOUNDED, Bounds, clip_interval, share_of
from hebbrun.report.figures import ArmStyle, figure_title, new_figure, no_data
from hebbrun.report.tables import Column, Table

TIME, VALUE, SHARE = "time", "value", "share"
#: what each kind of outcome is summarised and tested with (printed under the table)
METHODS = {
    TIME: ("Kaplan-Meier median; 95% interval where the pointwise log-log (exponential "
           "Greenwood) band of S(t) crosses 1/2; runs that never got there are censored at "
           "the time they ran, never dropped", "log-rank"),
    VALUE: ("sample median; distribution-free interval [x_(j), x_(n+1-j)] from order "
            "statistics (its coverage in the column 'coverage': below n = 6 no such interval "
            "reaches 95%, so it is the range)", "Mann-Whitney U (two-sided)"),
    SHARE: (f"k of n; {SHARE_CI_METHOD}", "Fisher exact (two-sided)"),
}
HOLM_NOTE = ("p (Holm): the p-values of this table adjusted together for its {m} "
             "comparisons (Holm's step-down method); p is the unadjusted p-value.")


@dataclass(frozen=True)
class Times:
    """Times to an event of one arm's runs: ``events`` False where a run was censored at
    ``times`` (it never got there within that time)."""

    times: np.ndarray
    events: np.ndarray

    @property
    def n(self) -> int:
        return int(self.times.size)


@dataclass(frozen=True)
class Outcome:
    """One compared quantity: per arm its runs' data.

    Attributes:
        key: its name in the CSV (``ticks_to_success``).
        label: as printed (``ticks to the first crash-free 10,000-tick episode``).
        kind: :data:`TIME` (data: :class:`Times`), :data:`VALUE` (data: the values) or
            :data:`SHARE` (data: one bool per run).
        data: arm -> its runs' data.
        seeds: arm -> the root seeds its runs come from (printed per row).
        lower_is_better: the direction of "better" (crashes, ticks: True).
        bounds: the range of the quantity (intervals are cut to it).
    """

    key: str
    label: str
    kind: str
    data: Mapping[str, Any]
    seeds: Mapping[str, Sequence[int]] = field(default_factory=dict)
    lower_is_better: bool = False
    bounds: Bounds = UNBOUNDED


def seeds_text(seeds: Sequence[int]) -> str:
    """``0, 1`` (the root seeds of a row)."""
    return ", ".join(str(int(s)) for s in sorted(set(seeds))) if len(seeds) else "?"


def _estimate(outcome: Outcome, data: Any) -> dict[str, Any]:
    """n, the estimate and its interval (cut to the outcome's range) of one arm."""
    if outcome.kind == TIME:
        estimate = comparisons.km_median(data.times, data.events) if data.n else None
        reached = int(np.asarray(data.events).sum())
        row = {"n": data.n, "statistic": "KM median",
               "events": f"{reached} of {data.n}",
               "coverage": estimate.coverage if estimate else math.nan}
        values = (estimate.median, estimate.low, estimate.high) if estimate else (None,) * 3
    elif outcome.kind == VALUE:
        values_array = np.asarray(data, dtype=float)
        values_array = values_array[np.isfinite(values_array)]
        estimate = comparisons.median_interval(values_array)
        row = {"n": estimate.n, "statistic": "median", "coverage": estimate.coverage}
        values = (estimate.median, estimate.low, estimate.high)
    else:
        share = share_of(np.asarray(data, dtype=bool))
        row = {"n": share.n, "statistic": "share", "events": share.text(),
               "coverage": comparisons.CONFIDENCE}
        values = (share.value, share.low, share.high)
    point, low, high = (math.nan if v is None else float(v) for v in values)
    bounds = (0.0, 1.0) if outcome.kind == SHARE else outcome.bounds
    low, high = clip_interval(low, high, bounds)
    return {**row, "estimate": point, "low": low, "high": high}


def _test(outcome: Outcome, mine: Any, reference: Any) -> dict[str, Any]:
    """The test of one arm against the reference: p, the probability that the arm is better
    and (times) the ratio of the medians with its bootstrap interval."""
    if outcome.kind == TIME:
        if not (mine.n and reference.n):
            return {}
        p = comparisons.logrank(mine.times, mine.events, reference.times, reference.events)
        ratio, low, high = comparisons.bootstrap_median_ratio(
            mine.times, mine.events, reference.times, reference.events)
        low, high = clip_interval(low, high, (0.0, None))
        text = ("not bounded (a median not reached in too many resamples)"
                if math.isnan(low) else f"{ratio:.2f} [{low:.2f}, {high:.2f}]")
        return {"test": METHODS[TIME][1], "p": p, "ratio": text}
    if outcome.kind == VALUE:
        x = np.asarray(mine, dtype=float)
        y = np.asarray(reference, dtype=float)
        x, y = x[np.isfinite(x)], y[np.isfinite(y)]
        if not (x.size and y.size):
            return {}
        result = comparisons.mann_whitney(x, y)
        better = result.probability_of_improvement
        return {"test": METHODS[VALUE][1], "p": result.p_value,
                "better": 1.0 - better if outcome.lower_is_better else better}
    a, b = np.asarray(mine, dtype=bool), np.asarray(reference, dtype=bool)
    if not (a.size and b.size):
        return {}
    return {"test": METHODS[SHARE][1],
            "p": comparisons.fisher_shares(int(a.sum()), a.size, int(b.sum()), b.size)}


def with_holm(rows: list[dict[str, Any]]) -> int:
    """Fill ``p_holm`` of every row with a ``p``: Holm-adjusted over those rows; returns
    their number m."""
    tested = [row for row in rows if isinstance(row.get("p"), float) and not math.isnan(row["p"])]
    for row, adjusted in zip(tested, comparisons.holm([r["p"] for r in tested]), strict=True):
        row["p_holm"] = float(adjusted)
    return len(tested)


COMPARISON_COLUMNS = [
    Column("outcome", "outcome"), Column("arm", "agent"), Column("n", "n", 0),
    Column("root_seeds", "root seeds"), Column("statistic", "statistic"),
    Column("estimate", "estimate", 2), Column("low", "95% low", 2),
    Column("high", "95% high", 2), Column("coverage", "coverage", 3),
    Column("events", "reached / k of n"), Column("test", "test vs reference"),
    Column("p", "p", 4), Column("p_holm", "p (Holm)", 4),
    Column("better", "P(better than reference)", 2),
    Column("ratio", "median ratio to reference [95% bootstrap]"),
]


def comparison_table(name: str, title: str, outcomes: list[Outcome], arms: list[str],
                     labels: Mapping[str, str], reference: str,
                     notes: list[str] | None = None) -> Table:
    """One row per (outcome, arm): n, root seeds, the estimate with its interval, and for
    every arm but ``reference`` the test against it; every p of the table Holm-adjusted."""
    rows: list[dict[str, Any]] = []
    kinds: list[str] = []
    for outcome in outcomes:
        if outcome.kind not in kinds:
            kinds.append(outcome.kind)
        for arm in arms:
            if arm not in outcome.data:
                continue
            row = {"outcome": outcome.label, "arm": labels.get(arm, arm),
                   "root_seeds": seeds_text(outcome.seeds.get(arm, [])),
                   **_estimate(outcome, outcome.data[arm])}
            if arm == reference:
                row["test"] = "reference"
            elif reference in outcome.data:
                row.update(_test(outcome, outcome.data[arm], outcome.data[reference]))
            rows.append(row)
    m = with_holm(rows)
    method = [f"{kind}: {METHODS[kind][0]}; test against the reference: {METHODS[kind][1]}."
              for kind in kinds]
    method = [line.replace("time:", "Times (censored):", 1).replace(
        "value:", "Values per run:", 1).replace("share:", "Shares:", 1) for line in method]
    extra = [f"Reference arm: {labels.get(reference, reference)}. P(better than reference): "
             "the probability that a run of the arm is better than a run of the reference "
             "(Mann-Whitney U / (n_x n_y), ties half; 'better' is lower for times and "
             "counts of crashes, higher otherwise).",
             HOLM_NOTE.format(m=m),
             "Median ratio: the arm's Kaplan-Meier median over the reference's, with the "
             "percentile interval of 2,000 bootstrap resamples of each arm's runs (seeded); "
             "no ratio is given without an interval.",
             "Every interval is cut to the range of its quantity (shares: 0 to 1; counts and "
             "times: not below 0). An empty estimate or bound of a time: not reached (too "
             "many runs censored for S(t), or its band, to fall to 1/2)."]
    return Table(name=name, title=title, columns=COMPARISON_COLUMNS, rows=rows,
                 notes=[*(notes or []), *method, *extra])


# --- the rliable-style aggregate ---------------------------------------------------------------

@dataclass(frozen=True)
class Scores:
    """A score per run (higher is better) of one task: arm -> values, with its root seeds."""

    task: str
    values: Mapping[str, np.ndarray]
    seeds: Mapping[str, Sequence[int]] = field(default_factory=dict)


def aggregate_table(name: str, title: str, tasks: list[Scores], arms: list[str],
                    labels: Mapping[str, str], reference: str, bounds: Bounds = UNBOUNDED,
                    notes: list[str] | None = None) -> Table:
    """Per task (and over all tasks, stratified, when there are several) and arm: the IQM of
    the score with its stratified bootstrap interval and the probability of improvement over
    the reference with its interval."""
    rows: list[dict[str, Any]] = []
    groups = [(t.task, [t]) for t in tasks]
    if len(tasks) > 1:
        groups.append(("all tasks (stratified)", tasks))
    for task, members in groups:
        for arm in arms:
            values = [np.asarray(t.values.get(arm, []), dtype=float) for t in members]
            if not any(v.size for v in values):
                continue
            point, low, high = comparisons.stratified_iqm([v for v in values if v.size])
            low, high = clip_interval(low, high, bounds)
            seeds = [s for t in members for s in t.seeds.get(arm, [])]
            row = {"task": task, "arm": labels.get(arm, arm),
                   "n": int(sum(v.size for v in values)), "root_seeds": seeds_text(seeds),
                   "iqm": point, "iqm_low": low, "iqm_high": high}
            if arm == reference:
                row["improvement_text"] = "reference"
            else:
                theirs = [np.asarray(t.values.get(reference, []), dtype=float) for t in members]
                if all(v.size for v in values) and all(v.size for v in theirs):
                    p, p_low, p_high = comparisons.bootstrap_improvement(values, theirs)
                    p_low, p_high = clip_interval(p_low, p_high, (0.0, 1.0))
                    row.update(improvement=p, improvement_low=p_low, improvement_high=p_high)
            rows.append(row)
    columns = [Column("task", "task"), Column("arm", "agent"), Column("n", "n", 0),
               Column("root_seeds", "root seeds"), Column("iqm", "IQM", 2),
               Column("iqm_low", "95% low", 2), Column("iqm_high", "95% high", 2),
               Column("improvement", "P(improvement over reference)", 2),
               Column("improvement_low", "95% low", 2),
               Column("improvement_high", "95% high", 2),
               Column("improvement_text", "note")]
    return Table(name=name, title=title, columns=columns, rows=rows, notes=[
        *(notes or []),
        "IQM: interquartile mean (mean of the middle 50% of the runs); 95% percentile interval "
        "of 2,000 bootstrap resamples of the runs within each task and arm (stratified "
        "bootstrap, seeded; Agarwal et al. 2021).",
        f"P(improvement over reference): P(X > Y) + P(X = Y) / 2 for a run X of the arm and a "
        f"run Y of the reference ({labels.get(reference, reference)}) on the same task, "
        "averaged over the tasks; the same stratified bootstrap for its interval.",
        "Intervals cut to the range of the score; a bootstrap interval at a few runs per arm "
        "is too narrow (it cannot cover values the runs never took)."])


def profile_figure(tasks: list[Scores], arms: list[str], styles: Mapping[str, ArmStyle],
                   title: str, score_label: str, bounds: Bounds = UNBOUNDED,
                   points: int = 101) -> Figure:
    """Performance profiles: per arm the share of runs with a score above tau against tau,
    with the pointwise 95% band of a stratified bootstrap; one panel per task and, with
    several tasks, one averaged over them."""
    panels = [(t.task, [t]) for t in tasks]
    if len(tasks) > 1:
        panels.append(("all tasks (stratified)", tasks))
    figure, axes = new_figure(1, max(len(panels), 1), size=(5.2 * max(len(panels), 1), 4.2),
                              sharey=True)
    every = np.concatenate([np.asarray(v, dtype=float) for t in tasks for v in t.values.values()]
                           or [np.zeros(0)])
    every = every[np.isfinite(every)]
    low_end = bounds[0] if bounds[0] is not None else (float(every.min()) if every.size else 0.0)
    high_end = float(every.max()) if every.size else 1.0
    taus = np.linspace(low_end, max(high_end, low_end + 1e-9), points)
    for column, (task, members) in enumerate(panels):
        ax = axes[0, column]
        for arm in arms:
            values = [np.asarray(t.values.get(arm, []), dtype=float) for t in members]
            values = [v[np.isfinite(v)] for v in values]
            if not any(v.size for v in values):
                continue
            share, low, high = comparisons.bootstrap_profile([v for v in values if v.size], taus)
            style = styles.get(arm, ArmStyle(arm, "0.3"))
            n = sum(v.size for v in values)
            ax.plot(taus, share, color=style.colour, label=f"{style.label} ({n} runs)")
            ax.fill_between(taus, low, high, color=style.colour, alpha=0.18)
        ax.set_xlabel(f"tau: {score_label}")
        ax.set_ylim(-0.03, 1.03)
        ax.set_title(task, fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="lower left")
        if not every.size:
            no_data(ax, "no scores")
    axes[0, 0].set_ylabel("share of runs with score > tau")
    figure_title(figure, title)  # the axes' titles name the tasks
    return figure
