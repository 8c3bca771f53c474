"""Running return normalisation of rewards for S seeds at once: stable-baselines3's
``VecNormalize(norm_obs=False, norm_reward=True)`` with a seed axis.

Per seed s and env e, each step (SB3's ``VecNormalize.step_wait``, in its order):

1. the discounted return ``G[s, e] = gamma * G[s, e] + r[s, e]``;
2. the seed's running variance of G (SB3's ``RunningMeanStd``, shape ``()``, initial mean 0,
   variance 1, count 1e-4) is updated with the batch ``G[s, :]`` (its n_envs values: their
   mean, their population variance, n_envs samples; Chan et al.'s parallel update);
3. the reward the learner gets is ``clip(r / sqrt(var[s] + 1e-8), -clip_reward,
   clip_reward)``;
4. ``G[s, e] = 0`` where the step ended the episode (terminated or truncated).

The reward is divided, never centred (the mean of G is tracked but not subtracted), as SB3
does. Seeds not learning at a step (``update`` mask False, SB3's ``training=False``) keep
their return and statistics; their reward is still scaled with their current variance.
Everything is float64 (SB3's numpy arrays); a seed's numbers never depend on its batch-mates.

Off-policy learners (SAC) store the raw reward and scale it when a minibatch is sampled, with
the statistics at that moment (SB3's ``ReplayBuffer.sample(env=vec_normalize)``):
:meth:`RunningReturnNormalizer.normalize` without an update.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

#: SB3's RunningMeanStd initial count (its ``epsilon``)
INITIAL_COUNT = 1e-4
#: SB3's VecNormalize ``epsilon`` under the square root
EPSILON = 1e-8


class RunningReturnNormalizer:
    """The reward part of SB3's ``VecNormalize`` for S seeds x n_envs (module docstring).

    Args:
        n_seeds: S.
        n_envs: envs per seed (their returns are one batch of the seed's statistics).
        gamma: discount of the running return (rl-baselines3-zoo passes the agent's gamma).
        clip_reward: the scaled reward is clipped to [-clip_reward, clip_reward] (SB3: 10).

    Attributes:
        returns: (S, n_envs) discounted returns.
        mean, var, count: (S,) the running statistics of the returns.
    """

    def __init__(self, n_seeds: int, n_envs: int = 1, gamma: float = 0.99,
                 clip_reward: float = 10.0) -> None:
        if not 0.0 <= gamma <= 1.0:
            raise ValueError(f"gamma must be in [0, 1], got {gamma}")
        if not clip_reward > 0:
            raise ValueError(f"clip_reward must be positive, got {clip_reward}")
        self.n_seeds, self.n_envs = int(n_seeds), int(n_envs)
        self.gamma, self.clip_reward = float(gamma), float(clip_reward)
        self.returns = np.zeros((self.n_seeds, self.n_envs))
        self.mean = np.zeros(self.n_seeds)
        self.var = np.ones(self.n_seeds)
        self.count = np.full(self.n_seeds, INITIAL_COUNT)

    def _rows(self, rewards: np.ndarray) -> np.ndarray:
        rewards = np.asarray(rewards)
        if rewards.shape != self.returns.shape:
            raise ValueError(f"rewards: shape {rewards.shape}, expected {self.returns.shape}")
        return rewards

    def update(self, rewards: np.ndarray, mask: np.ndarray | None = None) -> None:
        """Steps 1-2: accumulate the returns and update the statistics of the masked seeds
        (all without a mask); ``rewards`` (S, n_envs)."""
        rewards = self._rows(rewards)
        seeds = (np.ones(self.n_seeds, dtype=bool) if mask is None
                 else np.asarray(mask, dtype=bool))
        returns = self.returns * self.gamma + rewards
        batch_mean = returns.mean(axis=1)
        batch_var = returns.var(axis=1)
        batch_count = self.n_envs
        # RunningMeanStd.update_from_moments, SB3's operations in SB3's order
        delta = batch_mean - self.mean
        total = self.count + batch_count
        new_mean = self.mean + delta * batch_count / total
        m_2 = (self.var * self.count + batch_var * batch_count
               + np.square(delta) * self.count * batch_count / (self.count + batch_count))
        new_var = m_2 / (self.count + batch_count)
        self.returns[seeds] = returns[seeds]
        self.mean[seeds] = new_mean[seeds]
        self.var[seeds] = new_var[seeds]
        self.count[seeds] = (batch_count + self.count)[seeds]

    def normalize(self, rewards: np.ndarray) -> np.ndarray:
        """Step 3 with the current statistics: ``rewards`` (S, ...) divided by each seed's
        sqrt(var + 1e-8) and clipped (float64); nothing is updated."""
        rewards = np.asarray(rewards)
        if rewards.ndim < 1 or rewards.shape[0] != self.n_seeds:
            raise ValueError(f"rewards: shape {rewards.shape}, the seed axis first "
                             f"({self.n_seeds} seeds)")
        scale = np.sqrt(self.var + EPSILON).reshape(-1, *([1] * (rewards.ndim - 1)))
        return np.clip(rewards / scale, -self.clip_reward, self.clip_reward)

    def step(self, rewards: np.ndarray, mask: np.ndarray | None = None) -> np.ndarray:
        """Steps 1-3 (SB3's ``step_wait`` while training): the rewards the learner gets."""
        self.update(rewards, mask)
        return self.normalize(rewards)

    def reset(self, dones: np.ndarray) -> None:
        """Step 4: zero the returns where an episode ended; ``dones`` (S, n_envs) or (S,)
        (n_envs 1) bool."""
        dones = np.asarray(dones, dtype=bool)
        self.returns[dones.reshape(self.returns.shape)] = 0.0

    def state_dict(self, prefix: str = "reward_norm.") -> dict[str, np.ndarray]:
        """The returns and statistics as arrays, seed axis first."""
        return {f"{prefix}returns": self.returns.copy(), f"{prefix}mean": self.mean.copy(),
                f"{prefix}var": self.var.copy(), f"{prefix}count": self.count.copy()}

    def load_state_dict(self, state: Mapping[str, np.ndarray],
                        prefix: str = "reward_norm.") -> None:
        """Inverse of :meth:`state_dict` (same S and n_envs)."""
        for name in ("returns", "mean", "var", "count"):
            target = getattr(self, name)
            value = np.asarray(state[f"{prefix}{name}"], dtype=np.float64)
            if value.shape != target.shape:
                raise ValueError(f"{prefix}{name}: shape {value.shape}, expected {target.shape}")
            target[...] = value
