"""Episodic modulation of the cart-pole agent (thesis 5-2, eqs. 5-7 .. 5-9).

The particular reward is 1 per tick alive, so the episode's global reward is
R = steps_alive / 200 (eq. 5-7; 200 = a perfect CartPole-v0 episode). After the episode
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
from typing import Any, Literal

import numpy as np

from hebbrun.config import bounded, register_schema

BASELINES = ("none", "optimum", "running_mean")


@register_schema("modulation", "episodic")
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


def episode_global_reward(steps_alive: np.ndarray, perfect_steps: int = 200) -> np.ndarray:
    """Eq. 5-7: R = (1/200) sum_i r_i with r_i = 1 per tick alive, i.e. steps_alive / 200."""
    return np.asarray(steps_alive, dtype=np.float64) / float(perfect_steps)


def episodic_modulation(episode_reward: np.ndarray) -> np.ndarray:
    """Eq. 5-9: m = 1 - R, applied to every sample of the episode."""
    return 1.0 - np.asarray(episode_reward, dtype=np.float64)


class EpisodicModulation:
    """Per-seed episodic modulation of a batch (the baseline is the only state).

    Args:
        cfg: a validated ``episodic`` modulation config. batch_size: B.
    """

    def __init__(self, cfg: Any, batch_size: int) -> None:
        self.perfect_steps = int(getattr(cfg, "perfect_steps", 200))
        self.baseline = str(getattr(cfg, "baseline", "none"))
        if self.baseline not in BASELINES:
            raise ValueError(f"modulation.baseline: one of {', '.join(BASELINES)}, "
                             f"not '{self.baseline}'")
        self.rate = float(getattr(cfg, "baseline_rate", 0.1))
        if self.baseline == "running_mean" and not 0.0 < self.rate <= 1.0:
            raise ValueError(f"modulation.baseline_rate: in (0, 1], not {self.rate}")
        self.mean = np.zeros(int(batch_size))
        self.seen = np.zeros(int(batch_size), dtype=bool)

    def __call__(self, steps_alive: np.ndarray, mask: np.ndarray) -> np.ndarray:
        """m of the episodes that ended (``mask``; 0 elsewhere); advances the baseline of
        those seeds. steps_alive: (B,)."""
        mask = np.asarray(mask, dtype=bool)
        R = episode_global_reward(steps_alive, self.perfect_steps)
        if self.baseline == "none":
            m = episodic_modulation(R)
        elif self.baseline == "optimum":
            m = R - 1.0
        else:
            m = np.where(self.seen, R - self.mean, 0.0)
            new = np.where(self.seen, self.mean + self.rate * (R - self.mean), R)
            self.mean = np.where(mask, new, self.mean)
            self.seen |= mask
        return np.where(mask, m, 0.0)
