"""``cartpole_solve``: episodes until gymnasium's CartPole-v0 is solved (MSc 5-2).

Solved (gym's definition, as the MSc thesis uses it): the mean return of 100 consecutive
episodes reaches 195. The thesis text words it as "alive for at least 195 steps, for 100 consecutive
episodes", which is stricter (every one of the 100); ``criterion: all`` applies that
reading. Thesis: sign network with episodic global reward, 10 runs, solved in 343.3
episodes on average. ``episodes_to_solve`` is the number of episodes after which the
criterion first held (so at least ``window``).

Learners that learn online (sign_net, the car structure with eq. 5-3 preprocessing) or not
at all run batched through the learner interface: B seeds, each with its own copy of the env
seeded from its job, stepped in lockstep by the episode driver
(:class:`~hebbrun.protocols.drivers.EpisodeDriver`: act, env step, observe with the env's
reward, ``end_episode`` at episode ends). Learners with their own training loop (PPO) train
one seed at a time (``Learner.train``).

Any env that declares its own per-step reward and episodes it ends itself runs here (a
plugin's gymnasium env too); the threshold is ``protocol.threshold`` or the env's declared
solve threshold (cart-pole: 195), and a return is the sum of the env's rewards.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np

from hebbrun.core.config import ConfigError, bounded, typed
from hebbrun.core.declarations import (
    EPISODIC,
    STEP_REWARD,
    env_declaration,
    widest_return_range,
)
from hebbrun.engine.assembly import build_learner, check_pairing
from hebbrun.engine.results import RepeatResult
from hebbrun.envs.vector import int_seed
from hebbrun.protocols.base import (
    Arm,
    Job,
    Protocol,
    ReportContract,
    ShareRule,
    columns,
    register_protocol,
)
from hebbrun.protocols.drivers import EpisodeDriver, vector_env

#: learning modes (LearnerDeclaration.learns) this protocol drives
STEPWISE = ("online", "never")
#: what the env must declare: its own reward per step (returns), episodes it ends itself
NEEDS = (STEP_REWARD, EPISODIC)


@dataclass
class CartPoleSolveConfig:
    """Schema of ``conf/protocol/cartpole_solve.yaml``."""

    name: str = "cartpole_solve"
    max_episodes: int = bounded(1000, min=1)  # budget per run
    window: int = bounded(100, min=1)  # consecutive episodes the criterion looks at
    #: return to reach; null: the env's own solve threshold (env.solve_threshold: 195 on
    #: cart-pole)
    threshold: float | None = None
    #: mean: mean of the window >= threshold (gym); all: every episode (thesis wording)
    criterion: Literal["mean", "all"] = "mean"


def solved_after(returns: list[float], window: int, threshold: float, criterion: str) -> bool:
    """Whether the last ``window`` returns satisfy the solve criterion."""
    if len(returns) < window:
        return False
    recent = np.asarray(returns[-window:])
    return bool(recent.mean() >= threshold) if criterion == "mean" else bool(
        (recent >= threshold).all())


def job_int_seed(job: Job) -> int:
    """A 31-bit integer seed of a job's stream (for gymnasium resets, SB3)."""
    return int_seed(job.seed)


@register_protocol
class CartPoleSolveProtocol(Protocol):
    name = "cartpole_solve"
    config_class = CartPoleSolveConfig
    contract = ReportContract(
        episodes=columns("return", "steps", "mean_modulation", "weight_norm_output", steps=int),
        runs=columns("solved", "episodes_to_solve", "best_mean_return_100", "episodes",
                     solved=bool, episodes_to_solve=int, episodes=int),
        headline=("solved", "episodes_to_solve"),
        objective="best_mean_return_100:mean",
        censored={"episodes_to_solve": ("solved", "protocol.max_episodes")},
        rules=(ShareRule.failed_unless(
            "solved", "episodes_to_solve", "not solved within the episode budget "
            "(episodes_to_solve: its mean is over the solved runs only; the Kaplan-Meier "
            "median counts the others as censored at the budget)"),))
    report = "hebbrun.protocols.reports.cartpole:CARTPOLE_SOLVE"

    @property
    def settings(self) -> CartPoleSolveConfig:
        """The protocol config as its schema dataclass (typed values, nothing re-cast)."""
        return typed("protocol", self.cfg)

    def check_arm(self, arm: Arm) -> None:
        where = f"arms.{arm.name}.env"
        env = env_declaration(arm.env, where)
        env.require(NEEDS, self.name, where)
        self.threshold(arm)
        if self._spec(arm).learns in STEPWISE and env.make_vector_env is None:
            raise ConfigError(f"{where}.name: cartpole_solve drives learners step by step on a "
                              f"vector env; env '{env.name}' declares none (make_vector_env)")

    def check_arms(self, arms: list[Arm]) -> None:
        """Record the range of this run's returns in its contract: an episode's return is at
        most the env's horizon x its highest step reward (200 on CartPole-v0, 500 on v1), so
        the report cuts their intervals there; an env that declares no reward range (a
        plugin's) leaves the return unbounded."""
        bounds = widest_return_range(env_declaration(arm.env) for arm in arms)
        self.contract = replace(type(self).contract, ranges={
            **type(self).contract.ranges, "return": bounds, "best_mean_return_100": bounds})

    def _spec(self, arm: Arm):
        env = env_declaration(arm.env, f"arms.{arm.name}.env")
        return check_pairing(arm.agent, arm.modulation, env,
                             learns=(*STEPWISE, "trainer"), protocol=self.name,
                             where=f"arms.{arm.name}.")

    def threshold(self, arm: Arm) -> float:
        """``protocol.threshold``, or the env's declared solve threshold."""
        if self.settings.threshold is not None:
            return self.settings.threshold
        declared = env_declaration(arm.env).solve_threshold
        if declared is None:
            raise ConfigError(f"protocol.threshold: env '{arm.env.name}' declares no solve "
                              "threshold; set the return to reach (protocol.threshold=...)")
        return float(declared)

    def _solved(self, arm: Arm, returns: list[float], threshold: float) -> bool:
        settings = self.settings
        return solved_after(returns, settings.window, threshold, settings.criterion)

    def budget(self, arm: Arm) -> int:
        return self.settings.max_episodes * (env_declaration(arm.env).horizon or 200)

    def run(self, arm: Arm, jobs: list[Job], progress) -> Iterator[RepeatResult]:
        if self._spec(arm).learns in STEPWISE:
            yield from self._run_stepwise(arm, jobs, progress)
        else:
            learner = build_learner(arm.agent, arm.modulation, env_declaration(arm.env), len(jobs),
                                    self.batch_rng(jobs))
            if self._spec(arm).trains_batched:
                yield from self._run_trainer_batched(arm, learner, jobs, progress)
                return
            for index, job in enumerate(jobs):
                yield self._run_trainer(arm, learner, index, job, progress)

    def _result(self, job: Job, returns: list[float], rows: list[dict], solved_at: int | None,
                wall: float, learner, index: int, steps: int,
                diverged: bool = False) -> RepeatResult:
        window = self.settings.window
        means = [float(np.mean(returns[i - window:i])) for i in range(window, len(returns) + 1)]
        run = {"status": "diverged" if diverged else "complete", "solved": solved_at is not None,
               "episodes_to_solve": solved_at,
               "best_mean_return_100": max(means) if means else None,
               "episodes": len(returns)}
        return RepeatResult(repeat=job.repeat, episodes=rows, run=run,
                            timing=[{"stage": "total", "wall_time_s": wall, "steps": steps}],
                            message="weights became non-finite; this seed stopped" if diverged
                            else "", agent_state=learner.dump(index),
                            agent_suffix=learner.artifact_suffix)

    def _run_stepwise(self, arm: Arm, jobs: list[Job], progress) -> Iterator[RepeatResult]:
        """B seeds on B copies of the env in lockstep (:class:`EpisodeDriver`), each copy
        seeded from its job; a seed stops once solved, diverged or out of episodes."""
        started = time.perf_counter()
        n = len(jobs)
        env = env_declaration(arm.env)
        learner = build_learner(arm.agent, arm.modulation, env, n, self.batch_rng(jobs))
        driver = EpisodeDriver(vector_env(env, n), learner,
                               seed=[job_int_seed(job) for job in jobs])
        returns: list[list[float]] = [[] for _ in jobs]
        rows: list[list[dict]] = [[] for _ in jobs]
        running = np.ones(n, dtype=bool)
        max_episodes = self.settings.max_episodes
        threshold = self.threshold(arm)
        bar = progress(total=n * max_episodes, desc=f"{arm.name} episodes", unit="episode")
        while running.any():
            done = driver.step(running)
            if done.any():
                diagnostics = driver.end_episodes(done, ("mean_modulation", "weight_norm_output"))
                for car in np.flatnonzero(done):
                    returns[car].append(float(driver.returns[car]))
                    rows[car].append({"return": float(driver.returns[car]),
                                      "steps": int(driver.lengths[car]), **diagnostics[car]})
                bar.update(int(done.sum()))
            driver.restart()
            for car in np.flatnonzero(done):
                solved = self._solved(arm, returns[car], threshold)
                diverged = bool(learner.diverged[car])
                if solved or diverged or len(returns[car]) >= max_episodes:
                    running[car] = False
                    bar.update(max_episodes - len(returns[car]))
                    steps = int(sum(row["steps"] for row in rows[car]))
                    yield self._result(jobs[car], returns[car], rows[car],
                                       len(returns[car]) if solved else None,
                                       time.perf_counter() - started, learner, int(car), steps,
                                       diverged)
        bar.close()

    def _run_trainer(self, arm: Arm, learner, index: int, job: Job, progress) -> RepeatResult:
        started = time.perf_counter()
        returns: list[float] = []
        rows: list[dict] = []
        solved_at: list[int] = []
        max_episodes, threshold = self.settings.max_episodes, self.threshold(arm)

        def on_episode(episode: int, episode_return: float, length: int) -> bool:
            returns.append(float(episode_return))
            rows.append({"return": float(episode_return), "steps": int(length),
                         "mean_modulation": None, "weight_norm_output": None})
            if not solved_at and self._solved(arm, returns, threshold):
                solved_at.append(len(returns))
            return bool(solved_at) or len(returns) >= max_episodes

        learner.train(index, env_declaration(arm.env).make_env, job_int_seed(job), self.budget(arm),
                      on_episode, progress)
        # SB3 may finish a few episodes of other envs in the same step: keep what counted
        cut = solved_at[0] if solved_at else min(len(returns), max_episodes)
        steps = int(sum(row["steps"] for row in rows[:cut]))
        return self._result(job, returns[:cut], rows[:cut], solved_at[0] if solved_at else None,
                            time.perf_counter() - started, learner, index, steps)

    def _run_trainer_batched(self, arm: Arm, learner, jobs: list[Job],
                             progress) -> Iterator[RepeatResult]:
        """Every seed trained at once in the learner's loop (``train_batch``); a seed stops
        once solved or out of episodes (its state frozen there), as in :meth:`_run_trainer`."""
        started = time.perf_counter()
        n = len(jobs)
        returns: list[list[float]] = [[] for _ in jobs]
        rows: list[list[dict]] = [[] for _ in jobs]
        solved_at: list[int | None] = [None] * n
        walls = [0.0] * n
        max_episodes, threshold = self.settings.max_episodes, self.threshold(arm)

        def on_episode(index: int, episode_return: float, length: int) -> bool:
            returns[index].append(float(episode_return))
            rows[index].append({"return": float(episode_return), "steps": int(length),
                                "mean_modulation": None, "weight_norm_output": None})
            if self._solved(arm, returns[index], threshold):
                solved_at[index] = len(returns[index])
            stop = solved_at[index] is not None or len(returns[index]) >= max_episodes
            if stop:
                walls[index] = time.perf_counter() - started
            return stop

        env = env_declaration(arm.env)
        learner.train_batch(env.make_vector_env, [job_int_seed(job) for job in jobs],
                            self.budget(arm), on_episode, progress, desc=f"{arm.name} steps")
        for index, job in enumerate(jobs):
            steps = int(sum(row["steps"] for row in rows[index]))
            yield self._result(job, returns[index], rows[index], solved_at[index],
                               walls[index] or time.perf_counter() - started, learner, index,
                               steps)
