"""The report's tables of the MSc protocols, computed from the pooled CSVs of one sample.

One builder per protocol returns :class:`~hebbrun.report.tables.Table` objects. Every row
is one arm and one root seed (or all pooled): n, mean, SD, the t interval of the mean,
the median and, for the car protocols, the share of stuck (and failed) runs with its
Clopper-Pearson interval. The published values (from the suite entry) and our difference
stand beside the pooled row only when the sample is at the published scale
(:mod:`hebbrun.core.scale`). Titles are made from the data: ticks, episodes and n as run.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from hebbrun.core.published import ExperimentSpec
from hebbrun.core.scale import ScaleCheck
from hebbrun.core.stats import (
    MEAN_CI_METHOD,
    SHARE_CI_METHOD,
    Share,
    share_of,
    statistic,
    summarize,
)
from hebbrun.report.pool import Sample, pooled_line
from hebbrun.report.tables import Column, Table


@dataclass
class Context:
    """What a table or figure builder needs besides the data."""

    spec: ExperimentSpec | None
    scale: ScaleCheck
    #: thresholds from the suite files' ``definitions`` (stuck_laps, failure_laps, ...)
    definitions: dict[str, Any] = field(default_factory=dict)

    @property
    def comparable(self) -> bool:
        """Published values may stand beside ours."""
        return self.scale.comparable and self.spec is not None

    def setting(self, key: str, default: Any = None) -> Any:
        """An experiment's own setting (suite entry), else the suite's definition."""
        if self.spec is not None and key in self.spec.extras:
            return self.spec.extras[key]
        return self.definitions.get(key, default)


def completed_runs(sample: Sample) -> pd.DataFrame:
    """runs.csv rows whose status is ``complete`` (diverged seeds have no final metrics)."""
    runs = sample.table("runs")
    if runs is None:
        return pd.DataFrame(columns=["arm", "repeat", "root_seed"])
    if "status" in runs:
        return runs[runs["status"].astype(str) == "complete"]
    return runs


def completed_episodes(sample: Sample) -> pd.DataFrame:
    """episodes.csv rows of completed (arm, repeat) pairs (all rows if runs.csv is absent)."""
    episodes = sample.table("episodes")
    if episodes is None:
        return pd.DataFrame(columns=["arm", "repeat", "episode"])
    runs = sample.table("runs")
    if runs is None or "status" not in runs:
        return episodes
    done = runs.loc[runs["status"].astype(str) == "complete", ["arm", "repeat"]]
    return episodes.merge(done.drop_duplicates(), on=["arm", "repeat"], how="inner")


def incomplete_runs(sample: Sample) -> list[tuple[str, str, int]]:
    """(arm, status, count) of the runs of ``sample`` that did not complete, in run order."""
    runs = sample.table("runs")
    if runs is None or "status" not in runs:
        return []
    other = runs[runs["status"].astype(str) != "complete"]
    counts = other.groupby([other["arm"].astype(str), other["status"].astype(str)],
                           sort=False).size()
    return [(arm, status, int(count)) for (arm, status), count in counts.items()]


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


def _config(sample: Sample, key: str) -> Any:
    return sample.flat_config.get(key)


# --- per-run flags: stuck and failed runs ---------------------------------------------------

#: derived runs.csv columns: True / False per run, NaN where the rule does not apply
STUCK, FAILED = "_stuck", "_failed"


@dataclass(frozen=True)
class ShareRule:
    """Which derived flag a metric's stuck / failed share counts, and its definition."""

    stuck: str | None = None
    failed: str | None = None


def last_episode_blocked_share(sample: Sample) -> pd.DataFrame:
    """Per (arm, repeat): ``blocked_ticks / ticks`` of the run's last episode."""
    episodes = completed_episodes(sample)
    if episodes.empty or not {"blocked_ticks", "ticks"} <= set(episodes.columns):
        return pd.DataFrame(columns=["arm", "repeat", "blocked_share"])
    last = episodes.loc[episodes.groupby(["arm", "repeat"])["episode"].idxmax()]
    share = pd.to_numeric(last["blocked_ticks"], errors="coerce") / pd.to_numeric(
        last["ticks"], errors="coerce")
    return pd.DataFrame({"arm": last["arm"].astype(str).to_numpy(),
                         "repeat": last["repeat"].to_numpy(), "blocked_share": share.to_numpy()})


def with_flags(sample: Sample, ctx: Context) -> tuple[pd.DataFrame, dict[str, ShareRule],
                                                       list[str]]:
    """Complete runs with the derived ``_stuck_<metric>`` / ``_failed_<metric>`` columns,
    the rule per metric and the definitions (notes) of the flags that apply."""
    runs = completed_runs(sample).copy()
    rules: dict[str, ShareRule] = {}
    notes: list[str] = []
    stuck_laps = ctx.setting("stuck_laps")
    protocol = sample.protocol

    def laps_flag(metric: str, phase: str) -> None:
        if stuck_laps is None or metric not in runs:
            return
        values = pd.to_numeric(runs[metric], errors="coerce")
        runs[f"{STUCK}_{metric}"] = (values < float(stuck_laps)).where(values.notna())
        rules[metric] = ShareRule(stuck=f"{STUCK}_{metric}")
        notes.append(f"Stuck: fewer than {stuck_laps:g} lap(s) {phase} (definition: "
                     "hebbrun/suites/msc.yaml, definitions.stuck_laps).")

    if protocol == "laps":
        laps_flag("laps", "in the run")
    elif protocol == "train_eval":
        laps_flag("eval_laps", "in the evaluation phase")
    elif protocol == "crash_count" and "success" in runs:
        success = pd.to_numeric(runs["success"], errors="coerce").fillna(0) > 0
        runs[f"{FAILED}_final_laps"] = ~success
        laps_flag("final_laps", "in the crash-free final episode")
        rules["final_laps"] = ShareRule(stuck=rules.get("final_laps", ShareRule()).stuck,
                                        failed=f"{FAILED}_final_laps")
        notes.append("Failed: no crash-free episode within the episode budget (final_laps "
                     "empty; the mean and median are over the runs that succeeded).")
    elif protocol == "cartpole_solve" and "solved" in runs:
        runs[f"{FAILED}_episodes_to_solve"] = ~(pd.to_numeric(runs["solved"], errors="coerce")
                                               .fillna(0) > 0)
        rules["episodes_to_solve"] = ShareRule(failed=f"{FAILED}_episodes_to_solve")
        notes.append("Failed: not solved within the episode budget (episodes_to_solve is "
                     "averaged over the solved runs only).")
    elif protocol == "convergence":
        threshold = ctx.setting("stuck_blocked_share")
        blocked = last_episode_blocked_share(sample)
        if threshold is not None and not blocked.empty:
            runs = runs.merge(blocked, on=["arm", "repeat"], how="left")
            flag = (runs["blocked_share"] >= float(threshold)).where(runs["blocked_share"].notna())
            runs[f"{STUCK}_final_mean_reward"] = flag
            rules["final_mean_reward"] = ShareRule(stuck=f"{STUCK}_final_mean_reward")
            notes.append(f"Stuck in the last episode: at least {float(threshold):.0%} of its "
                         "ticks blocked (blocked_ticks / ticks of episodes.csv: touching a wall "
                         "without moving; hebbrun/suites/msc.yaml, "
                         "definitions.stuck_blocked_share).")
    return runs, rules, notes


def _share(frame: pd.DataFrame, column: str | None) -> Share | None:
    if column is None or column not in frame:
        return None
    flags = frame[column].dropna()
    return share_of(flags.astype(bool))


# --- the summary table ----------------------------------------------------------------------

def summary_columns(with_stuck: bool, with_failed: bool, with_published: bool) -> list[Column]:
    """Columns of a summary table (stuck, failed and published only where they apply)."""
    columns = [
        Column("metric", "metric"), Column("arm", "arm"), Column("root_seed", "root seed"),
        Column("statistic", "statistic"), Column("n", "n", 0), Column("value", "ours", 3),
        Column("sd", "SD", 3), Column("ci_low", "95% CI low (t)", 3),
        Column("ci_high", "95% CI high (t)", 3), Column("median", "median", 3),
    ]
    if with_stuck:
        columns += [Column("stuck", "stuck: k of n (share; 95% CI)")]
    if with_failed:
        columns += [Column("failed", "failed: k of n (share; 95% CI)")]
    if with_published:
        columns += [Column("published", "published", 2),
                    Column("difference", "ours - published", 3), Column("source", "source")]
    return columns


def _stat_row(frame: pd.DataFrame, metric: str, arm: str, seed: str,
              rule: ShareRule | None) -> dict[str, Any]:
    summary = summarize(pd.to_numeric(frame[metric], errors="coerce"))
    row: dict[str, Any] = {"metric": metric, "arm": arm, "root_seed": seed, "statistic": "mean",
                           "n": summary.n, "value": summary.mean, "sd": summary.sd,
                           "ci_low": summary.ci_low, "ci_high": summary.ci_high,
                           "median": summary.median}
    for kind in ("stuck", "failed"):
        share = _share(frame, getattr(rule, kind) if rule else None)
        if share is not None:
            row[kind] = share_text(share)
    return row


def summary_rows(runs: pd.DataFrame, metric: str, arms: list[str], ctx: Context,
                 rule: ShareRule | None = None) -> list[dict[str, Any]]:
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
                           rule)
        for reference in references:
            if reference.statistic == "mean" and reference.arms == (arm,):
                pooled.update(_compare(pooled["value"], reference.value, reference.source))
        rows.append(pooled)
        if len(seeds) > 1:
            for seed in seeds:
                rows.append(_stat_row(mine[mine["root_seed"] == seed], metric, arm,
                                      _seed_text([seed]), rule))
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
    runs, rules, flag_notes = with_flags(sample, ctx)
    rows: list[dict[str, Any]] = []
    for metric in metrics:
        rows.extend(summary_rows(runs, metric, sample.arms, ctx, rules.get(metric)))
    with_stuck = any("stuck" in r for r in rows)
    with_failed = any("failed" in r for r in rows)
    with_published = any("published" in r for r in rows)
    method = [MEAN_CI_METHOD + "; 'median' is the sample median."]
    if with_stuck or with_failed:
        method.append(f"Stuck / failed: k of n (share; {SHARE_CI_METHOD}).")
    seeds_note = (["Rows 'all' pool every root seed; the rows below them are one root seed "
                   "each (one root seed is one draw of the experiment)."]
                  if len(sample.root_seeds) > 1 else [])
    return Table(
        name=f"{sample.name}_{suffix}",
        title=title,
        columns=summary_columns(with_stuck, with_failed, with_published),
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


# --- one builder per protocol --------------------------------------------------------------

def _learning(sample: Sample) -> str:
    learning = _config(sample, "protocol.learning")
    return "learning off" if learning is False else "learning on"


def laps_tables(sample: Sample, ctx: Context) -> list[Table]:
    """laps protocol: laps and crashes per run in one run of ``ticks`` ticks."""
    runs = completed_runs(sample)
    ticks = values_text(runs.get("ticks", pd.Series(dtype=float)), "ticks")
    return [summary_table(
        sample, ctx, ["laps", "crashes"],
        f"{sample.heading}: laps and crashes per run in {ticks} with {_learning(sample)}")]


def train_eval_tables(sample: Sample, ctx: Context) -> list[Table]:
    """train_eval: laps in the evaluation phase (learning off) after training."""
    episodes = completed_episodes(sample)
    ticks = {}
    if "phase" in episodes:
        for phase in ("train", "eval"):
            ticks[phase] = values_text(episodes.loc[episodes["phase"] == phase, "ticks"])
    notes = (["Published min/max of eval_laps: the range novelty-RAAHN 'performed in'."]
             if ctx.comparable else [])
    return [summary_table(
        sample, ctx, ["eval_laps", "train_laps", "eval_crashes"],
        f"{sample.heading}: laps in {ticks.get('eval', '?')} ticks with learning off after "
        f"{ticks.get('train', '?')} ticks of training", notes=notes)]


def optimum_reward(sample: Sample, ctx: Context) -> float:
    """The optimum of eq. 5-1 as the protocol computed it (runs.csv ``optimum_reward``, from
    the env's speed limits), else the suite's reference value."""
    runs = sample.table("runs")
    if runs is not None and "optimum_reward" in runs and runs["optimum_reward"].notna().any():
        return float(runs["optimum_reward"].dropna().iloc[0])
    return float(ctx.setting("optimum_reward", 7.0628))


def convergence_tables(sample: Sample, ctx: Context) -> list[Table]:
    """convergence: mean global reward of the last episode (MSc Fig. 5-1)."""
    optimum = optimum_reward(sample, ctx)
    runs = completed_runs(sample)
    episodes = completed_episodes(sample)
    count = values_text(runs.get("episodes", pd.Series(dtype=float)))
    ticks = values_text(episodes.get("ticks", pd.Series(dtype=float)))
    return [summary_table(
        sample, ctx, ["final_mean_reward"],
        f"{sample.heading}: mean particular reward r_k of the last episode "
        f"({count} episodes of {ticks} ticks, agent kept)",
        notes=[f"Optimum of eq. 5-1: 1.3 * 1 + 0.3 * |(15, 12)| = {optimum:.3f} "
               "(the thesis prints 6.96, an arithmetic slip)."],
    )]


def _success_note(sample: Sample, flag: str, what: str) -> list[str]:
    runs = completed_runs(sample)
    if runs.empty or flag not in runs:
        return []
    parts = []
    for arm in sample.arms:
        values = runs.loc[runs["arm"].astype(str) == arm, flag]
        parts.append(f"{arm} {int(values.fillna(0).astype(float).sum())} of {len(values)}")
    return [f"Runs that {what}: " + ", ".join(parts) + "."]


def crash_count_tables(sample: Sample, ctx: Context) -> list[Table]:
    """crash_count: final laps of the crash-free episode (Fig. 5-3), episodes to success."""
    episodes = completed_episodes(sample)
    success_ticks = values_text(
        episodes.loc[pd.to_numeric(episodes.get("success", pd.Series(dtype=float)),
                                   errors="coerce") > 0, "ticks"]
        if "success" in episodes else pd.Series(dtype=float))
    if success_ticks == "?":
        success_ticks = values_text([_config(sample, "protocol.success_ticks")])
    budget = values_text([_config(sample, "protocol.max_episodes")])
    return [summary_table(
        sample, ctx, ["final_laps", "episodes_to_success", "total_crashes"],
        f"{sample.heading}: laps of the first {success_ticks}-tick crash-free episode "
        f"(at most {budget} episodes)",
        notes=_success_note(sample, "success", f"reached {success_ticks} crash-free ticks"),
    )]


def cartpole_tables(sample: Sample, ctx: Context) -> list[Table]:
    """cartpole_solve: episodes until the mean return of ``window`` episodes reached 195."""
    window = values_text([_config(sample, "protocol.window")])
    threshold = _config(sample, "protocol.threshold")
    budget = values_text([_config(sample, "protocol.max_episodes")])
    level = f"{float(threshold):g}" if threshold is not None else "?"
    return [summary_table(
        sample, ctx, ["episodes_to_solve", "best_mean_return_100"],
        f"{sample.heading}: episodes until the mean return of {window} episodes reached "
        f"{level} (budget {budget} episodes)",
        notes=_success_note(sample, "solved", "solved"),
    )]


def angle_sweep_tables(sample: Sample, ctx: Context) -> list[Table]:
    """angle_sweep: BSc Tables 5 and 6 with our values beside (hebbrun.report.sweep_tables)."""
    from hebbrun.report.sweep_tables import sweep_checkpoint_table, sweep_overall_table

    return [sweep_overall_table(sample, ctx), sweep_checkpoint_table(sample, ctx)]


TABLE_BUILDERS: dict[str, Callable[[Sample, Context], list[Table]]] = {
    "laps": laps_tables,
    "train_eval": train_eval_tables,
    "convergence": convergence_tables,
    "crash_count": crash_count_tables,
    "cartpole_solve": cartpole_tables,
    "angle_sweep": angle_sweep_tables,
}
