"""Driving episodic envs through their vector interface: one episode driver, the batched
evaluation of a policy, and the checkpointer of training runs.

Every env a protocol drives this way is a gymnasium ``VectorEnv`` of B copies, built by its
declaration (``EnvDeclaration.make_vector_env``, autoreset DISABLED: the driver resets the
copies whose episodes ended, with ``reset(options={"reset_mask": mask})``), so a protocol
never needs to know which env it is: the double pendulum's native vector env, cart-pole's
or a plugin's ``SyncVectorEnv`` are driven alike.

- :class:`EpisodeDriver`: B seeds of a learner on B copies, in lockstep: act, step, observe
  (with the env's reward and the episode ends), end the finished episodes, reset them.
- :func:`evaluate_episodes`: one episode of a policy on every copy at once.
- :class:`Checkpointer`: one seed's training episodes and its checkpoint rows (training
  accuracy over a window, evaluation accuracy of the current policy), shared by learners
  driven tick by tick and learners with their own training loop (angle_sweep, BSc Tables
  5-6).

The car protocols drive their batched tick simulation themselves
(:mod:`hebbrun.protocols.car_session`: there the protocol decides the episode ends).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode

from hebbrun.core.declarations import EnvDeclaration, Feedback, Signals
from hebbrun.engine.results import RepeatResult

Seed = int | np.random.SeedSequence


def vector_env(env: EnvDeclaration, num_envs: int, dtype: Any = np.float32):
    """The env's vector env of ``num_envs`` copies, autoreset DISABLED (the driver resets).

    ``dtype`` float64 asks for the exact state where the env keeps one finer than its
    float32 observations (the double pendulum); other envs give their own observations.
    """
    if env.make_vector_env is None:
        raise ValueError(f"env '{env.name}' declares no vector env (make_vector_env)")
    return env.make_vector_env(int(num_envs), AutoresetMode.DISABLED, dtype=dtype)


def _restart(venv, mask: np.ndarray) -> np.ndarray:
    """Reset the masked copies; the observations of all copies."""
    observations, _ = venv.reset(options={"reset_mask": np.asarray(mask, dtype=np.bool_)})
    return observations


class EpisodeDriver:
    """B seeds of a learner, each on its own copy of an episodic env, stepped in lockstep.

    Per tick (:meth:`step`): the learner acts on the observations (``Signals.observation``,
    float64), the env steps, and the learner observes the step (``Feedback``: the signals
    before and after, the env's reward, the episodes that ended); only the ``running``
    seeds learn, and their reward and episode statistics count. A caller then ends the
    finished episodes (:meth:`end_episodes`: the learner's episodic update) and restarts
    every copy whose episode ended (:meth:`restart`).

    Args:
        venv: a gymnasium VectorEnv with autoreset DISABLED (:func:`vector_env`).
        learner: a batched learner of B seeds (``act``, ``observe``, ``end_episode``).
        seed: ``venv.reset(seed=...)``: one seed per copy (a list) keeps each copy's start
            states independent of its batch-mates.
    """

    def __init__(self, venv, learner, seed: Seed | Sequence[Seed] | None = None) -> None:
        self.venv = venv
        self.learner = learner
        self.batch_size = n = int(venv.num_envs)
        observations, _ = venv.reset(seed=list(seed) if isinstance(seed, (list, tuple))
                                     else seed)
        self.observation = np.array(observations, dtype=np.float64)
        self.rewards = np.zeros(n)
        self.before = Signals(observation=self.observation.copy())
        self.feedback = Feedback(self.before, Signals(observation=self.observation.copy()),
                                 reward=self.rewards)
        #: reward and steps of each copy's current episode (running seeds only)
        self.returns = np.zeros(n)
        self.lengths = np.zeros(n, dtype=np.int64)
        #: the episodes that ended in the last step (all copies)
        self.ended = np.zeros(n, dtype=bool)

    def step(self, running: np.ndarray) -> np.ndarray:
        """One tick of every copy; returns the running seeds whose episode ended now."""
        np.copyto(self.before.observation, self.observation)
        actions = self.learner.act(self.before.observation, running)
        observations, rewards, terminated, truncated, _ = self.venv.step(actions)
        self.observation[:] = observations
        self.feedback.after.observation = self.observation.copy()
        np.copyto(self.rewards, np.where(running, rewards, 0.0))
        self.ended = np.asarray(terminated | truncated, dtype=bool)
        done = self.ended & running
        self.feedback.done = done
        self.learner.observe(self.feedback, running)
        self.lengths += running
        self.returns += self.rewards
        return done

    def end_episodes(self, done: np.ndarray,
                     diagnostics: Sequence[str] = ()) -> dict[int, dict[str, float | None]]:
        """The learner's end of the ``done`` seeds' episodes (``end_episode``), and their
        ``diagnostics`` read after it, before they are cleared (``reset_diagnostics``)."""
        self.learner.end_episode(done)
        values = self.learner.diagnostics() if diagnostics else {}
        read = {int(b): {key: None if values.get(key) is None else float(values[key][b])
                         for key in diagnostics} for b in np.flatnonzero(done)}
        self.learner.reset_diagnostics(done)
        return read

    def restart(self, mask: np.ndarray | None = None) -> None:
        """Start a new episode on the masked copies (default: those that just ended)."""
        mask = self.ended if mask is None else np.asarray(mask, dtype=bool)
        if not mask.any():
            return
        observations = _restart(self.venv, mask)
        self.observation[mask] = np.asarray(observations, dtype=np.float64)[mask]
        self.returns[mask] = 0.0
        self.lengths[mask] = 0


def evaluate_episodes(act: Callable[[np.ndarray], np.ndarray], venv,
                      seed: Seed | Sequence[Seed] | None = None) -> dict[str, np.ndarray]:
    """One episode of ``act`` on every copy of ``venv`` at once (autoreset DISABLED).

    Args:
        act: observations (B, n) -> actions (B,) (a learner's ``policy(index)``). Copies
            whose episode ended are restarted and keep stepping, but no longer count.
        seed: ``venv.reset(seed=...)`` of the start states.

    Returns:
        ``return`` (the sum of the env's rewards), ``length`` and ``balanced`` (the episode
        lasted until the horizon: truncated, not terminated) per copy.
    """
    observations, _ = venv.reset(seed=seed)
    n = int(venv.num_envs)
    alive = np.ones(n, dtype=bool)
    length = np.zeros(n, dtype=np.int64)
    returns = np.zeros(n)
    balanced = np.zeros(n, dtype=bool)
    while alive.any():
        observations, rewards, terminated, truncated, _ = venv.step(act(observations))
        returns += np.where(alive, rewards, 0.0)
        length += alive
        balanced |= alive & truncated
        ended = np.asarray(terminated | truncated, dtype=bool)
        alive &= ~ended
        if ended.any() and alive.any():
            observations = _restart(venv, ended)
    return {"return": returns, "length": length, "balanced": balanced}


class Checkpointer:
    """One seed's training episodes and checkpoint rows (angle_sweep; BSc Tables 5-6).

    After every training episode :meth:`add` records (return, length, balanced = the
    episode lasted the whole ``horizon``); at the checkpoint episode counts, and once at
    the end (:meth:`finish`), :meth:`checkpoint` evaluates the current policy and writes a
    row: episodes, steps, cumulative training reward, mean training episode length,
    training accuracy (% balanced of the last ``window`` episodes) and evaluation accuracy
    (% balanced of the evaluation episodes). The wall time at each checkpoint goes to the
    timing rows (stage ``ep<N>``), never to the metric rows.

    Args:
        start: the start-pair columns every row carries.
        evaluate: runs the evaluation episodes of the current policy; returns their
            ``balanced`` array (:func:`evaluate_episodes`).
    """

    def __init__(self, start: dict[str, float], evaluate: Callable[[], np.ndarray],
                 checkpoints: Sequence[int], window: int, horizon: int, max_episodes: int,
                 stop_accuracy: float | None, started: float) -> None:
        self.start = start
        self.evaluate = evaluate
        self.checkpoints = sorted({int(c) for c in checkpoints if 0 < int(c) <= max_episodes})
        self.window = int(window)
        self.horizon = int(horizon)
        self.max_episodes = int(max_episodes)
        self.stop_accuracy = stop_accuracy
        self.started = started
        self.episodes: list[dict[str, Any]] = []
        # each episode's balanced flag and length beside its row, so that the stopping check
        # after every episode reads only the last window (not a list rebuilt per episode,
        # which made a 10^4-episode run quadratic)
        self._balanced: list[int] = []
        self._lengths: list[int] = []
        self.rows: list[dict[str, Any]] = []
        self.timing: list[dict[str, Any]] = []

    def add(self, episode_return: float, length: int) -> bool:
        """Record a finished training episode; True when its count is a checkpoint."""
        balanced = int(length >= self.horizon)
        self.episodes.append({**self.start, "return": float(episode_return),
                              "length": int(length), "balanced": balanced})
        self._balanced.append(balanced)
        self._lengths.append(int(length))
        return len(self.episodes) in self.checkpoints

    def checkpoint(self, steps: int, cumulative_reward: float) -> float:
        """Evaluate the current policy and write a row; returns its evaluation accuracy."""
        count = len(self.episodes)
        accuracy = 100.0 * float(self.evaluate().mean())
        self.rows.append({**self.start, "episodes": count, "steps": int(steps),
                          "cumulative_reward": float(cumulative_reward),
                          "mean_episode_length":
                              float(np.mean(self._lengths)) if count else None,
                          "train_accuracy":
                              100.0 * float(np.mean(self._balanced[-self.window:]))
                              if count else None,
                          "eval_accuracy": accuracy})
        self.timing.append({"stage": f"ep{count}", "wall_time_s": time.perf_counter()
                            - self.started, "steps": int(steps)})
        return accuracy

    def should_stop(self) -> bool:
        """The episode budget is spent, or the training accuracy over the last ``window``
        episodes reached ``stop_accuracy``."""
        count = len(self.episodes)
        if count >= self.max_episodes:
            return True
        if self.stop_accuracy is None or count < self.window:
            return False
        return 100.0 * float(np.mean(self._balanced[-self.window:])) >= float(
            self.stop_accuracy)

    def finish(self, steps: int, cumulative_reward: float, name: str, repeat: int, learner,
               index: int) -> RepeatResult:
        """The last checkpoint (unless one was just written) and the seed's RepeatResult."""
        if not self.rows or self.rows[-1]["episodes"] != len(self.episodes):
            self.checkpoint(steps, cumulative_reward)
        total = time.perf_counter() - self.started
        self.timing.append({"stage": "total", "wall_time_s": total, "steps": int(steps)})
        final = self.rows[-1]["eval_accuracy"]
        return RepeatResult(
            repeat=repeat, episodes=self.episodes,
            run={"status": "complete", **self.start, "episodes": len(self.episodes),
                 "steps": int(steps), "final_eval_accuracy": final},
            timing=self.timing, tables={"checkpoints": self.rows},
            message=(f"{name} r{repeat}: {len(self.episodes)} episodes, {int(steps)} steps, "
                     f"eval accuracy {final:.1f} % in {total:.0f} s"),
            agent_state=learner.dump(index), agent_suffix=learner.artifact_suffix)
