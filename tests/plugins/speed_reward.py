"""A user's own particular reward r_k for the global-reward modulation, as a plugin: this one
file, loaded through HEBBRUN_PLUGINS=plugins.speed_reward and chosen with
``modulation.reward=speed`` (no YAML: the reward is an option of global_reward).

r_k = |(speed_x, speed_y)|, eq. 5-1 with the distance weight 0 and the speed weight 1. It
reads the env's ``speed`` signal and declares itself defined on every env that provides it.
"""

from __future__ import annotations

import numpy as np

from hebbrun.modulation.rewards import ParticularReward, register_reward


def _speed(cfg):
    return lambda signals: np.hypot(signals.speed[:, 0], signals.speed[:, 1])


register_reward("speed", ParticularReward(_speed, signals=("speed",),
                                          fits=lambda env: "speed" in env.signals))
