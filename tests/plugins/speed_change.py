"""A user's own modulation scheme, as a plugin: one file (this) plus one YAML
(conf/modulation/speed_change.yaml), loaded through HEBBRUN_PLUGINS=plugins.speed_change.

m_k = gain * (s_{k+1} - s_k), the change of the car's speed s = |(speed_x, speed_y)| over the
tick that followed the sample (x_k, u_k): an action that sped the car up is reinforced, one
that slowed it down (a wall) is weakened. A real-time scheme that reads the env's ``speed``
signal, so it is offered on the car and refused in one line where no env speed exists.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hebbrun.core.config import bounded
from hebbrun.core.declarations import REAL_TIME
from hebbrun.modulation.base import Credit, Modulation, register_modulation


@dataclass
class SpeedChangeConfig:
    name: str = "speed_change"
    #: gain of the speed change
    gain: float = bounded(1.0, above=0.0)


def speed(signals) -> np.ndarray:
    """|(speed_x, speed_y)| of every car, (B,)."""
    return np.hypot(signals.speed[:, 0], signals.speed[:, 1])


@register_modulation
class SpeedChangeModulation(Modulation):
    """m = gain (s_{k+1} - s_k) for the current sample of every seed (due at once)."""

    name = "speed_change"
    config_class = SpeedChangeConfig
    kind = REAL_TIME
    requires_signals = ("speed",)

    def step(self, pre: np.ndarray, post: np.ndarray, feedback) -> Credit:
        m = self.cfg.gain * (speed(feedback.after) - speed(feedback.before))
        return m, pre, post, self._everyone
