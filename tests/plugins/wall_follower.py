"""A user's own agent, as a plugin: one file (this) plus one YAML (conf/agent/wall_follower.yaml).

Loaded through HEBBRUN_PLUGINS=plugins.wall_follower; it runs under every car protocol without
any edit to hebbrun, which is what tests/test_learner_interface.py checks.

The agent steers away from the nearer side: with d = (left - right) the difference of the
mean activations of the rangefinders left and right of the centre, u = s(g d) + U(-0.1, 0.1);
it learns its gain g with the arm's modulation, dg = eta m (2u - 1) d (eq. 2-12 on one weight).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hebbrun.agents.base import Learner, register_agent
from hebbrun.core.config import bounded
from hebbrun.core.declarations import REAL_TIME, UNMODULATED, LearnerDeclaration


@dataclass
class WallFollowerConfig:
    name: str = "wall_follower"
    #: initial gain g
    gain: float = 2.0
    #: eta of the gain update
    learning_rate: float = bounded(0.05, min=0.0)
    #: output noise U(-a, a)
    output_noise: float = bounded(0.1, min=0.0)


@register_agent
class WallFollowerLearner(Learner):
    name = "wall_follower"
    config_class = WallFollowerConfig

    @classmethod
    def declaration(cls, cfg, env):
        return LearnerDeclaration(observation_dims=None, action="continuous", action_dims=(1, 2),
                           learns="online", modulations=(REAL_TIME, UNMODULATED),
                           role="steers (1 output)")

    @classmethod
    def sample_shape(cls, cfg, env):
        return 1, 1

    def __init__(self, cfg, modulation, env, batch_size, rng):
        self.batch_size, self.rng, self.modulation = batch_size, rng, modulation
        self.eta, self.noise = float(cfg.learning_rate), float(cfg.output_noise)
        self.gain = np.full(batch_size, float(cfg.gain))
        self.diverged = np.zeros(batch_size, dtype=bool)
        self.half = env.observation_dim // 2
        self.pre = np.zeros((batch_size, 1))
        self.post = np.zeros((batch_size, 1))
        self.actions = np.full((batch_size, env.action_dim), 0.5)
        self.m_sum = np.zeros(batch_size)
        self.m_count = np.zeros(batch_size)

    def act(self, observation, learning):
        left = observation[:, : self.half].mean(axis=1)
        right = observation[:, -self.half:].mean(axis=1)
        self.pre[:, 0] = left - right
        noise = self.rng.uniform(-self.noise, self.noise)
        self.post[:, 0] = 1.0 / (1.0 + np.exp(-self.gain * self.pre[:, 0])) + noise
        self.actions[:, 0] = self.post[:, 0]
        return self.actions

    def observe(self, feedback, learning):
        m, pre, post, has = self.modulation.step(self.pre, self.post, feedback)
        learn = learning & has
        self.gain += np.where(learn, self.eta * m * (2.0 * post[:, 0] - 1.0) * pre[:, 0], 0.0)
        self.m_sum += np.where(has, m, 0.0)
        self.m_count += has

    def end_episode(self, mask=None):
        self.modulation.reset(mask)

    def diagnostics(self):
        with np.errstate(invalid="ignore", divide="ignore"):
            mean = np.where(self.m_count > 0, self.m_sum / self.m_count, np.nan)
        return {"mean_modulation": mean, "weight_norm_output": np.abs(self.gain)}

    def reset_diagnostics(self, mask=None):
        mask = slice(None) if mask is None else mask
        self.m_sum[mask] = 0.0
        self.m_count[mask] = 0.0

    def state_dict(self):
        return {"gain": self.gain.copy()}

    def load_state_dict(self, state):
        self.gain[:] = state["gain"]
