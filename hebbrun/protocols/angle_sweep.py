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
from dataclasses import dataclass, field, replace

import numpy as np

from hebbrun.core.config import ConfigError, bounded, typed
from hebbrun.core.declarations import (
    EPISODIC,
    SETTABLE_START,
    STEP_REWARD,
    EnvDeclaration,
    env_declaration,
    widest_return_range,
)
from hebbrun.engine.assembly import build_learner, check_pairing
from hebbrun.engine.results import RepeatResult
from hebbrun.protocols.base import (
    PERCENT,
    Arm,
    Job,
    ProgressFactory,
    Protocol,
    ReportContract,
    columns,
    nonnegative,
    register_protocol,
)
from hebbrun.protocols.drivers import Checkpointer, EpisodeDriver, evaluate_episodes, vector_env

#: learning modes (LearnerDeclaration.learns) this protocol drives: trained in their own loop,
#: online step by step, or evaluated only
LEARNING_MODES = ("trainer", "online", "never")
#: what the env must declare: a settable start state (the arm's start pair), the env's own
#: reward per step, episodes it ends itself
NEEDS = (SETTABLE_START, STEP_REWARD, EPISODIC)
#: the columns of the start pair (the env's two start keys, in its order)
START_COLUMNS = ("start_theta", "start_phi")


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
        objective="final_eval_accuracy:mean",
        # an episode's return: bounded by the run's env in check_arms (horizon x step reward)
        ranges={"final_eval_accuracy": PERCENT, "train_accuracy": PERCENT,
                "eval_accuracy": PERCENT, **nonnegative("mean_episode_length")})
    report = "hebbrun.protocols.reports.angle_sweep:ANGLE_SWEEP"

    @property
    def settings(self) -> AngleSweepConfig:
        """The protocol config as its schema dataclass (typed values, nothing re-cast)."""
        return typed("protocol", self.cfg)

    # ------------------------------------------------------------------ checks
    def check_arms(self, arms: list[Arm]) -> None:
        """Refuse arm_max_steps keys naming no arm; record the range of an episode's return
        in the contract (the env's horizon x its step reward range: [0, 500] on the double
        pendulum; unbounded where a plugin env declares no reward range)."""
        unknown = sorted(set(self.cfg.arm_max_steps) - {arm.name for arm in arms})
        if unknown:
            raise ConfigError(f"protocol.arm_max_steps: no arm named {', '.join(unknown)} "
                              f"(arms: {', '.join(arm.name for arm in arms)})")
        bounds = widest_return_range(env_declaration(arm.env) for arm in arms)
        self.contract = replace(type(self).contract,
                                ranges={**type(self).contract.ranges, "return": bounds})

    def check_arm(self, arm: Arm) -> None:
        where = f"arms.{arm.name}.env"
        env = env_declaration(arm.env, where)
        env.require(NEEDS, self.name, where)
        if len(env.start_keys) != len(START_COLUMNS) or env.make_vector_env is None:
            raise ConfigError(f"{where}.name: angle_sweep sweeps start pairs on a vector env; "
                              f"env '{env.name}' declares start keys "
                              f"({', '.join(env.start_keys) or 'none'})"
                              f"{'' if env.make_vector_env else ' and no vector env'}")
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
        settings = self.settings
        return int(settings.arm_max_steps.get(arm.name, settings.max_steps))

    def budget(self, arm: Arm) -> int:
        settings = self.settings
        evals = settings.eval_episodes * (env_declaration(arm.env).horizon or 0)
        if self._spec(arm).learns == "never":
            return evals
        n_checks = len([c for c in settings.checkpoints if c <= settings.max_episodes]) + 1
        return self.max_steps_of(arm) + n_checks * evals

    # --------------------------------------------------------------------- run
    def run(self, arm: Arm, jobs: list[Job], progress: ProgressFactory) -> Iterator[RepeatResult]:
        learns = self._spec(arm).learns
        if learns == "online":
            yield from self._run_online(arm, jobs, progress)
            return
        learner = self._learner(arm, jobs)
        if learns == "trainer" and self._spec(arm).trains_batched:
            yield from self._run_trainer_batched(arm, learner, jobs, progress)
            return
        fixed = learns == "never"
        for index, job in enumerate(jobs):
            if fixed:
                yield self._run_fixed(arm, learner, index, job, progress)
            else:
                yield self._run_trainer(arm, learner, index, job, progress)

    def _evaluate(self, env: EnvDeclaration, job: Job, act) -> dict[str, np.ndarray]:
        """``eval_episodes`` episodes of ``act`` from the job's evaluation stream (the same
        start states at every checkpoint)."""
        return evaluate_episodes(act, vector_env(env, self.settings.eval_episodes),
                                 seed=_child_seed(job.seed, 1))

    def _start(self, arm: Arm) -> dict[str, float]:
        env = env_declaration(arm.env)
        return {column: float(arm.env[key])
                for column, key in zip(START_COLUMNS, env.start_keys, strict=True)}

    def _checkpointer(self, arm: Arm, env: EnvDeclaration, job: Job, policy,
                      started: float) -> Checkpointer:
        cfg = self.settings
        return Checkpointer(self._start(arm),
                            lambda: self._evaluate(env, job, policy())["balanced"],
                            cfg.checkpoints, cfg.accuracy_window, env.horizon,
                            cfg.max_episodes, cfg.stop_at_train_accuracy, started)

    def _run_fixed(self, arm: Arm, learner, index: int, job: Job,
                   progress: ProgressFactory) -> RepeatResult:
        started = time.perf_counter()
        n_eval = self.settings.eval_episodes
        bar = progress(total=n_eval, desc=f"{arm.name} r{job.repeat} eval", unit="episode")
        result = self._evaluate(env_declaration(arm.env), job, learner.policy(index))
        bar.update(n_eval)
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
        """B seeds on B copies of the env in lockstep (:class:`EpisodeDriver`), each with
        its own start-noise stream; a seed stops at its budgets and is evaluated at the
        checkpoints with its policy at that moment."""
        started = time.perf_counter()
        n = len(jobs)
        env = env_declaration(arm.env)
        learner = self._learner(arm, jobs)
        max_steps = self.max_steps_of(arm)
        # the exact (float64) state, one start-noise stream per seed
        driver = EpisodeDriver(vector_env(env, n, dtype=np.float64), learner,
                               seed=[_child_seed(job.seed, 0) for job in jobs])
        books = [self._checkpointer(arm, env, job,
                                    lambda b=b: learner.policy(b, deterministic=True), started)
                 for b, job in enumerate(jobs)]
        cumulative = np.zeros(n)
        steps = np.zeros(n, dtype=np.int64)
        running = np.ones(n, dtype=bool)
        bar = progress(total=n * max_steps, desc=f"{arm.name} steps", unit="step")
        tick = 0
        while running.any():
            done = driver.step(running)
            steps += running
            cumulative += driver.rewards
            tick += 1
            if tick % 256 == 0:
                bar.update(int(256 * running.sum()))
            if driver.ended.any():
                if done.any():
                    driver.end_episodes(done)
                    for b in np.flatnonzero(done):
                        if books[b].add(driver.returns[b], int(driver.lengths[b])):
                            books[b].checkpoint(int(steps[b]), float(cumulative[b]))
                driver.restart()
            for b in np.flatnonzero(running):
                if books[b].should_stop() or steps[b] >= max_steps:
                    running[b] = False
                    yield books[b].finish(int(steps[b]), float(cumulative[b]), arm.name,
                                          jobs[b].repeat, learner, int(b))
        bar.close()

    def _run_trainer(self, arm: Arm, learner, index: int, job: Job,
                     progress: ProgressFactory) -> RepeatResult:
        """One seed trained in its own loop (``Learner.train``); ``on_episode`` records the
        training episodes and evaluates at the checkpoints from inside the loop."""
        env = env_declaration(arm.env)
        book = self._checkpointer(arm, env, job,
                                  lambda: learner.policy(index, deterministic=True),
                                  time.perf_counter())
        cumulative = [0.0]  # the returns of the finished training episodes
        max_steps = self.max_steps_of(arm)

        def on_episode(_index: int, episode_return: float, length: int) -> bool:
            cumulative[0] += episode_return
            if book.add(episode_return, length):
                book.checkpoint(learner.trained_steps(index), cumulative[0])
            return book.should_stop()

        train_seed = int(_child_seed(job.seed, 0).generate_state(1)[0])
        learner.train(index, env.make_env, train_seed, max_steps, on_episode, progress,
                      desc=f"{arm.name} r{job.repeat}", schedule_steps=max_steps)
        return book.finish(learner.trained_steps(index), cumulative[0], arm.name, job.repeat,
                           learner, index)

    def _run_trainer_batched(self, arm: Arm, learner, jobs: list[Job],
                             progress: ProgressFactory) -> Iterator[RepeatResult]:
        """Every seed trained at once in the learner's loop (``train_batch``), with the same
        per-seed records, checkpoints and stops as :meth:`_run_trainer`."""
        env = env_declaration(arm.env)
        started = time.perf_counter()
        books = [self._checkpointer(arm, env, job,
                                    lambda b=b: learner.policy(b, deterministic=True), started)
                 for b, job in enumerate(jobs)]
        cumulative = np.zeros(len(jobs))
        max_steps = self.max_steps_of(arm)

        def on_episode(index: int, episode_return: float, length: int) -> bool:
            cumulative[index] += episode_return
            if books[index].add(episode_return, length):
                books[index].checkpoint(learner.trained_steps(index), float(cumulative[index]))
            return books[index].should_stop()

        train_seeds = [int(_child_seed(job.seed, 0).generate_state(1)[0]) for job in jobs]
        learner.train_batch(env.make_vector_env, train_seeds, max_steps, on_episode, progress,
                            desc=f"{arm.name} steps", schedule_steps=max_steps)
        for index, job in enumerate(jobs):
            yield books[index].finish(learner.trained_steps(index), float(cumulative[index]),
                                      arm.name, job.repeat, learner, index)
