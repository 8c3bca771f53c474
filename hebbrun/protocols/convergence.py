"""``convergence``: episodes of fixed length, car reset each episode, agent kept (MSc 5-1).

Measures the mean particular reward r_k (eq. 5-1) per episode: MSc Fig. 5-1 shows it
converging to about 6.9 for the global-reward agent. The optimum permitted by the dynamics
is w_d * 1 + w_s * |(15, 12)| = 1.3 + 0.3 * 19.21 = 7.063 with the eq. 5-1 weights of the
arm's modulation config (the thesis text says 6.96: an arithmetic slip).
Thesis code (``convergence_test``) stops when the episode counter reaches 15, i.e. after 14
full episodes; we run the 15 the text describes.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from hebbrun.core.config import bounded
from hebbrun.engine.results import RepeatResult
from hebbrun.modulation.rewards import eq_5_1_weights
from hebbrun.protocols.base import (
    Arm,
    Job,
    Protocol,
    ReportContract,
    ShareRule,
    columns,
    register_protocol,
)
from hebbrun.protocols.car_contract import CAR_EPISODES, DIAGNOSTICS, car_ranges
from hebbrun.protocols.car_session import (
    CarRewardConfig,
    CarSession,
    check_car_arm,
    finish_car_run,
)
from hebbrun.protocols.frozen_eval import (
    FrozenEvalConfig,
    check_frozen_eval,
    frozen_ticks,
    with_frozen_eval,
)


@dataclass
class ConvergenceConfig(CarRewardConfig, FrozenEvalConfig):
    """Schema of ``conf/protocol/convergence.yaml``. ``eval_every`` / ``eval_ticks``:
    frozen-policy evaluation (:mod:`hebbrun.protocols.frozen_eval`), off by default (0) so
    that the thesis protocol is unchanged."""

    name: str = "convergence"
    #: thesis: 15
    episodes: int = bounded(15, min=1)
    #: thesis: 1,200
    ticks_per_episode: int = bounded(1_200, min=1)


def optimum_car_reward(env, modulation=None) -> float:
    """Largest r_k of eq. 5-1 the dynamics allow: nothing ahead, top speed (weights of the
    modulation config, or the global_reward defaults: :func:`eq_5_1_weights`)."""
    top_speed = math.hypot(float(env.max_speed), float(env.max_speed) * float(env.speed_y_ratio))
    distance_weight, speed_weight = eq_5_1_weights(modulation)
    return distance_weight * 1.0 + speed_weight * top_speed


@register_protocol
class ConvergenceProtocol(Protocol):
    name = "convergence"
    config_class = ConvergenceConfig
    contract = ReportContract(
        episodes={**CAR_EPISODES, **DIAGNOSTICS},
        runs=columns("episodes", "final_mean_reward", "optimum_reward", episodes=int),
        headline=("final_mean_reward",),
        objective="final_mean_reward:mean",
        ranges=car_ranges(),
        rules=(ShareRule.stuck_last_episode(
            "final_mean_reward", "blocked_ticks", "ticks", "stuck_blocked_share",
            "in the last episode at least {threshold:.0%} of its ticks blocked (blocked_ticks "
            "/ ticks of episodes.csv: touching a wall without moving)"),))
    report = "hebbrun.protocols.reports.frozen_eval:CONVERGENCE"

    def __init__(self, cfg) -> None:
        super().__init__(cfg)
        self.contract = with_frozen_eval(type(self).contract, cfg)

    def check_arm(self, arm: Arm) -> None:
        check_car_arm(arm, self.name)
        check_frozen_eval(arm, self.cfg)

    def learning_ticks(self) -> int:
        """Run ticks of one repeat."""
        return int(self.cfg.episodes) * int(self.cfg.ticks_per_episode)

    def budget(self, arm: Arm) -> int:
        return self.learning_ticks() + frozen_ticks(self.cfg, self.learning_ticks())

    def run(self, arm: Arm, jobs: list[Job], progress) -> Iterator[RepeatResult]:
        started = time.perf_counter()
        everyone = np.arange(len(jobs))
        session = CarSession(arm, jobs, self.batch_rng(jobs), self.cfg)
        learning = np.ones(len(jobs), dtype=bool)
        rows: list[list[dict]] = [[] for _ in jobs]
        # the frozen drives' ticks count beside the run's (batch ticks either way)
        bar = progress(total=self.budget(arm), desc=f"{arm.name} ticks", unit="tick")
        if session.frozen is not None:
            session.frozen.on_drive = lambda seeds, ticks: bar.update(ticks)
        for _ in range(int(self.cfg.episodes)):
            running = everyone[~session.finished]  # a diverged seed's last episode is kept
            for _ in range(int(self.cfg.ticks_per_episode)):
                session.tick(learning)
            bar.update(int(self.cfg.ticks_per_episode))
            for car, row in zip(running, session.episode_rows(running)):
                rows[car].append(row)
            session.end_episodes(~session.finished)
        bar.close()
        wall = time.perf_counter() - started
        optimum = optimum_car_reward(arm.env, arm.modulation)
        for car, job in enumerate(jobs):
            run = {"episodes": len(rows[car]), "final_mean_reward": rows[car][-1]["mean_reward"],
                   "optimum_reward": optimum}
            yield finish_car_run(session, car, job, rows[car], run, wall)
