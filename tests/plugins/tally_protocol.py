"""A user's own protocol with its own report table, as a plugin: one file (this) plus one
YAML (conf/protocol/tally.yaml).

Loaded through HEBBRUN_PLUGINS=plugins.tally_protocol. Each repeat flips ``flips`` coins per
episode; runs.csv says how many came up heads and whether every episode had a majority of
heads. The contract declares the CSVs; ``report`` names this module's ProtocolReport, whose
table builder adds a table of its own to the generic summary (the figures stay generic).
"""

from __future__ import annotations

from dataclasses import dataclass

from hebbrun.engine.results import RepeatResult
from hebbrun.protocols.base import (
    Protocol,
    ProtocolReport,
    ReportContract,
    ShareRule,
    columns,
    register_protocol,
)


@dataclass
class TallyConfig:
    name: str = "tally"
    episodes: int = 4
    flips: int = 10


@register_protocol
class TallyProtocol(Protocol):
    name = "tally"
    config_class = TallyConfig
    contract = ReportContract(
        episodes=columns("heads", "majority", heads=int, majority=bool),
        runs=columns("heads", "all_majority", heads=int, all_majority=bool),
        headline=("heads", "all_majority"),
        objective="heads:mean",
        rules=(ShareRule.failed_unless("all_majority", "heads",
                                       "an episode without a majority of heads"),))
    report = f"{__name__}:REPORT"

    def budget(self, arm):
        return int(self.cfg.episodes) * int(self.cfg.flips)

    def run(self, arm, jobs, progress):
        rng = self.batch_rng(jobs)
        flips = rng.random((int(self.cfg.episodes), int(self.cfg.flips))) < 0.5
        for b, job in enumerate(jobs):
            heads = flips[b].sum(axis=1)
            rows = [{"heads": int(h), "majority": bool(2 * h > self.cfg.flips)} for h in heads]
            yield RepeatResult(
                repeat=job.repeat, episodes=rows,
                run={"status": "complete", "heads": int(heads.sum()),
                     "all_majority": all(row["majority"] for row in rows)},
                timing=[{"stage": "total", "wall_time_s": 0.0, "steps": int(flips[b].size)}])


def tally_tables(sample, ctx):
    """The summary of the headline columns, then heads per episode per arm."""
    from hebbrun.report.pool import completed_episodes  # the report's toolkit, imported
    from hebbrun.report.summary_tables import summary_table  # only when a report is built
    from hebbrun.report.tables import Column, Table

    episodes = completed_episodes(sample)
    means = episodes.groupby(["arm", "episode"], sort=False)["heads"].mean()
    rows = [{"arm": arm, "episode": int(episode), "heads": float(value)}
            for (arm, episode), value in means.items()]
    per_episode = Table(name=f"{sample.name}_heads_per_episode",
                        title=f"{sample.heading}: mean heads per episode",
                        columns=[Column("arm", "arm"), Column("episode", "episode", 0),
                                 Column("heads", "mean heads", 2)],
                        rows=rows, notes=["Mean over the complete runs of each arm."])
    summary = summary_table(sample, ctx, ["heads", "all_majority"],
                            f"{sample.heading}: heads per run")
    return [summary, per_episode]


REPORT = ProtocolReport(tables=tally_tables)
