"""Episodic modulation of the cart-pole agents (MSc thesis, sec. 5-2, eqs. 5-7 .. 5-9).

The particular reward is the env's reward, 1 per tick alive on cart-pole, so the episode's
global reward is R = (1/200) sum_i r_i = steps_alive / 200 (eq. 5-7; 200 = a perfect
CartPole-v0 episode): the episode's return over ``perfect_steps``. It needs the env's
per-step reward (``EnvDeclaration.episode_reward``). After the episode
every sample of it is learned with one modulation m (docs/cartpole.md):

- ``baseline: none`` (the thesis, eq. 5-9): m = 1 - R. Much learning after a bad episode,
  none after a perfect one, never negative: the network reinforces whatever it did.
- ``baseline: optimum``: m = R - 1 = -(1 - R). The difference form of eq. 5-8 against the
  known optimum R = 1: a failed episode is unlearned (anti-Hebbian) in proportion to how far
  it fell short, a perfect one is left alone.
- ``baseline: running_mean``: m = R - Rbar, Rbar the seed's exponential running mean of the
  previous episodes' R (rate ``baseline_rate``; 1.0 = the previous episode, the episodic
  reading of eq. 5-8 with g = identity). Better-than-usual episodes are reinforced,
  worse ones unlearned. The first episode of a seed only sets Rbar (m = 0).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from hebbrun.core.config import bounded
from hebbrun.core.declarations import EPISODIC
from hebbrun.modulation.base import Credit, Modulation, ModulationContext, register_modulation


@dataclass
class EpisodicConfig:
    """Schema of ``conf/modulation/episodic.yaml``."""

    name: str = "episodic"
    #: steps of a perfect episode, the 200 of eq. 5-7 (R = steps_alive / perfect_steps)
    perfect_steps: int = bounded(200, min=1)
    #: none: m = 1 - R (eq. 5-9, the thesis); optimum: m = R - 1; running_mean: m = R - Rbar
    baseline: Literal["none", "optimum", "running_mean"] = "none"
    #: running_mean: Rbar <- Rbar + rate * (R - Rbar) after each episode (1.0: previous R)
    baseline_rate: float = bounded(0.1, above=0.0, max=1.0)


def episode_global_reward(episode_return: np.ndarray, perfect_steps: int) -> np.ndarray:
    """Eq. 5-7: R = (1/T*) sum_i r_i, T* = ``perfect_steps`` (the thesis' 200); with r_i = 1
    per tick alive, steps_alive / T*."""
    return np.asarray(episode_return, dtype=np.float64) / perfect_steps


def episodic_modulation(episode_reward: np.ndarray) -> np.ndarray:
    """Eq. 5-9: m = 1 - R, applied to every sample of the episode."""
    return 1.0 - np.asarray(episode_reward, dtype=np.float64)


@register_modulation
class EpisodicModulation(Modulation):
    """Per-seed episodic modulation of a batch (the baseline is the only state). No sample
    gets a modulation during the episode; :meth:`end_episode` gives the one m of all of them.
    """

    name = "episodic"
    config_class = EpisodicConfig
    kind = EPISODIC
    requires_episode_reward = True

    def __init__(self, cfg, context: ModulationContext) -> None:
        super().__init__(cfg, context)
        self.mean = np.zeros(self.batch_size)
        self.seen = np.zeros(self.batch_size, dtype=bool)
        self._baselines = {"none": self._no_baseline, "optimum": self._optimum,
                           "running_mean": self._running_mean}

    def step(self, pre: np.ndarray, post: np.ndarray, feedback) -> Credit:
        return self._zeros, pre, post, self._no_one

    def end_episode(self, mask: np.ndarray, episode_return: np.ndarray) -> np.ndarray:
        """m of the episodes that ended (``mask``; 0 elsewhere) from their returns (B,);
        advances the baseline of those seeds."""
        mask = np.asarray(mask, dtype=bool)
        R = episode_global_reward(episode_return, self.cfg.perfect_steps)
        return np.where(mask, self._baselines[self.cfg.baseline](R, mask), 0.0)

    def _no_baseline(self, R: np.ndarray, mask: np.ndarray) -> np.ndarray:
        return episodic_modulation(R)  # eq. 5-9

    def _optimum(self, R: np.ndarray, mask: np.ndarray) -> np.ndarray:
        return R - 1.0

    def _running_mean(self, R: np.ndarray, mask: np.ndarray) -> np.ndarray:
        m = np.where(self.seen, R - self.mean, 0.0)
        new = np.where(self.seen, self.mean + self.cfg.baseline_rate * (R - self.mean), R)
        self.mean = np.where(mask, new, self.mean)
        self.seen |= mask
        return m
