"""The section every protocol gets from its contract alone (a protocol's own
:class:`~hebbrun.protocols.base.ProtocolReport` replaces either part).

- **table**: the summary of the contract's headline runs.csv columns per arm (and root
  seed): the mean with its Student t interval, a ``bool`` column as k of n with its
  Clopper-Pearson interval, the stuck / failed shares of the contract's rules, and the
  published values at the published scale;
- **figure**: per-episode curves of the numeric episodes.csv columns (mean over the runs
  with its t interval, per arm).
"""

from __future__ import annotations

from hebbrun.report.context import Context
from hebbrun.report.figures import episode_curves
from hebbrun.report.pool import Sample, completed_episodes
from hebbrun.report.section import FigureEntry
from hebbrun.report.summary_tables import summary_table
from hebbrun.report.tables import Table


def headline_of(sample: Sample) -> list[str]:
    """The contract's headline columns, else every numeric runs.csv column."""
    contract = sample.contract
    return list(contract.headline or (*contract.numeric("runs"), *contract.binary))


def generic_tables(sample: Sample, ctx: Context) -> list[Table]:
    """The summary table of the headline columns."""
    metrics = headline_of(sample)
    if not metrics:
        return []
    return [summary_table(sample, ctx, metrics,
                          f"{sample.heading}: {', '.join(metrics)} per run (protocol "
                          f"{sample.protocol}, its contract's headline columns)")]


def generic_figures(sample: Sample, ctx: Context) -> list[FigureEntry]:
    """Per-episode curves of the numeric episodes.csv columns."""
    columns = sample.contract.numeric("episodes")
    if not columns:
        return []
    episodes = completed_episodes(sample)
    runs = episodes[["arm", "repeat"]].drop_duplicates().shape[0] if not episodes.empty else 0
    return [FigureEntry(
        "episode_curves",
        f"{', '.join(columns)} per episode: the mean over the complete runs ({runs} in all) "
        "with its 95% t interval, per arm.",
        episode_curves(episodes, columns, f"{sample.heading}: episodes.csv per episode "
                                          f"(protocol {sample.protocol})", ctx.styles))]
