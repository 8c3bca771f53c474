"""PPO in its own training loop (``learns: trainer``): SB3's ``learn`` on the env's training
vector env, with a per-episode callback.

- :class:`PPOTrainer`: a model on its vector env
  (:func:`~hebbrun.agents.ppo_sb3.vec_env.make_vec_env`), trained in one or more
  :meth:`~PPOTrainer.learn` calls, calling ``on_episode(episode_index, episode_return,
  episode_length)`` after every finished training episode (in env-index order within a step, so
  deterministic); returning True stops training. ``trainer.model`` can be evaluated from inside
  ``on_episode`` (checkpoints). - :func:`train_ppo`: the same in one call. A solve criterion needs
  only this::

      returns = []
      def on_episode(i, ret, length):
          returns.append(ret)
          return len(returns) >= 100 and np.mean(returns[-100:]) >= 195.0
      model = train_ppo(lambda: gym.make("CartPole-v0"), agent_cfg, seed, 200_000,
                        on_episode, progress)

- :func:`evaluate_policy` (any gymnasium env, sequential) and :func:`policy_actor` (a batched
  deterministic actor; batched evaluation of any actor is
  :func:`hebbrun.protocols.drivers.evaluate_episodes`).

Determinism: an integer seed seeds torch, SB3's samplers and the envs; with one torch thread
the same seed gives the same episodes.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np

from hebbrun.agents.ppo_sb3.config import as_ppo_config, make_model
from hebbrun.agents.ppo_sb3.vec_env import EnvFactory, VectorFactory, make_vec_env

if TYPE_CHECKING:  # pragma: no cover
    from stable_baselines3 import PPO

EpisodeCallback = Callable[[int, float, int], bool]


class PPOTrainer:
    """A PPO model on its training vector env, trained in one or more :meth:`learn` calls.

    Args:
        env_fn: builds one gymnasium env (called ``n_envs`` times for a DummyVecEnv).
        agent_cfg: a :class:`PPOConfig` (or DictConfig/dict with its fields).
        seed: integer seed of torch, the SB3 samplers and the training envs.
        schedule_steps: step budget of a ``linear`` lr schedule (default: the
            ``total_steps`` of the first :meth:`learn` call).
        vector_factory: the env's natively batched vector env factory
            (``EnvDeclaration.make_vector_env`` of an env that declares ``native_batch``),
            used when ``agent.batched_env``; None: a DummyVecEnv of ``env_fn`` copies.
    """

    def __init__(self, env_fn: EnvFactory, agent_cfg: Any, seed: int,
                 schedule_steps: int | None = None,
                 vector_factory: VectorFactory | None = None) -> None:
        import torch

        cfg = as_ppo_config(agent_cfg)
        torch.set_num_threads(cfg.threads)
        self.seed = int(seed) % (2**31)
        self.vec_env = make_vec_env(env_fn, cfg, self.seed, vector_factory)
        rollout = cfg.n_envs * cfg.n_steps
        batch_size = min(cfg.batch_size, rollout)
        self.schedule_steps = schedule_steps
        self.steps = 0
        lr0 = cfg.learning_rate
        learning_rate: Any = lr0
        if cfg.lr_schedule == "linear":
            final = lr0 * cfg.lr_final_fraction

            def learning_rate(_progress_remaining: float) -> float:
                # by the trainer's own step count: SB3's progress restarts with each learn()
                total = self.schedule_steps or 1
                done = min(1.0, self.steps / total)
                return lr0 + (final - lr0) * done

        self.model = make_model(self.vec_env, cfg, self.seed, learning_rate, batch_size)
        self.episodes = 0

    def learn(self, total_steps: int, on_episode: EpisodeCallback | None = None,
              progress: Callable[..., Any] | None = None, desc: str = "ppo") -> PPO:
        """Train until ``total_steps`` env steps (in all) or until ``on_episode`` returns True."""
        from stable_baselines3.common.callbacks import BaseCallback

        trainer = self
        if self.schedule_steps is None:
            self.schedule_steps = int(total_steps)
        bar = progress(total=int(total_steps), desc=desc, unit="step") if progress else None

        class _EpisodeHook(BaseCallback):
            def _on_step(self) -> bool:
                n = self.training_env.num_envs
                trainer.steps += n
                if bar is not None:
                    bar.update(n)
                stop = False
                for info in self.locals["infos"]:
                    episode = info.get("episode")
                    if episode is None:
                        continue
                    index = trainer.episodes
                    trainer.episodes += 1
                    if on_episode is not None and on_episode(index, float(episode["r"]),
                                                             int(episode["l"])):
                        stop = True
                return not stop

        remaining = int(total_steps) - self.steps
        try:
            if remaining > 0:
                self.model.learn(remaining, callback=_EpisodeHook(), reset_num_timesteps=False,
                                 progress_bar=False)
        finally:
            if bar is not None:
                bar.close()
        return self.model


def train_ppo(env_fn: EnvFactory, agent_cfg: Any, seed: int, total_steps: int,
              on_episode: EpisodeCallback | None = None,
              progress: Callable[..., Any] | None = None,
              vector_factory: VectorFactory | None = None) -> PPO:
    """Train PPO on ``env_fn`` (or the env's native vector env, ``vector_factory``) for at
    most ``total_steps`` steps; see the module docstring."""
    return PPOTrainer(env_fn, agent_cfg, seed, vector_factory=vector_factory).learn(
        total_steps, on_episode, progress)


def evaluate_policy(model: PPO, env_fn: EnvFactory, episodes: int, seed: int,
                    deterministic: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """(returns, lengths) of ``episodes`` sequential episodes of any gymnasium env."""
    env = env_fn()
    returns, lengths = np.zeros(episodes), np.zeros(episodes, dtype=np.int64)
    for i in range(episodes):
        obs, _ = env.reset(seed=seed + i)
        done = False
        while not done:
            action, _ = model.predict(obs, deterministic=deterministic)
            if isinstance(env.action_space, gym.spaces.Discrete):
                action = int(action)
            obs, reward, terminated, truncated, _ = env.step(action)
            returns[i] += float(reward)
            lengths[i] += 1
            done = terminated or truncated
    env.close()
    return returns, lengths


def policy_actor(model: PPO, deterministic: bool = True) -> Callable[[np.ndarray], np.ndarray]:
    """Observations -> actions of a trained model (batched predict, no RNG when deterministic)."""

    def act(obs: np.ndarray) -> np.ndarray:
        actions, _ = model.predict(obs, deterministic=deterministic)
        return np.asarray(actions)

    return act
