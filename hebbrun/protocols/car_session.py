"""The shared loop of the car protocols: B cars with their learners, and per-car episodes.

A :class:`CarSession` owns one batched tick simulation (the env declaration's ``make_sim``:
:class:`~hebbrun.envs.car_track.CarTrackSim`, read only through the
:class:`~hebbrun.core.declarations.TickSim` interface) and one batched learner (any agent whose
declaration fits the env: :func:`check_car_arm`) for the repeats of an arm; a :class:`CarDriver`
feeds the learner through the learner interface (act, sim step, observe with the signals before and
after the move). Protocols only decide, per tick and per car, whether learning is on and when an
episode ends; the session accumulates the episode's metrics (ticks, laps, crashes, blocked ticks,
mean particular reward eq. 5-1 with the weights of the arm's modulation config, learner diagnostics)
and turns them into CSV rows.

The protocol's reward (:class:`CarRewardConfig`, part of every car protocol's config) is
what the driver passes in ``Feedback.reward`` to a learner that reads one
(``LearnerDeclaration.uses_reward``: PPO learning online); the Hebbian agents learn from
their modulation and never see it, so it is computed only for learners that read it. Per
move from tick k to k+1:

- ``distance_speed`` (crash_count, convergence): eq. 5-1, r = w_d (1 - y_{k+1}[5]) + w_s |s_{k+1}|
  of the state after the move, with the weights of the arm's modulation config (the
  global_reward defaults 1.3 and 0.3 for an arm without them): the protocols' own measure
  (``mean_reward``, the convergence optimum) of the state the action led to;
- ``lap_progress`` (laps, train_eval): ``lap_reward`` times the lap progress of the move
  (laps_{k+1} - laps_k; ``laps`` is the env's |accumulated angle| / 360);

minus ``crash_penalty`` on a tick with a crash and ``blocked_penalty`` on every tick the car is
blocked (both 0 by default for eq. 5-1: the equation alone).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from hebbrun.agents.base import Learner, learner_class
from hebbrun.core.declarations import TICK_SIM, Feedback, Signals, TickSim, env_declaration
from hebbrun.engine.assembly import build_learner, check_pairing
from hebbrun.engine.results import RepeatResult
from hebbrun.modulation.rewards import distance_speed_reward, eq_5_1_weights
from hebbrun.protocols.base import Arm, Job
from hebbrun.protocols.frozen_eval import (
    FROZEN_EVAL_TABLE,
    FROZEN_SUCCESS,
    FrozenEvaluator,
    frozen_eval_on,
    ticks_to_frozen_success,
)

#: what the car protocols need an env to declare: a batched tick simulation whose episodes
#: they end, the per-tick signals they pass to learners and the walls (static data)
CAR_CAPABILITIES = (TICK_SIM,)
CAR_SIGNALS = ("speed", "heading", "feeler_wall")
CAR_STATICS = ("walls",)
#: learning modes (LearnerDeclaration.learns) the car protocols can drive: tick by tick
CAR_LEARNING = ("online", "never")

CAR_EPISODE_COLUMNS = ("ticks", "laps", "crashes", "blocked_ticks", "mean_reward", "mean_speed")
DIAGNOSTIC_COLUMNS = ("mean_modulation", "sd_modulation", "weight_norm_output",
                      "weight_norm_encoder", "reconstruction_error", "buffer_fill")


def check_car_arm(arm: Arm, protocol: str) -> None:
    """Raise ConfigError unless the arm's env declares what the car protocols read (a tick
    simulation, the car's signals and walls) and its agent and modulation can drive it."""
    where = f"arms.{arm.name}.env"
    env = env_declaration(arm.env, where)
    env.require(CAR_CAPABILITIES, protocol, where, signals=CAR_SIGNALS, statics=CAR_STATICS)
    check_pairing(arm.agent, arm.modulation, env, learns=CAR_LEARNING, protocol=protocol,
                  where=f"arms.{arm.name}.")


@dataclass
class CarRewardConfig:
    """The reward fields of every car protocol's schema (see the module docstring)."""

    name: str = ""
    #: reward passed to learners that read one (ppo; the Hebbian agents ignore it):
    #: distance_speed = eq. 5-1 of the state after the move, lap_progress = lap_reward x the
    #: lap progress of the move
    reward: Literal["distance_speed", "lap_progress"] = "distance_speed"
    #: reward per lap of progress (reward: lap_progress)
    lap_reward: float = 1000.0
    #: subtracted from the reward on a tick with a crash
    crash_penalty: float = 0.0
    #: subtracted from the reward on every tick the car is blocked (pressed against a wall,
    #: not moving; only its first such tick is a crash)
    blocked_penalty: float = 0.0


class CarReward:
    """The protocol's reward of each car's move (:class:`CarRewardConfig`), (B,) per tick."""

    def __init__(self, cfg: Any, modulation_cfg: Any, batch_size: int) -> None:
        self.progress = str(cfg.reward) == "lap_progress"
        self.weights = eq_5_1_weights(modulation_cfg)
        self.lap_reward = float(cfg.lap_reward)
        self.crash_penalty = float(cfg.crash_penalty)
        self.blocked_penalty = float(cfg.blocked_penalty)
        self.laps_before = np.zeros(int(batch_size))

    def capture(self, sim: TickSim) -> None:
        """Remember the laps before the move (for ``lap_progress``)."""
        np.copyto(self.laps_before, sim.laps)

    def __call__(self, after: Signals, sim: TickSim) -> np.ndarray:
        if self.progress:
            reward = self.lap_reward * (sim.laps - self.laps_before)
        else:
            reward = distance_speed_reward(after.observation, after.speed, *self.weights)
        if self.crash_penalty:
            reward = reward - self.crash_penalty * sim.crashed
        if self.blocked_penalty:
            reward = reward - self.blocked_penalty * sim.blocked
        return reward


class CarDriver:
    """One tick of B cars driven by a learner: :meth:`capture` the signals at tick k, then
    :meth:`advance` (act, sim step, observe with the signals at k and k+1).

    The signals before the move (``observation`` and ``speed``, what the rewards read) are
    copies, since the sim updates its arrays in place; those after it (``observation``,
    ``speed``, ``heading``, ``feeler_wall``) are the sim's own arrays. ``feedback.reward``
    is the protocol's reward of the move (a :class:`CarReward`) when one is given, else None
    (the Hebbian agents' particular rewards belong to their modulation); ``feedback.done`` is
    None: the car protocols decide episode ends (``Learner.end_episode``).
    """

    def __init__(self, sim: TickSim, learner: Learner, reward: CarReward | None = None) -> None:
        self.sim = sim
        self.learner = learner
        self.reward = reward
        self.before = Signals(observation=np.array(sim.activations, dtype=np.float64),
                              speed=np.array(sim.speed, dtype=np.float64))
        self.after = Signals()
        self.feedback = Feedback(self.before, self.after)

    def capture(self) -> Signals:
        """Copy the sim's observation and speed at tick k into ``before``."""
        np.copyto(self.before.observation, self.sim.activations)
        np.copyto(self.before.speed, self.sim.speed)
        if self.reward is not None:
            self.reward.capture(self.sim)
        return self.before

    def advance(self, learning: np.ndarray) -> None:
        """act on ``before``, step the sim, observe ``after`` (call :meth:`capture` first)."""
        sim, after = self.sim, self.after
        sim.step(self.learner.act(self.before.observation, learning))
        after.observation = sim.activations
        after.speed = sim.speed
        after.heading = sim.heading
        after.feeler_wall = sim.feeler_wall
        if self.reward is not None:
            self.feedback.reward = self.reward(after, sim)
        self.learner.observe(self.feedback, learning)

    def tick(self, learning: np.ndarray) -> None:
        """:meth:`capture` then :meth:`advance`."""
        self.capture()
        self.advance(learning)


@dataclass
class Trajectory:
    """Recorded poses of some cars (for replays): lists of per-tick arrays."""

    position: list
    heading: list
    crashed: list


class CarSession:
    """Batched cars + learners for the jobs of one arm, with per-car episode statistics.

    ``run_ticks`` (B,) counts the ticks each seed's run has driven (not after it finished).
    With frozen evaluation on in the protocol's config (``protocol.eval_every`` > 0,
    :mod:`hebbrun.protocols.frozen_eval`), ``frozen`` drives the seeds' frozen policies at
    the checkpoints of their run ticks (before the first tick, then after every tick that
    reaches one); it is None otherwise.
    """

    def __init__(self, arm: Arm, jobs: list[Job], rng, reward_cfg: Any = None) -> None:
        self.arm = arm
        self.batch_size = len(jobs)
        declared = env_declaration(arm.env)
        self.sim: TickSim = declared.make_sim(self.batch_size, rng.keys)
        env = declared.with_data(walls=self.sim.walls)
        self.learner = build_learner(arm.agent, arm.modulation, env, self.batch_size, rng)
        reads_reward = learner_class(arm.agent).declaration(arm.agent, env).uses_reward
        reward = (CarReward(reward_cfg or CarRewardConfig(), arm.modulation, self.batch_size)
                  if reads_reward else None)
        self.driver = CarDriver(self.sim, self.learner, reward)
        self.reward_weights = eq_5_1_weights(arm.modulation)
        self.finished = np.zeros(self.batch_size, dtype=bool)  # runs that are over
        self.diverged_rows: dict[int, dict] = {}  # episode row frozen when a seed diverged
        self.reward_sum = np.zeros(self.batch_size)
        self.speed_sum = np.zeros(self.batch_size)
        self.blocked_ticks = np.zeros(self.batch_size, dtype=np.int64)
        self.recording: Trajectory | None = None
        self.run_ticks = np.zeros(self.batch_size, dtype=np.int64)
        self.frozen = (FrozenEvaluator(declared.make_sim, self.learner, rng.keys,
                                       reward_cfg.eval_every, reward_cfg.eval_ticks)
                       if frozen_eval_on(reward_cfg) else None)
        self._started = False

    # --- episode statistics ------------------------------------------------------------

    def _reset_stats(self, mask: np.ndarray) -> None:
        self.reward_sum[mask] = 0.0
        self.speed_sum[mask] = 0.0
        self.blocked_ticks[mask] = 0

    def tick(self, learning: np.ndarray) -> None:
        """One tick of every car (learning where ``learning`` is true) and its statistics;
        then the frozen drives of the seeds whose run tick is a checkpoint."""
        running = ~self.finished
        if self.frozen is not None and not self._started:
            self.frozen.checkpoint(self.run_ticks, running)  # the initial policies (tick 0)
        self._started = True
        # r_k of the state observed at tick k (eq. 5-1), before the learner moves the car
        before = self.driver.capture()
        self.reward_sum += distance_speed_reward(before.observation, before.speed,
                                                 *self.reward_weights)
        self.driver.advance(learning & ~self.finished)
        newly_diverged = np.flatnonzero(self.diverged & ~self.finished)
        if len(newly_diverged):
            for car, row in zip(newly_diverged, self.episode_rows(newly_diverged)):
                self.diverged_rows[int(car)] = row
            self.finished[newly_diverged] = True
        self.speed_sum += np.hypot(self.sim.speed[:, 0], self.sim.speed[:, 1])
        self.blocked_ticks += self.sim.blocked
        if self.recording is not None:
            cars = self.recorded_cars
            self.recording.position.append(self.sim.position[cars].copy())
            self.recording.heading.append(self.sim.heading[cars].copy())
            self.recording.crashed.append(self.sim.crashed[cars].copy())
        self.run_ticks += running
        if self.frozen is not None:
            self.frozen.checkpoint(self.run_ticks, running & ~self.finished)

    def episode_rows(self, cars: np.ndarray) -> list[dict]:
        """Metric rows of the current episode of each car in ``cars`` (indices)."""
        diagnostics = self.learner.diagnostics()
        rows = []
        for car in cars:
            if int(car) in self.diverged_rows:
                rows.append(self.diverged_rows[int(car)])
                continue
            ticks = int(self.sim.tick[car])
            row = {"ticks": ticks, "laps": float(self.sim.laps[car]),
                   "crashes": int(self.sim.crashes[car]),
                   "blocked_ticks": int(self.blocked_ticks[car]),
                   "mean_reward": float(self.reward_sum[car] / ticks) if ticks else None,
                   "mean_speed": float(self.speed_sum[car] / ticks) if ticks else None}
            for column in DIAGNOSTIC_COLUMNS:
                value = diagnostics.get(column)
                row[column] = None if value is None else float(value[car])
            rows.append(row)
        return rows

    def end_episodes(self, mask: np.ndarray) -> None:
        """Reset the masked cars to the start pose and clear their episode state."""
        if not mask.any():
            return
        self.sim.reset(mask=mask)
        self.learner.end_episode(mask)
        self.learner.reset_diagnostics(mask)
        self._reset_stats(mask)
        if self.recording is not None:  # a recording keeps the latest episode of each car
            restarted = mask[self.recorded_cars]
            self.recording_start[restarted] = len(self.recording.position)

    # --- recording and divergence ------------------------------------------------------

    def start_recording(self, cars: np.ndarray) -> None:
        """Record the poses of ``cars`` (indices) from now on, for trajectory plots/replays."""
        self.recorded_cars = np.asarray(cars, dtype=np.int64)
        self.recording = Trajectory([], [], []) if len(self.recorded_cars) else None
        self.recording_start = np.zeros(len(self.recorded_cars), dtype=np.int64)

    def recorded(self, car: int) -> dict[str, np.ndarray]:
        """The recorded poses of one car's current episode (empty when not recorded)."""
        rec = self.recording
        if rec is None or not rec.position or car not in self.recorded_cars:
            return {}
        column = int(np.flatnonzero(self.recorded_cars == car)[0])
        start = int(self.recording_start[column])
        return {"position": np.stack(rec.position[start:])[:, column],
                "heading": np.stack(rec.heading[start:])[:, column],
                "crashed": np.stack(rec.crashed[start:])[:, column]}

    @property
    def diverged(self) -> np.ndarray:
        """Cars whose learner weights became non-finite (their run stops)."""
        return np.asarray(self.learner.diverged, dtype=bool)


def diverged_message(session: CarSession, car: int) -> str:
    """Log line for a seed whose weights became non-finite."""
    return (f"weights became non-finite at tick {int(session.sim.tick[car])} of the episode; "
            "this seed stopped (status 'diverged')")


#: what a recording holds per tick: three small arrays (position, heading, crashed) of the
#: batch's recorded cars, each a numpy object with its list slot (measured: about 125 bytes)
TRAJECTORY_TICK_BYTES = 3 * 125
#: ... plus per recorded car and tick: position (2 x 8), heading (8), crashed (1)
TRAJECTORY_CAR_BYTES = 25


def recording_bytes(ticks: int, record_repeats: int, batch_size: int) -> int:
    """Planned bytes of the trajectories a batch records over ``ticks`` ticks: at most
    ``min(record_repeats, batch_size)`` of its cars are recorded (the first repeats)."""
    cars = min(int(record_repeats), int(batch_size))
    return int(ticks) * (TRAJECTORY_TICK_BYTES + TRAJECTORY_CAR_BYTES * cars) if cars > 0 else 0


def recorded_cars(jobs: list[Job], record_repeats: int) -> np.ndarray:
    """Batch indices of the jobs whose trajectories are kept (repeat < record_repeats)."""
    return np.array([i for i, job in enumerate(jobs) if job.repeat < record_repeats], dtype=int)


def finish_car_run(session: CarSession, car: int, job: Job, rows: list[dict], run: dict,
                   wall_time_s: float) -> RepeatResult:
    """RepeatResult of one car with the status (complete / diverged), timing and the
    learner's final state (saved in ``artifacts/``) filled in; with frozen evaluation, its
    frozen_eval rows, ``ticks_to_frozen_success`` and the drives' wall time (timings stage
    ``frozen_eval``; the ``total`` stage is then the run's wall time without them)."""
    diverged = bool(session.diverged[car])
    run = {"status": "diverged" if diverged else "complete", **run}
    steps = int(sum(row["ticks"] for row in rows))
    tables, frozen_timing = {}, []
    frozen = getattr(session, "frozen", None)
    if frozen is not None:  # frozen evaluation on: its rows, first crash-free drive, time
        tables[FROZEN_EVAL_TABLE] = frozen.rows[car]
        run[FROZEN_SUCCESS] = ticks_to_frozen_success(frozen.rows[car])
        frozen_timing = [frozen.timing(car)]
        # "total" stays the learning run's wall time, comparable with evaluation off
        wall_time_s -= frozen_timing[0]["wall_time_s"]
    timing = [{"stage": "total", "wall_time_s": wall_time_s, "steps": steps}, *frozen_timing]
    return RepeatResult(repeat=job.repeat, episodes=rows, run=run, timing=timing,
                        tables=tables,
                        message=diverged_message(session, car) if diverged else "",
                        agent_state=session.learner.dump(car),
                        agent_suffix=session.learner.artifact_suffix)
