"""``angle_sweep``: train on the double pendulum from one start pair per arm (BSc Tables 5-6).

Each arm is one start pair (theta0, phi0) of the env. An agent with its own training loop
(``learns: trainer``, e.g. ``ppo``) trains until ``max_episodes`` episodes or ``max_steps``
env steps (``arm_max_steps`` gives named arms their own step budget), or, with
``stop_at_train_accuracy``, once that share of the last ``accuracy_window`` training
episodes balanced. At every checkpoint (100, 500, 1,000,
5,000, 10,000 episodes) and at the end of training a row goes to ``checkpoints.csv``:
cumulative training reward, mean training episode length so far, training accuracy (% of
the last 100 training episodes that stayed balanced for the whole horizon) and evaluation
accuracy (% of ``eval_episodes`` deterministic episodes of the current policy, from the
same start states at every checkpoint). The wall time at each checkpoint goes to
``timings.csv`` (stage ``ep<N>``), never to the metric CSVs.

Agents that learn online (``learns: online``: the Hebbian car structure with the eq.
5-3-style preprocessing of the pendulum state, the sign network on the 6-dim state) run
batched through the learner interface: B seeds, each its own cart with its own start-noise
stream, stepped in lockstep (act, step, observe with the env's reward 1 per step, ``reset``
at the end of an episode: termination or the ``horizon``); a seed stops at the same budgets
(episodes, steps, train accuracy; a started episode cut by the step budget is not counted)
and is evaluated at the same checkpoints with its policy at that moment (learning off, no
output noise: :meth:`~hebbrun.agents.base.Learner.policy`).

A controller that does not learn (``learns: never``, e.g. ``lqr``) is evaluated only: its
``eval_episodes`` episodes are the rows of ``episodes.csv`` and one checkpoint row with
``episodes = 0``, ``steps = 0`` and an empty training accuracy. For the learners,
``episodes.csv`` holds the training episodes.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from hebbrun.core.config import ConfigError, bounded
from hebbrun.core.declarations import Feedback, Signals, env_declaration
from hebbrun.engine.assembly import build_learner, check_pairing
from hebbrun.engine.results import RepeatResult
from hebbrun.envs.double_pendulum import double_pendulum_kwargs
from hebbrun.protocols.base import (
    Arm,
    Job,
    ProgressFactory,
    Protocol,
    ReportContract,
    columns,
    register_protocol,
)
from hebbrun.protocols.evaluation import evaluate_batched

#: learning modes (LearnerDeclaration.learns) this protocol drives: trained in their own loop,
#: online step by step, or evaluated only
LEARNING_MODES = ("trainer", "online", "never")


@dataclass
class AngleSweepConfig:
    """Schema of ``conf/protocol/angle_sweep.yaml``."""

    name: str = "angle_sweep"
    #: training episodes (thesis Table 6)
    checkpoints: list[int] = bounded(default_factory=lambda: [100, 500, 1000, 5000, 10000],
                                     min=1)
    #: thesis: 10^4 episodes per start pair
    max_episodes: int = bounded(10000, min=1)
    #: training env-step budget per repeat (ends training first)
    max_steps: int = bounded(600_000, min=1)
    #: arm name -> its own training step budget (else max_steps)
    arm_max_steps: dict[str, int] = field(default_factory=dict)
    #: deterministic evaluation episodes per checkpoint
    eval_episodes: int = bounded(100, min=1)
    #: train accuracy over the last N training episodes
    accuracy_window: int = bounded(100, min=1)
    #: e.g. 100: stop once the whole window balanced (saves time)
    stop_at_train_accuracy: float | None = None


def _child_seed(seed: np.random.SeedSequence, index: int) -> np.random.SeedSequence:
    """Independent sub-stream ``index`` of a job's seed (does not mutate the job's seed)."""
    return np.random.SeedSequence(seed.entropy, spawn_key=(*seed.spawn_key, index))


@register_protocol
class AngleSweepProtocol(Protocol):
    name = "angle_sweep"
    config_class = AngleSweepConfig
    contract = ReportContract(
        episodes=columns("start_theta", "start_phi", "return", "length", "balanced",
                         length=int, balanced=bool),
        runs=columns("start_theta", "start_phi", "episodes", "steps", "final_eval_accuracy",
                     episodes=int, steps=int),
        tables={"checkpoints": columns("start_theta", "start_phi", "episodes", "steps",
                                       "cumulative_reward", "mean_episode_length",
                                       "train_accuracy", "eval_accuracy", episodes=int,
                                       steps=int)},
        headline=("final_eval_accuracy", "steps"),
        objective="final_eval_accuracy:mean")
    report = "hebbrun.protocols.reports.angle_sweep:ANGLE_SWEEP"

    # ------------------------------------------------------------------ checks
    def check_arms(self, arms: list[Arm]) -> None:
        unknown = sorted(set(self.cfg.arm_max_steps) - {arm.name for arm in arms})
        if unknown:
            raise ConfigError(f"protocol.arm_max_steps: no arm named {', '.join(unknown)} "
                              f"(arms: {', '.join(arm.name for arm in arms)})")

    def check_arm(self, arm: Arm) -> None:
        if arm.env.name != "double_pendulum":
            raise ConfigError(f"arms.{arm.name}.env.name: angle_sweep needs the double_pendulum "
                              f"env, got '{arm.env.name}'")
        self._spec(arm)
        if any(int(v) < 1 for v in self.cfg.arm_max_steps.values()):  # not in the schema
            raise ConfigError("protocol.arm_max_steps: every budget must be >= 1")

    def _spec(self, arm: Arm):
        env = env_declaration(arm.env, f"arms.{arm.name}.env")
        return check_pairing(arm.agent, arm.modulation, env,
                             learns=LEARNING_MODES, protocol=self.name,
                             where=f"arms.{arm.name}.")

    def _learner(self, arm: Arm, jobs: list[Job]):
        return build_learner(arm.agent, arm.modulation, env_declaration(arm.env), len(jobs),
                             self.batch_rng(jobs))

    def max_steps_of(self, arm: Arm) -> int:
        """Training step budget of ``arm``: ``arm_max_steps[arm.name]`` or ``max_steps``."""
        return int(self.cfg.arm_max_steps.get(arm.name, self.cfg.max_steps))

    def budget(self, arm: Arm) -> int:
        horizon = int(arm.env.horizon)
        evals = int(self.cfg.eval_episodes) * horizon
        if self._spec(arm).learns == "never":
            return evals
        n_checks = len([c for c in self.cfg.checkpoints if c <= int(self.cfg.max_episodes)]) + 1
        return self.max_steps_of(arm) + n_checks * evals

    # --------------------------------------------------------------------- run
    def run(self, arm: Arm, jobs: list[Job], progress: ProgressFactory) -> Iterator[RepeatResult]:
        learns = self._spec(arm).learns
        if learns == "online":
            yield from self._run_online(arm, jobs, progress)
            return
        learner = self._learner(arm, jobs)
        fixed = learns == "never"
        for index, job in enumerate(jobs):
            if fixed:
                yield self._run_fixed(arm, learner, index, job, progress)
            else:
                yield self._run_trainer(arm, learner, index, job, progress)

    def _evaluate(self, arm: Arm, job: Job, act) -> dict[str, np.ndarray]:
        from hebbrun.envs.double_pendulum import DoublePendulumBatch

        batch = DoublePendulumBatch(int(self.cfg.eval_episodes), _child_seed(job.seed, 1),
                                    **double_pendulum_kwargs(arm.env))
        return evaluate_batched(act, batch)

    def _start(self, arm: Arm) -> dict[str, float]:
        return {"start_theta": float(arm.env.theta0), "start_phi": float(arm.env.phi0)}

    def _run_fixed(self, arm: Arm, learner, index: int, job: Job,
                   progress: ProgressFactory) -> RepeatResult:
        started = time.perf_counter()
        bar = progress(total=int(self.cfg.eval_episodes), desc=f"{arm.name} r{job.repeat} eval",
                       unit="episode")
        result = self._evaluate(arm, job, learner.policy(index))
        bar.update(int(self.cfg.eval_episodes))
        bar.close()
        start = self._start(arm)
        episodes = [{**start, "return": float(r), "length": int(n), "balanced": int(b)}
                    for r, n, b in zip(result["return"], result["length"], result["balanced"],
                                       strict=True)]
        accuracy = 100.0 * float(result["balanced"].mean())
        checkpoint = {**start, "episodes": 0, "steps": 0,
                      "cumulative_reward": float(result["return"].sum()),
                      "mean_episode_length": float(result["length"].mean()),
                      "train_accuracy": None, "eval_accuracy": accuracy}
        wall = time.perf_counter() - started
        steps = int(result["length"].sum())
        return RepeatResult(
            repeat=job.repeat, episodes=episodes,
            run={"status": "complete", **start, "episodes": 0, "steps": 0,
                 "final_eval_accuracy": accuracy},
            timing=[{"stage": "eval", "wall_time_s": wall, "steps": steps},
                    {"stage": "total", "wall_time_s": wall, "steps": steps}],
            tables={"checkpoints": [checkpoint]},
            message=f"{arm.name} r{job.repeat}: {arm.agent.name} eval accuracy {accuracy:.1f} %",
            agent_state=learner.dump(index), agent_suffix=learner.artifact_suffix)

    def _run_online(self, arm: Arm, jobs: list[Job],
                    progress: ProgressFactory) -> Iterator[RepeatResult]:
        from hebbrun.envs.double_pendulum import DoublePendulumBatch

        cfg = self.cfg
        started = time.perf_counter()
        n = len(jobs)
        learner = self._learner(arm, jobs)
        horizon = int(arm.env.horizon)
        window = int(cfg.accuracy_window)
        max_episodes = int(cfg.max_episodes)
        max_steps = self.max_steps_of(arm)
        checkpoints = sorted({int(c) for c in cfg.checkpoints if 0 < int(c) <= max_episodes})
        stop_accuracy = cfg.stop_at_train_accuracy
        start = self._start(arm)
        carts = DoublePendulumBatch(n, 0, **double_pendulum_kwargs(arm.env))
        # one start-noise stream per seed (the batch's own generator serves finished carts)
        streams = [np.random.default_rng(_child_seed(job.seed, 0)) for job in jobs]

        def restart(mask: np.ndarray) -> None:
            carts.reset_where(mask, np.stack([streams[b].uniform(-1.0, 1.0, 6)
                                              for b in np.flatnonzero(mask)]))

        restart(np.ones(n, dtype=bool))
        episodes: list[list[dict[str, Any]]] = [[] for _ in jobs]
        rows: list[list[dict[str, Any]]] = [[] for _ in jobs]
        timing: list[list[dict[str, Any]]] = [[] for _ in jobs]
        cumulative = np.zeros(n)
        steps = np.zeros(n, dtype=np.int64)
        length = np.zeros(n, dtype=np.int64)
        running = np.ones(n, dtype=bool)
        before = Signals(observation=np.zeros((n, 6)))
        rewards = np.zeros(n)
        feedback = Feedback(before, Signals(observation=np.zeros((n, 6))), reward=rewards)

        def checkpoint(b: int) -> None:
            result = self._evaluate(arm, jobs[b], learner.policy(b, deterministic=True))
            done = [row["balanced"] for row in episodes[b]]
            count = len(done)
            rows[b].append({**start, "episodes": count, "steps": int(steps[b]),
                            "cumulative_reward": float(cumulative[b]),
                            "mean_episode_length":
                                float(np.mean([row["length"] for row in episodes[b]]))
                                if count else None,
                            "train_accuracy":
                                100.0 * float(np.mean(done[-window:])) if count else None,
                            "eval_accuracy": 100.0 * float(result["balanced"].mean())})
            timing[b].append({"stage": f"ep{count}", "steps": int(steps[b]),
                              "wall_time_s": time.perf_counter() - started})

        def finished(b: int) -> bool:
            count = len(episodes[b])
            if count >= max_episodes or steps[b] >= max_steps:
                return True
            if stop_accuracy is None or count < window:
                return False
            recent = [row["balanced"] for row in episodes[b][-window:]]
            return 100.0 * float(np.mean(recent)) >= float(stop_accuracy)

        bar = progress(total=n * max_steps, desc=f"{arm.name} steps", unit="step")
        tick = 0
        while running.any():
            np.copyto(before.observation, carts.state)
            actions = learner.act(before.observation, running)
            _, step_rewards, terminated, truncated = carts.step(actions)
            feedback.after.observation = carts.state.copy()
            np.copyto(rewards, np.where(running, step_rewards, 0.0))
            ended = terminated | truncated
            done = ended & running
            feedback.done = done
            learner.observe(feedback, running)
            steps += running
            length += running
            cumulative += rewards
            tick += 1
            if tick % 256 == 0:
                bar.update(int(256 * running.sum()))
            if ended.any():
                if done.any():
                    learner.end_episode(done)
                    learner.reset_diagnostics(done)
                    for b in np.flatnonzero(done):
                        episodes[b].append({**start, "return": float(length[b]),
                                            "length": int(length[b]),
                                            "balanced": int(length[b] >= horizon)})
                        length[b] = 0
                        if len(episodes[b]) in checkpoints:
                            checkpoint(int(b))
                    restart(done)
                carts.reset_where(ended & ~running)
            stop = [int(b) for b in np.flatnonzero(running) if finished(int(b))]
            for b in stop:
                running[b] = False
                if not rows[b] or rows[b][-1]["episodes"] != len(episodes[b]):
                    checkpoint(b)
                total = time.perf_counter() - started
                timing[b].append({"stage": "total", "wall_time_s": total,
                                  "steps": int(steps[b])})
                final = rows[b][-1]["eval_accuracy"]
                yield RepeatResult(
                    repeat=jobs[b].repeat, episodes=episodes[b],
                    run={"status": "complete", **start, "episodes": len(episodes[b]),
                         "steps": int(steps[b]), "final_eval_accuracy": final},
                    timing=timing[b], tables={"checkpoints": rows[b]},
                    message=(f"{arm.name} r{jobs[b].repeat}: {len(episodes[b])} episodes, "
                             f"{int(steps[b])} steps, eval accuracy {final:.1f} % in "
                             f"{total:.0f} s"),
                    agent_state=learner.dump(b), agent_suffix=learner.artifact_suffix)
        bar.close()

    def _run_trainer(self, arm: Arm, learner, index: int, job: Job,
                     progress: ProgressFactory) -> RepeatResult:
        cfg = self.cfg
        started = time.perf_counter()
        horizon = int(arm.env.horizon)
        window = int(cfg.accuracy_window)
        max_episodes = int(cfg.max_episodes)
        checkpoints = sorted({int(c) for c in cfg.checkpoints if 0 < int(c) <= max_episodes})
        stop_accuracy = cfg.stop_at_train_accuracy
        start = self._start(arm)
        train_seed = int(_child_seed(job.seed, 0).generate_state(1)[0])
        max_steps = self.max_steps_of(arm)

        lengths: list[int] = []
        returns: list[float] = []
        balanced: list[bool] = []
        cumulative = [0.0]
        rows: list[dict[str, Any]] = []
        timing: list[dict[str, Any]] = []

        def checkpoint() -> float:
            result = self._evaluate(arm, job, learner.policy(index, deterministic=True))
            steps = learner.trained_steps(index)
            n = len(lengths)
            eval_accuracy = 100.0 * float(result["balanced"].mean())
            rows.append({**start, "episodes": n, "steps": steps,
                         "cumulative_reward": cumulative[0],
                         "mean_episode_length": float(np.mean(lengths)) if n else None,
                         "train_accuracy":
                             100.0 * float(np.mean(balanced[-window:])) if n else None,
                         "eval_accuracy": eval_accuracy})
            timing.append({"stage": f"ep{n}", "wall_time_s": time.perf_counter() - started,
                           "steps": steps})
            return eval_accuracy

        def on_episode(index: int, episode_return: float, length: int) -> bool:
            lengths.append(length)
            returns.append(episode_return)
            balanced.append(length >= horizon and episode_return >= horizon)
            cumulative[0] += episode_return
            n = len(lengths)
            if n in checkpoints:
                checkpoint()
            if n >= max_episodes:
                return True
            if stop_accuracy is not None and n >= window:
                return 100.0 * float(np.mean(balanced[-window:])) >= float(stop_accuracy)
            return False

        learner.train(index, env_declaration(arm.env).make_env, train_seed, max_steps, on_episode,
                      progress, desc=f"{arm.name} r{job.repeat}", schedule_steps=max_steps)
        steps = learner.trained_steps(index)
        if not rows or rows[-1]["episodes"] != len(lengths):
            checkpoint()
        total = time.perf_counter() - started
        timing.append({"stage": "total", "wall_time_s": total, "steps": steps})
        episodes = [{**start, "return": r, "length": int(n), "balanced": int(b)}
                    for r, n, b in zip(returns, lengths, balanced, strict=True)]
        final = rows[-1]["eval_accuracy"]
        return RepeatResult(
            repeat=job.repeat, episodes=episodes,
            run={"status": "complete", **start, "episodes": len(lengths), "steps": steps,
                 "final_eval_accuracy": final},
            timing=timing, tables={"checkpoints": rows},
            message=(f"{arm.name} r{job.repeat}: {len(lengths)} episodes, {steps} steps, "
                     f"eval accuracy {final:.1f} % in {total:.0f} s"),
            agent_state=learner.dump(index), agent_suffix=learner.artifact_suffix)
