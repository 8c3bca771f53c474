"""Summary tables of a pooled sample: one row per arm and root seed (or all pooled).

Every row gives n, mean, SD, the t interval of the mean and the median of one runs.csv
metric; a ``bool`` column of the contract is a share instead (k of n with its
Clopper-Pearson interval). The contract's rules add the share of stuck (and failed) runs
beside a metric. The published values (from the suite entry) and our difference stand
beside the pooled row only when the sample is at the published scale
(:mod:`hebbrun.core.scale`). Protocols' own table builders call :func:`summary_table` with
titles made from the data (ticks, episodes and n as run); the generic section uses it with
the contract's headline columns.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from hebbrun.core.published import arm_mean
from hebbrun.core.stats import (
    MEAN_CI_METHOD,
    SHARE_CI_METHOD,
    Share,
    share_of,
    statistic,
    summarize,
)
from hebbrun.protocols.base import ShareRule
from hebbrun.report.context import Context
from hebbrun.report.pool import (
    Sample,
    completed_episodes,
    completed_runs,
    incomplete_runs,
    pooled_line,
)
from hebbrun.report.tables import Column, Table


def _status_note(sample: Sample) -> list[str]:
    parts = [f"{arm}: {count} {status}" for arm, status, count in incomplete_runs(sample)]
    if not parts:
        return []
    return ["Excluded runs that did not complete (see run.log): " + "; ".join(parts) + "."]


def values_text(values: Any, unit: str = "") -> str:
    """``10,000`` for one distinct value, ``2,500-10,000`` for several (NaN dropped)."""
    numbers = pd.to_numeric(pd.Series(values), errors="coerce").dropna()
    if numbers.empty:
        return "?"
    low, high = float(numbers.min()), float(numbers.max())
    text = f"{low:,.0f}" if low == high else f"{low:,.0f}-{high:,.0f}"
    return f"{text} {unit}".rstrip()


# --- per-run flags: stuck and failed runs (the contract's rules) ---------------------------

#: derived runs.csv columns: True / False per run, NaN where the rule does not apply
STUCK, FAILED = "_stuck", "_failed"


@dataclass(frozen=True)
class Flags:
    """Which derived flag columns a metric's stuck / failed shares count."""

    stuck: str | None = None
    failed: str | None = None


def last_episode_ratio(sample: Sample, numerator: str, denominator: str) -> pd.DataFrame:
    """Per (arm, repeat): ``numerator / denominator`` of the run's last episode."""
    episodes = completed_episodes(sample)
    if episodes.empty or not {numerator, denominator} <= set(episodes.columns):
        return pd.DataFrame(columns=["arm", "repeat", "ratio"])
    last = episodes.loc[episodes.groupby(["arm", "repeat"])["episode"].idxmax()]
    ratio = pd.to_numeric(last[numerator], errors="coerce") / pd.to_numeric(
        last[denominator], errors="coerce")
    return pd.DataFrame({"arm": last["arm"].astype(str).to_numpy(),
                         "repeat": last["repeat"].to_numpy(), "ratio": ratio.to_numpy()})


def _threshold(rule: ShareRule, ctx: Context) -> float | None:
    if isinstance(rule.threshold, str):
        value = ctx.setting(rule.threshold)
        return None if value is None else float(value)
    return None if rule.threshold is None else float(rule.threshold)


def rule_note(rule: ShareRule, threshold: float | None) -> str:
    """The definition of a flag as printed under a table."""
    text = rule.what.format(threshold=threshold) if threshold is not None else rule.what
    source = f" (definitions.{rule.threshold})" if isinstance(rule.threshold, str) else ""
    return f"{rule.kind.capitalize()}: {text}{source}."


def with_flags(sample: Sample, ctx: Context) -> tuple[pd.DataFrame, dict[str, Flags],
                                                       list[str]]:
    """Complete runs with a derived ``_stuck_<metric>`` / ``_failed_<metric>`` column per
    rule of the contract, the flags per metric and the definitions (notes) of the rules
    that apply (a rule whose threshold no suite defines does not)."""
    runs = completed_runs(sample).copy()
    flags: dict[str, Flags] = {}
    notes: list[str] = []
    for rule in sample.contract.rules:
        threshold = _threshold(rule, ctx)
        if rule.test != "false" and threshold is None:
            continue
        if rule.over is not None:
            ratio = last_episode_ratio(sample, rule.column, rule.over)
            if ratio.empty or runs.empty:
                continue
            values = runs[["arm", "repeat"]].assign(arm=runs["arm"].astype(str)).merge(
                ratio, on=["arm", "repeat"], how="left")["ratio"].to_numpy()
            values = pd.Series(values, index=runs.index)
        elif rule.column in runs:
            values = pd.to_numeric(runs[rule.column], errors="coerce")
        else:
            continue
        if rule.test == "false":
            flag = ~(values.fillna(0) > 0)
        elif rule.test == "below":
            flag = (values < threshold).where(values.notna())
        else:
            flag = (values >= threshold).where(values.notna())
        column = f"{STUCK if rule.kind == 'stuck' else FAILED}_{rule.metric}"
        runs[column] = flag
        before = flags.get(rule.metric, Flags())
        flags[rule.metric] = Flags(stuck=column if rule.kind == "stuck" else before.stuck,
                                   failed=column if rule.kind == "failed" else before.failed)
        notes.append(rule_note(rule, threshold))
    return runs, flags, notes


def _share(frame: pd.DataFrame, column: str | None) -> Share | None:
    if column is None or column not in frame:
        return None
    flags = frame[column].dropna()
    return share_of(flags.astype(bool))


# --- the summary table ----------------------------------------------------------------------

def summary_columns(with_stuck: bool, with_failed: bool, with_published: bool,
                    with_share: bool = False) -> list[Column]:
    """Columns of a summary table (shares, stuck, failed and published only where they
    apply)."""
    columns = [
        Column("metric", "metric"), Column("arm", "arm"), Column("root_seed", "root seed"),
        Column("statistic", "statistic"), Column("n", "n", 0), Column("value", "ours", 3),
        Column("sd", "SD", 3), Column("ci_low", "95% CI low" + ("" if with_share else " (t)"), 3),
        Column("ci_high", "95% CI high" + ("" if with_share else " (t)"), 3),
        Column("median", "median", 3),
    ]
    if with_share:
        columns += [Column("share", "k of n (share; 95% CI)")]
    if with_stuck:
        columns += [Column("stuck", "stuck: k of n (share; 95% CI)")]
    if with_failed:
        columns += [Column("failed", "failed: k of n (share; 95% CI)")]
    if with_published:
        columns += [Column("published", "published", 2),
                    Column("difference", "ours - published", 3), Column("source", "source")]
    return columns


def _stat_row(frame: pd.DataFrame, metric: str, arm: str, seed: str,
              rule: Flags | None, binary: bool = False) -> dict[str, Any]:
    values = pd.to_numeric(frame[metric], errors="coerce")
    if binary:  # a 0/1 column: the share of runs with 1, Clopper-Pearson interval
        share = share_of(values.dropna() > 0)
        row: dict[str, Any] = {"metric": metric, "arm": arm, "root_seed": seed,
                               "statistic": "share", "n": share.n, "value": share.value,
                               "ci_low": share.low, "ci_high": share.high,
                               "share": share_text(share)}
    else:
        summary = summarize(values)
        row = {"metric": metric, "arm": arm, "root_seed": seed, "statistic": "mean",
               "n": summary.n, "value": summary.mean, "sd": summary.sd,
               "ci_low": summary.ci_low, "ci_high": summary.ci_high, "median": summary.median}
    for kind in ("stuck", "failed"):
        share = _share(frame, getattr(rule, kind) if rule else None)
        if share is not None:
            row[kind] = share_text(share)
    return row


def summary_rows(runs: pd.DataFrame, metric: str, arms: list[str], ctx: Context,
                 rule: Flags | None = None, binary: bool = False) -> list[dict[str, Any]]:
    """Rows for one metric: per arm the pooled row, then one per root seed (when several).

    At the published scale a reference with ``statistic: mean`` on one arm sits on that
    arm's pooled row; any other reference (the minimum over pooled arms, say) gets a row of
    its own with our same statistic over the same pooled runs.
    """
    rows: list[dict[str, Any]] = []
    if metric not in runs:
        return rows
    references = [p for p in (ctx.spec.published if ctx.spec else []) if p.metric == metric]
    references = references if ctx.comparable else []
    seeds = sorted(runs["root_seed"].dropna().unique()) if "root_seed" in runs else []
    for arm in arms:
        mine = runs[runs["arm"].astype(str) == arm]
        pooled = _stat_row(mine, metric, arm, "all" if len(seeds) > 1 else _seed_text(seeds),
                           rule, binary)
        for reference in references:
            if arm_mean(reference, arm):
                pooled.update(_compare(pooled["value"], reference.value, reference.source))
        rows.append(pooled)
        if len(seeds) > 1:
            for seed in seeds:
                rows.append(_stat_row(mine[mine["root_seed"] == seed], metric, arm,
                                      _seed_text([seed]), rule, binary))
    for reference in references:
        if reference.statistic == "mean" and len(reference.arms) == 1:
            if reference.arms[0] not in arms:
                rows.append(_reference_only_row(metric, reference))
            continue
        values = runs.loc[runs["arm"].astype(str).isin(reference.arms), metric]
        if not set(reference.arms) & set(arms):
            rows.append(_reference_only_row(metric, reference))
            continue
        ours = statistic(pd.to_numeric(values, errors="coerce"), reference.statistic)
        rows.append({
            "metric": metric, "arm": " + ".join(reference.arms), "root_seed": "all",
            "statistic": reference.statistic,
            "n": int(np.isfinite(pd.to_numeric(values, errors="coerce")).sum()),
            "value": ours, **_compare(ours, reference.value, reference.source),
        })
    return rows


def _seed_text(seeds: list) -> str:
    return ", ".join(str(int(s)) for s in seeds) if seeds else "?"


def _compare(ours: float, published: float, source: str) -> dict[str, Any]:
    difference = ours - published if math.isfinite(ours) else math.nan
    return {"published": published, "difference": difference, "source": source}


def _reference_only_row(metric: str, reference) -> dict[str, Any]:
    """A published value whose arm we have no runs of: shown with our cells empty."""
    return {"metric": metric, "arm": " + ".join(reference.arms) + " (not run)",
            "root_seed": "", "statistic": reference.statistic, "n": 0,
            **_compare(math.nan, reference.value, reference.source)}


def context_notes(sample: Sample, ctx: Context) -> list[str]:
    """What every table says about its data: what was pooled and the scale."""
    return [pooled_line(sample), ctx.scale.text()]


def summary_table(sample: Sample, ctx: Context, metrics: list[str], title: str,
                  notes: list[str] | None = None, suffix: str = "summary") -> Table:
    """A per-arm (and per-root-seed) summary table of ``metrics`` from the pooled runs.csv."""
    runs, flags, flag_notes = with_flags(sample, ctx)
    binary = set(sample.contract.binary)
    rows: list[dict[str, Any]] = []
    for metric in metrics:
        rows.extend(summary_rows(runs, metric, sample.arms, ctx, flags.get(metric),
                                 metric in binary))
    with_stuck = any("stuck" in r for r in rows)
    with_failed = any("failed" in r for r in rows)
    with_share = any("share" in r for r in rows)
    with_published = any("published" in r for r in rows)
    method = [MEAN_CI_METHOD + "; 'median' is the sample median."]
    if with_share:
        method.append(f"0/1 columns: k of n runs with 1 (share; {SHARE_CI_METHOD}); the "
                      "interval columns are those of the share.")
    if with_stuck or with_failed:
        method.append(f"Stuck / failed: k of n (share; {SHARE_CI_METHOD}).")
    seeds_note = (["Rows 'all' pool every root seed; the rows below them are one root seed "
                   "each (one root seed is one draw of the experiment)."]
                  if len(sample.root_seeds) > 1 else [])
    return Table(
        name=f"{sample.name}_{suffix}",
        title=title,
        columns=summary_columns(with_stuck, with_failed, with_published, with_share),
        rows=rows,
        notes=[*context_notes(sample, ctx), *(notes or []), *flag_notes, *seeds_note,
               *_status_note(sample), *method,
               "Empty CSV fields (e.g. never solved) are left out of n."],
    )


def share_text(share: Share) -> str:
    """``3 of 15 (20 %; 4-48 %)``: k of n, the share and its Clopper-Pearson interval."""
    if share.n == 0:
        return "0 of 0"
    return (f"{share.text()} ({100 * share.value:.0f} %; "
            f"{100 * share.low:.0f}-{100 * share.high:.0f} %)")


def runs_with_note(sample: Sample, flag: str, what: str) -> list[str]:
    """``Runs that <what>: a 3 of 4, b 4 of 4.``: per arm the complete runs whose 0/1 column
    ``flag`` is 1."""
    runs = completed_runs(sample)
    if runs.empty or flag not in runs:
        return []
    parts = []
    for arm in sample.arms:
        values = runs.loc[runs["arm"].astype(str) == arm, flag]
        parts.append(f"{arm} {int(values.fillna(0).astype(float).sum())} of {len(values)}")
    return [f"Runs that {what}: " + ", ".join(parts) + "."]
