"""``train_eval``: train N ticks, reset the car, drive M ticks with learning off (MSc 2-2-4).

Thesis (the author's own experiment): 12,000 training ticks, then 10,000 evaluation ticks
without training, 10 runs per agent; Hebbian 9.86 laps, novelty-RAAHN 9.91 (9.81-10.04).
Episode 0 of each run is the training phase, episode 1 the evaluation phase.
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


@dataclass
class TrainEvalConfig(CarRewardConfig):
    """Schema of ``conf/protocol/train_eval.yaml``."""

    name: str = "train_eval"
    #: the reward of learners that read one (CarRewardConfig): lap progress
    reward: Literal["distance_speed", "lap_progress"] = "lap_progress"
    #: training phase (thesis: 12,000)
    train_ticks: int = bounded(12_000, min=1)
    #: evaluation phase, learning off (thesis: 10,000)
    eval_ticks: int = bounded(10_000, min=1)
    #: evaluation trajectories of the first repeats go to artifacts/
    record_repeats: int = bounded(1, min=0)


@register_protocol
class TrainEvalProtocol(Protocol):
    name = "train_eval"
    config_class = TrainEvalConfig
    contract = ReportContract(
        episodes={"phase": str, **CAR_EPISODES, **DIAGNOSTICS},
        runs=columns("train_laps", "train_crashes", "eval_laps", "eval_crashes",
                     train_crashes=int, eval_crashes=int),
        headline=("train_laps", "eval_laps", "eval_crashes"),
        objective="eval_laps:mean",
        ranges=car_ranges("train_laps", "eval_laps"),
        rules=(stuck_laps("eval_laps", "in the evaluation phase"),))
    report = "hebbrun.protocols.reports.car:TRAIN_EVAL"

    def check_arm(self, arm: Arm) -> None:
        check_car_arm(arm, self.name)

    def budget(self, arm: Arm) -> int:
        return int(self.cfg.train_ticks) + int(self.cfg.eval_ticks)

    def planned_bytes(self, arm: Arm, batch_size: int) -> int:
        # the evaluation phase is recorded
        return recording_bytes(self.cfg.eval_ticks, self.cfg.record_repeats, batch_size)

    def run(self, arm: Arm, jobs: list[Job], progress) -> Iterator[RepeatResult]:
        started = time.perf_counter()
        everyone = np.arange(len(jobs))
        session = CarSession(arm, jobs, self.batch_rng(jobs), self.cfg)
        phases = {}
        for phase, ticks, learning in (("train", self.cfg.train_ticks, True),
                                       ("eval", self.cfg.eval_ticks, False)):
            if phase == "eval":
                session.start_recording(recorded_cars(jobs, int(self.cfg.record_repeats)))
            on = np.full(len(jobs), learning)
            for _ in progress(range(int(ticks)), desc=f"{arm.name} {phase}", unit="tick"):
                session.tick(on)
            phases[phase] = [{"phase": phase, **row} for row in session.episode_rows(everyone)]
            if phase == "train":  # "the state of the agents is reset": car back to the start
                session.end_episodes(np.ones(len(jobs), dtype=bool))
        wall = time.perf_counter() - started
        for car, job in enumerate(jobs):
            train, evaluation = phases["train"][car], phases["eval"][car]
            run = {"train_laps": train["laps"], "train_crashes": train["crashes"],
                   "eval_laps": evaluation["laps"], "eval_crashes": evaluation["crashes"]}
            result = finish_car_run(session, car, job, [train, evaluation], run, wall)
            result.artifacts = session.recorded(car)
            yield result
