"""``laps``: a fresh agent per run drives N ticks with learning on (MSc 2-2-4, after [1]).

Thesis: 200 runs x 10,000 ticks; Hebbian 9.2 laps, novelty-RAAHN 8.8 laps on average.
One episode per run: the row in episodes.csv and runs.csv are the same run; with
``segment_ticks`` episodes.csv has one row per segment of the run instead (the car drives on).
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Literal

import numpy as np

from hebbrun.core.config import bounded
from hebbrun.engine.results import RepeatResult
from hebbrun.protocols.base import (
    Arm,
    Job,
    Protocol,
    ReportContract,
    columns,
    register_protocol,
)
from hebbrun.protocols.car_contract import CAR_EPISODES, DIAGNOSTICS, car_ranges, stuck_laps
from hebbrun.protocols.car_session import (
    CarRewardConfig,
    CarSession,
    check_car_arm,
    finish_car_run,
    recorded_cars,
    recording_bytes,
)
from hebbrun.protocols.frozen_eval import (
    FrozenEvalConfig,
    check_frozen_eval,
    frozen_ticks,
    with_frozen_eval,
)


@dataclass
class LapsConfig(CarRewardConfig, FrozenEvalConfig):
    """Schema of ``conf/protocol/laps.yaml``. ``eval_every`` / ``eval_ticks``: frozen-policy
    evaluation (:mod:`hebbrun.protocols.frozen_eval`; run ticks count whether learning is on
    or not), off by default (0) so that the thesis protocol is unchanged."""

    name: str = "laps"
    #: the reward of learners that read one (CarRewardConfig): lap progress
    reward: Literal["distance_speed", "lap_progress"] = "lap_progress"
    #: ticks per run (thesis: 10,000)
    ticks: int = bounded(10_000, min=1)
    #: learning on during the run
    learning: bool = True
    #: trajectories of the first repeats go to artifacts/ (replays)
    record_repeats: int = bounded(1, min=0)
    #: one episodes.csv row per this many ticks (a learning curve; the car is not reset, a
    #: row holds the segment's ticks, laps driven either way round, crashes, blocked ticks,
    #: means and diagnostics; runs.csv keeps the run's totals); null: one row for the run
    segment_ticks: int | None = bounded(None, min=1)


@register_protocol
class LapsProtocol(Protocol):
    name = "laps"
    config_class = LapsConfig
    contract = ReportContract(
        episodes={**CAR_EPISODES, **DIAGNOSTICS},
        runs=columns("ticks", "laps", "crashes", "blocked_ticks", ticks=int, crashes=int,
                     blocked_ticks=int),
        headline=("laps", "crashes"),
        objective="laps:mean",
        ranges=car_ranges("laps"),
        rules=(stuck_laps("laps", "in the run"),))
    report = "hebbrun.protocols.reports.frozen_eval:LAPS"

    def __init__(self, cfg) -> None:
        super().__init__(cfg)
        self.contract = with_frozen_eval(type(self).contract, cfg)

    def check_arm(self, arm: Arm) -> None:
        check_car_arm(arm, self.name)
        check_frozen_eval(arm, self.cfg)

    def budget(self, arm: Arm) -> int:
        return int(self.cfg.ticks) + frozen_ticks(self.cfg, int(self.cfg.ticks))

    def planned_bytes(self, arm: Arm, batch_size: int) -> int:
        return recording_bytes(self.cfg.ticks, self.cfg.record_repeats, batch_size)

    def run(self, arm: Arm, jobs: list[Job], progress) -> Iterator[RepeatResult]:
        started = time.perf_counter()
        everyone = np.arange(len(jobs))
        session = CarSession(arm, jobs, self.batch_rng(jobs), self.cfg)
        learning = np.full(len(jobs), bool(self.cfg.learning))
        session.start_recording(recorded_cars(jobs, int(self.cfg.record_repeats)))
        ticks, segment = int(self.cfg.ticks), self.cfg.segment_ticks
        segments: list[list[dict]] = [[] for _ in jobs]
        previous, angle = None, session.sim.lap_angle.copy()
        # the frozen drives' ticks count beside the run's (batch ticks either way)
        bar = progress(total=self.budget(arm), desc=f"{arm.name} ticks", unit="tick")
        if session.frozen is not None:
            session.frozen.on_drive = lambda seeds, frozen: bar.update(frozen)
        for tick in range(ticks):
            session.tick(learning)
            bar.update(1)
            if segment and ((tick + 1) % int(segment) == 0 or tick + 1 == ticks):
                totals = session.episode_rows(everyone)
                # laps driven in the segment, either way round (the run's laps is |total| / 360)
                laps = np.abs(session.sim.lap_angle - angle) / 360.0
                for car in everyone:
                    row = segment_row(totals[car], previous and previous[car])
                    if int(car) not in session.diverged_rows:
                        row["laps"] = float(laps[car])
                    segments[car].append(row)
                previous, angle = totals, session.sim.lap_angle.copy()
                session.learner.reset_diagnostics()
        bar.close()
        wall = time.perf_counter() - started
        rows = previous if segment else session.episode_rows(everyone)
        for car, job in enumerate(jobs):
            result = finish_car_run(session, car, job, segments[car] if segment else [rows[car]],
                                    {k: rows[car][k] for k in self.run_columns}, wall)
            result.artifacts = session.recorded(car)
            yield result


def segment_row(now: dict, before: dict | None) -> dict:
    """The row of a segment from the run's totals at its end (``now``) and at its start."""
    if before is None:
        return dict(now)
    row = dict(now)
    for key in ("ticks", "laps", "crashes", "blocked_ticks"):
        row[key] = now[key] - before[key]
    for key in ("mean_reward", "mean_speed"):  # means over the run so far -> of the segment
        if row["ticks"] and now[key] is not None and before[key] is not None:
            row[key] = (now[key] * now["ticks"] - before[key] * before["ticks"]) / row["ticks"]
        else:
            row[key] = None
    return row
