"""PPO learning online (``learns: online``) from a protocol's ticks: SB3's algorithm driven
from outside.

On an env without a gymnasium factory (the car track: the protocol owns the cars and decides the
episodes) :class:`~hebbrun.agents.ppo_sb3.learner.PPOLearner` learns *online*, during exactly the
ticks a protocol drives it, as the Hebbian agents do. Each seed owns one stable-baselines3 ``PPO``
model (one env: the seed's car) whose rollout buffer is filled from the protocol's ticks; every
``n_steps`` transitions its ``train()`` runs (SB3's PPO update, unchanged). What SB3's
``collect_rollouts`` would do is done here, in the same order:

- ``act`` (tick k): the policy's action distribution at the observation; with learning on a
  sample (kept unclipped for the buffer, as SB3 does) and its value and log-probability, with
  learning off its mode; the env gets the action clipped to its box
  (``EnvDeclaration.action_bounds``);
- ``observe``: the transition (observation, action, the protocol's reward ``Feedback.reward``,
  episode start, value, log-probability) goes into the buffer;
- ``reset`` (the protocol ends the seed's episodes): every car-protocol episode end is a
  *truncation* (the car's dynamics never end; the protocol resets it), so, as SB3 does for a
  ``TimeLimit.truncated`` step, the last reward gets gamma * V(last observation) and the next
  transition starts a new episode; learning switched off mid-episode is handled the same way;
- when the buffer is full, at the next ``act`` (when it is known whether the episode went on):
  returns and advantages (GAE) with the value of the current observation, then ``train()``.

Determinism: the action noise comes from the seeds' counter-based streams
(:class:`~hebbrun.core.rng.BatchRNG`, one lockstep draw per tick for every seed), the
minibatch order of ``train()`` from a per-seed generator (:class:`SeededRolloutBuffer`;
SB3's own buffer uses numpy's global state), and the initial weights from SB3's seeding of
each model when it is built (one after the other). So a seed's numbers do not depend on its
batch-mates; with one torch thread the same seed gives the same CSVs.
"""

from __future__ import annotations

from collections.abc import Generator
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from stable_baselines3 import PPO

_BUFFER_CLASS = None


def seeded_rollout_buffer_class():
    """SB3's ``RolloutBuffer`` whose minibatch order comes from its own generator (built on
    first use: it subclasses an SB3 class, and SB3 is imported lazily)."""
    global _BUFFER_CLASS
    if _BUFFER_CLASS is not None:
        return _BUFFER_CLASS
    from stable_baselines3.common.buffers import RolloutBuffer

    class SeededRolloutBuffer(RolloutBuffer):
        """A RolloutBuffer drawing its minibatch permutation from ``generator_seed``."""

        def __init__(self, *args: Any, generator_seed: int = 0, **kwargs: Any) -> None:
            super().__init__(*args, **kwargs)
            self.generator = np.random.default_rng(generator_seed)

        def get(self, batch_size: int | None = None) -> Generator[Any, None, None]:
            # SB3 2.x RolloutBuffer.get with the permutation from self.generator
            assert self.full, ""
            indices = self.generator.permutation(self.buffer_size * self.n_envs)
            if not self.generator_ready:
                for tensor in ("observations", "actions", "values", "log_probs", "advantages",
                               "returns"):
                    self.__dict__[tensor] = self.swap_and_flatten(self.__dict__[tensor])
                self.generator_ready = True
            if batch_size is None:
                batch_size = self.buffer_size * self.n_envs
            start = 0
            while start < self.buffer_size * self.n_envs:
                yield self._get_samples(indices[start:start + batch_size])
                start += batch_size

    _BUFFER_CLASS = SeededRolloutBuffer
    return SeededRolloutBuffer


class ProtocolEnv(gym.Env):
    """The spaces a protocol-driven env offers, for SB3 to build its model on; never stepped
    (the protocol steps its own batched simulation)."""

    def __init__(self, observation_space: gym.Space, action_space: gym.Space) -> None:
        self.observation_space = observation_space
        self.action_space = action_space

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        return np.zeros(self.observation_space.shape, dtype=np.float32), {}

    def step(self, action):
        raise RuntimeError("this env is driven by a hebbrun protocol; SB3 never steps it")


class OnlineSeed:
    """One seed's model and the transition in flight (see the module docstring)."""

    def __init__(self, model: PPO, tensorboard: bool = False) -> None:
        self.model = model
        self.tensorboard = tensorboard  # dump SB3's logger after every update
        self.episode_start = True  # the next stored transition starts an episode
        self.open = False  # the last stored transition's episode goes on
        self.pending: tuple | None = None  # (obs, action, value, log_prob) of the last act
        self.next_observation: np.ndarray | None = None

    @property
    def buffer(self):
        return self.model.rollout_buffer

    def close_episode(self, next_obs_tensor) -> None:
        """Truncation: the last stored reward gets gamma * V(next observation)."""
        import torch

        if not self.open:
            return
        with torch.no_grad():
            value = float(self.model.policy.predict_values(next_obs_tensor)[0, 0])
        buffer = self.buffer
        buffer.rewards[buffer.pos - 1, 0] += self.model.gamma * value
        self.open = False
        self.episode_start = True

    def train_if_full(self, obs_tensor) -> None:
        """With a full buffer: returns and advantages, SB3's ``train()``, a fresh buffer."""
        import torch

        buffer = self.buffer
        if not buffer.full:
            return
        model = self.model
        with torch.no_grad():
            last_values = model.policy.predict_values(obs_tensor)
        buffer.compute_returns_and_advantage(last_values=last_values,
                                             dones=np.array([self.episode_start]))
        model.train()
        model.policy.set_training_mode(False)
        buffer.reset()
        if self.tensorboard:
            model.logger.dump(step=model.num_timesteps)

    def add(self, reward: float, next_observation: np.ndarray) -> None:
        """Store the transition of the last (learning) act with its reward."""
        obs, action, value, log_prob = self.pending
        self.buffer.add(obs, action, np.array([reward], dtype=np.float32),
                        np.array([self.episode_start]), value, log_prob)
        self.model.num_timesteps += 1
        self.episode_start = False
        self.open = True
        self.pending = None
        self.next_observation = np.array(next_observation, dtype=np.float32)[None]

    def before_act(self, obs_tensor, learning: bool) -> None:
        """At the next ``act``: learning switched off mid-episode is a truncation; a full
        buffer trains (now that it is known whether the episode went on)."""
        if not learning:
            self.close_episode(obs_tensor)  # learning paused: a truncation
        self.train_if_full(obs_tensor)

    def remember(self, obs_tensor, action, distribution) -> None:
        """The transition in flight of a learning ``act``: observation, the unclipped
        action, its value and log-probability (stored by :meth:`add` with its reward)."""
        value = self.model.policy.predict_values(obs_tensor)
        log_prob = distribution.log_prob(action)
        self.pending = (obs_tensor.numpy(), action.numpy().reshape(1, -1), value, log_prob)

    def end_episode(self) -> None:
        """The protocol ended the episode: a truncation (see the module docstring)."""
        import torch

        if self.open:
            self.close_episode(torch.as_tensor(self.next_observation))
        self.episode_start = True
        self.pending = None


def build_online_models(cfg: Any, observation_space: gym.Space, action_space: gym.Space,
                        keys: np.ndarray) -> list[OnlineSeed]:
    """One SB3 model per seed (seed ``keys[b] mod 2**31``: initial weights and minibatch
    order), each on a :class:`ProtocolEnv` of the given spaces, with a seeded rollout
    buffer of ``n_steps`` transitions."""
    import torch
    from stable_baselines3.common.vec_env import DummyVecEnv

    from hebbrun.agents.ppo_sb3.config import as_ppo_config, make_model

    cfg = as_ppo_config(cfg)
    torch.set_num_threads(cfg.threads)
    seeds = []
    for key in keys:
        seed = int(key % np.uint64(2**31))
        venv = DummyVecEnv([lambda: ProtocolEnv(observation_space, action_space)])
        model = make_model(venv, cfg, seed, cfg.learning_rate, min(cfg.batch_size, cfg.n_steps),
                           rollout_buffer_class=seeded_rollout_buffer_class(),
                           rollout_buffer_kwargs={"generator_seed": seed})
        model.policy.set_training_mode(False)
        seeds.append(OnlineSeed(model, bool(cfg.tensorboard_log)))
    return seeds


def sample_action(distribution, noise: np.ndarray, discrete: bool):
    """A sample of SB3's action distribution from our own uniform/normal draws (not torch's
    global generator): mean + std * z for the diagonal Gaussian, the inverse CDF of a uniform
    draw for a categorical one."""
    import torch

    if discrete:
        probs = distribution.distribution.probs[0]
        cdf = torch.cumsum(probs, 0)
        index = int(torch.searchsorted(cdf, torch.tensor([float(noise[0])], dtype=cdf.dtype)))
        return torch.tensor([min(index, len(probs) - 1)])
    normal = distribution.distribution
    z = torch.as_tensor(noise[None, :], dtype=normal.mean.dtype)
    return normal.mean + normal.stddev * z
