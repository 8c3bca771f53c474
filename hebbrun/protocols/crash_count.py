"""``crash_count``: episodes until a crash-free episode (MSc 5-2, ``crashcounting_test``).

Termination rule, per car (thesis text and code agree):

- an episode lasts at least ``min_ticks`` (2,500): a crash before then ends the episode
  when the 2,500th tick has passed; a crash after that ends it at once;
- an episode of ``success_ticks`` (10,000) ticks without any crash is a success: learning
  stops for that run and the episode's laps are its final performance (MSc Fig. 5-3);
- at most ``max_episodes`` (50) episodes per run.

The agent (weights, novelty buffer) is kept across episodes; the car is reset to the start
pose. Deviations from the thesis code, both deliberate: (1) the code skips the learning
update of the tick that ends an episode; we apply it (one update in at least 2,500);
(2) the code stops when its episode counter reaches 50, i.e. after 49 episodes; we run 50.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from hebbrun.core.config import bounded
from hebbrun.engine.results import RepeatResult
from hebbrun.protocols.base import (
    Arm,
    Job,
    Protocol,
    ReportContract,
    ShareRule,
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
    checkpoints_in,
    frozen_eval_on,
    frozen_ticks,
    with_frozen_eval,
)


@dataclass
class CrashCountConfig(CarRewardConfig, FrozenEvalConfig):
    """Schema of ``conf/protocol/crash_count.yaml``. ``eval_every`` / ``eval_ticks``:
    frozen-policy evaluation (:mod:`hebbrun.protocols.frozen_eval`), off by default (0) so
    that the thesis protocol is unchanged."""

    name: str = "crash_count"
    #: an episode lasts at least this long; a later crash ends it at once
    min_ticks: int = bounded(2_500, min=1)
    #: this many crash-free ticks = success; learning stops, laps recorded
    success_ticks: int = bounded(10_000, min=1)
    #: cap on episodes per run
    max_episodes: int = bounded(50, min=1)
    #: trajectories of the first repeats' episodes go to artifacts/
    record_repeats: int = bounded(1, min=0)


def episode_ends(ticks: np.ndarray, crashes: np.ndarray, min_ticks: int,
                 success_ticks: int) -> tuple[np.ndarray, np.ndarray]:
    """Which episodes end after this tick, and which of those are successes.

    Args:
        ticks: ticks driven in the current episode (after this tick), per car.
        crashes: crashes in the current episode so far, per car.

    Returns:
        (ended, success) boolean arrays.
    """
    failed = (ticks >= min_ticks) & (crashes > 0)
    success = (ticks >= success_ticks) & (crashes == 0)
    return failed | success, success


@register_protocol
class CrashCountProtocol(Protocol):
    name = "crash_count"
    config_class = CrashCountConfig
    contract = ReportContract(
        episodes={**CAR_EPISODES, "success": bool, **DIAGNOSTICS},
        runs=columns("episodes_to_success", "success", "final_laps", "total_crashes",
                     episodes_to_success=int, success=bool, total_crashes=int),
        headline=("success", "episodes_to_success", "final_laps"),
        objective="final_laps:mean",
        ranges=car_ranges("final_laps"),
        censored={"episodes_to_success": ("success", "protocol.max_episodes")},
        rules=(ShareRule.failed_unless(
                   "success", "final_laps", "no crash-free episode within the episode budget "
                   "(final_laps and episodes_to_success empty: their means are over the runs "
                   "that succeeded; the Kaplan-Meier median of episodes_to_success counts the "
                   "others as censored at the budget)"),
               stuck_laps("final_laps", "in the crash-free final episode")))
    report = "hebbrun.protocols.reports.frozen_eval:CRASH_COUNT"

    def __init__(self, cfg) -> None:
        super().__init__(cfg)
        self.contract = with_frozen_eval(type(self).contract, cfg)

    def check_arm(self, arm: Arm) -> None:
        check_car_arm(arm, self.name)
        check_frozen_eval(arm, self.cfg)
        if self.cfg.min_ticks > self.cfg.success_ticks:
            from hebbrun.core.config import ConfigError

            raise ConfigError("protocol.min_ticks: must not exceed protocol.success_ticks")

    def learning_ticks(self) -> int:
        """Run ticks of one repeat at most: every episode fails right before success_ticks."""
        return int(self.cfg.max_episodes) * int(self.cfg.success_ticks)

    def budget(self, arm: Arm) -> int:
        return self.learning_ticks() + frozen_ticks(self.cfg, self.learning_ticks())

    def planned_bytes(self, arm: Arm, batch_size: int) -> int:
        return recording_bytes(self.learning_ticks(), self.cfg.record_repeats, batch_size)

    def run(self, arm: Arm, jobs: list[Job], progress) -> Iterator[RepeatResult]:
        started = time.perf_counter()
        n = len(jobs)
        session = CarSession(arm, jobs, self.batch_rng(jobs), self.cfg)
        rows: list[list[dict]] = [[] for _ in jobs]
        episodes = np.zeros(n, dtype=np.int64)
        succeeded = np.zeros(n, dtype=bool)
        emitted = np.zeros(n, dtype=bool)
        session.start_recording(recorded_cars(jobs, int(self.cfg.record_repeats)))
        # frozen drives count beside the episodes (at most checkpoints_in(...) per seed)
        drives = (checkpoints_in(self.learning_ticks(), int(self.cfg.eval_every))
                  if frozen_eval_on(self.cfg) else 0)
        bar = progress(total=n * (int(self.cfg.max_episodes) + drives),
                       desc=f"{arm.name} episodes" + (" + frozen drives" if drives else ""),
                       unit="episode")
        if drives:
            session.frozen.on_drive = lambda seeds, ticks: bar.update(seeds)
        learning = np.ones(n, dtype=bool)
        while not emitted.all():
            session.tick(learning)
            ended, success = episode_ends(session.sim.tick, session.sim.crashes,
                                          int(self.cfg.min_ticks), int(self.cfg.success_ticks))
            ended &= ~session.finished
            ended |= session.finished & ~emitted  # diverged seeds end now
            for car, row in zip(np.flatnonzero(ended), session.episode_rows(np.flatnonzero(ended))):
                row["success"] = bool(success[car])
                rows[car].append(row)
            episodes += ended
            succeeded |= ended & success
            bar.update(int(ended.sum()))
            done = ended & (succeeded | (episodes >= int(self.cfg.max_episodes)) | session.diverged)
            if done.any():
                session.finished |= done
                wall = time.perf_counter() - started
                for car in np.flatnonzero(done):
                    bar.update(int(self.cfg.max_episodes) - int(episodes[car]))
                    if drives:
                        bar.update(drives - session.frozen.drives(car))
                    yield self._result(session, car, jobs[car], rows[car],
                                       bool(succeeded[car]), wall)
                emitted |= done
            session.end_episodes(ended & ~done)
        bar.close()

    def _result(self, session: CarSession, car: int, job: Job, rows: list[dict],
                success: bool, wall: float) -> RepeatResult:
        run = {"episodes_to_success": len(rows) if success else None, "success": success,
               "final_laps": rows[-1]["laps"] if success else None,
               "total_crashes": int(sum(row["crashes"] for row in rows))}
        result = finish_car_run(session, car, job, rows, run, wall)
        result.artifacts = session.recorded(car)
        return result
