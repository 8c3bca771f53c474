"""``cartpole_solve``: episodes until gymnasium's CartPole-v0 is solved (MSc 5-2).

Solved (DESIGN.md; gym's definition): the mean return of 100 consecutive episodes reaches
195. The thesis text words it as "alive for at least 195 steps, for 100 consecutive
episodes", which is stricter (every one of the 100); ``criterion: all`` applies that
reading. Thesis: sign network with episodic global reward, 10 runs, solved in 343.3
episodes on average. ``episodes_to_solve`` is the number of episodes after which the
criterion first held (so at least ``window``).

Learners that learn online (sign_net, the car structure with eq. 5-3 preprocessing) or not
at all run batched through the learner interface: B seeds, each with its own CartPole-v0 env
seeded from its job, stepped in lockstep (act, env steps, observe with the env's reward,
``reset`` at episode ends). Learners with their own training loop (PPO) train one seed at a
time (``Learner.train``).
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Literal

import gymnasium as gym
import numpy as np

from hebbrun.core.config import ConfigError, bounded
from hebbrun.core.declarations import Feedback, Signals, env_declaration
from hebbrun.engine.assembly import build_learner, check_pairing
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

#: learning modes (LearnerDeclaration.learns) this protocol drives
STEPWISE = ("online", "never")


@dataclass
class CartPoleSolveConfig:
    """Schema of ``conf/protocol/cartpole_solve.yaml``."""

    name: str = "cartpole_solve"
    max_episodes: int = bounded(1000, min=1)  # budget per run
    window: int = bounded(100, min=1)  # consecutive episodes the criterion looks at
    threshold: float = 195.0  # return (= steps alive) to reach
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
    return int(job.seed.generate_state(1, np.uint32)[0] >> 1)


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
        rules=(ShareRule.failed_unless(
            "solved", "episodes_to_solve", "not solved within the episode budget "
            "(episodes_to_solve is averaged over the solved runs only)"),))
    report = "hebbrun.protocols.reports.cartpole:CARTPOLE_SOLVE"

    def check_arm(self, arm: Arm) -> None:
        if arm.env.name != "cartpole":
            raise ConfigError(f"arms.{arm.name}.env.name: cartpole_solve runs on env 'cartpole', "
                              f"not '{arm.env.name}'")
        self._spec(arm)

    def _spec(self, arm: Arm):
        env = env_declaration(arm.env, f"arms.{arm.name}.env")
        return check_pairing(arm.agent, arm.modulation, env,
                             learns=(*STEPWISE, "trainer"), protocol=self.name,
                             where=f"arms.{arm.name}.")

    def budget(self, arm: Arm) -> int:
        return int(self.cfg.max_episodes) * 200

    def run(self, arm: Arm, jobs: list[Job], progress) -> Iterator[RepeatResult]:
        if self._spec(arm).learns in STEPWISE:
            yield from self._run_stepwise(arm, jobs, progress)
        else:
            learner = build_learner(arm.agent, arm.modulation, env_declaration(arm.env), len(jobs),
                                    self.batch_rng(jobs))
            for index, job in enumerate(jobs):
                yield self._run_trainer(arm, learner, index, job, progress)

    def _result(self, job: Job, returns: list[float], rows: list[dict], solved_at: int | None,
                wall: float, learner, index: int, diverged: bool = False) -> RepeatResult:
        window = int(self.cfg.window)
        means = [float(np.mean(returns[i - window:i])) for i in range(window, len(returns) + 1)]
        run = {"status": "diverged" if diverged else "complete", "solved": solved_at is not None,
               "episodes_to_solve": solved_at,
               "best_mean_return_100": max(means) if means else None,
               "episodes": len(returns)}
        steps = int(sum(returns))
        return RepeatResult(repeat=job.repeat, episodes=rows, run=run,
                            timing=[{"stage": "total", "wall_time_s": wall, "steps": steps}],
                            message="weights became non-finite; this seed stopped" if diverged
                            else "", agent_state=learner.dump(index),
                            agent_suffix=learner.artifact_suffix)

    def _run_stepwise(self, arm: Arm, jobs: list[Job], progress) -> Iterator[RepeatResult]:
        started = time.perf_counter()
        n = len(jobs)
        learner = build_learner(arm.agent, arm.modulation, env_declaration(arm.env), n,
                                self.batch_rng(jobs))
        envs = [gym.make(str(arm.env.gym_id)) for _ in jobs]
        observations = np.stack([env.reset(seed=job_int_seed(job))[0]
                                 for env, job in zip(envs, jobs)]).astype(np.float64)
        before = Signals(observation=observations.copy())
        rewards = np.zeros(n)
        feedback = Feedback(before, Signals(observation=observations), reward=rewards)
        steps = np.zeros(n, dtype=np.int64)
        returns: list[list[float]] = [[] for _ in jobs]
        rows: list[list[dict]] = [[] for _ in jobs]
        running = np.ones(n, dtype=bool)
        bar = progress(total=n * int(self.cfg.max_episodes), desc=f"{arm.name} episodes",
                       unit="episode")
        while running.any():
            np.copyto(before.observation, observations)
            actions = learner.act(before.observation, running)
            done = np.zeros(n, dtype=bool)
            rewards[:] = 0.0
            for car in np.flatnonzero(running):
                obs, reward, terminated, truncated, _ = envs[car].step(int(actions[car]))
                observations[car] = obs
                rewards[car] = reward
                done[car] = terminated or truncated
            steps += running
            feedback.done = done
            learner.observe(feedback, running)
            if not done.any():
                continue
            learner.end_episode(done)
            diagnostics = learner.diagnostics()
            for car in np.flatnonzero(done):
                returns[car].append(float(steps[car]))  # reward 1 per step alive
                rows[car].append({"return": float(steps[car]), "steps": int(steps[car]),
                                  "mean_modulation": _value(diagnostics, "mean_modulation", car),
                                  "weight_norm_output": _value(diagnostics, "weight_norm_output",
                                                               car)})
                steps[car] = 0
                observations[car] = envs[car].reset()[0]
            learner.reset_diagnostics(done)
            bar.update(int(done.sum()))
            for car in np.flatnonzero(done):
                solved = solved_after(returns[car], int(self.cfg.window),
                                      float(self.cfg.threshold), str(self.cfg.criterion))
                diverged = bool(learner.diverged[car])
                if solved or diverged or len(returns[car]) >= int(self.cfg.max_episodes):
                    running[car] = False
                    bar.update(int(self.cfg.max_episodes) - len(returns[car]))
                    yield self._result(jobs[car], returns[car], rows[car],
                                       len(returns[car]) if solved else None,
                                       time.perf_counter() - started, learner, int(car), diverged)
        bar.close()

    def _run_trainer(self, arm: Arm, learner, index: int, job: Job, progress) -> RepeatResult:
        started = time.perf_counter()
        returns: list[float] = []
        rows: list[dict] = []
        solved_at: list[int] = []

        def on_episode(episode: int, episode_return: float, length: int) -> bool:
            returns.append(float(episode_return))
            rows.append({"return": float(episode_return), "steps": int(length),
                         "mean_modulation": None, "weight_norm_output": None})
            if not solved_at and solved_after(returns, int(self.cfg.window),
                                              float(self.cfg.threshold), str(self.cfg.criterion)):
                solved_at.append(len(returns))
            return bool(solved_at) or len(returns) >= int(self.cfg.max_episodes)

        learner.train(index, env_declaration(arm.env).make_env, job_int_seed(job), self.budget(arm),
                      on_episode, progress)
        # SB3 may finish a few episodes of other envs in the same step: keep what counted
        cut = solved_at[0] if solved_at else min(len(returns), int(self.cfg.max_episodes))
        return self._result(job, returns[:cut], rows[:cut], solved_at[0] if solved_at else None,
                            time.perf_counter() - started, learner, index)


def _value(diagnostics: dict, key: str, car: int) -> float | None:
    value = diagnostics.get(key)
    return None if value is None else float(value[car])
