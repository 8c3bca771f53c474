"""A plugin env: gymnasium's Acrobot-v1 as a hebbrun env, in this one file plus
``conf/env/acrobot.yaml`` (loaded with ``HEBBRUN_PLUGINS=plugins.acrobot`` and ``-cd
tests/plugins/conf``); no edit anywhere else.

Acrobot: two links hanging from a pivot, 6 observations (cos/sin of both joint angles, both
angular velocities), 3 discrete torques (-1, 0, +1 on the middle joint), reward -1 per step
until the tip swings above the bar (termination) or 500 steps pass (truncation). The schema
below is what the YAML selects; the declaration is what protocols and learners read: the
env's own per-step reward and episodes it ends itself (so ``cartpole_solve`` and
``evaluate`` drive it), a vector env through ``gymnasium.make_vec``, a solve threshold (the
return gymnasium registers as solved, -100). Its start state cannot be set, so
``angle_sweep`` refuses it; it is no tick simulation, so the car protocols refuse it.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import partial
from typing import Any

from hebbrun.core.config import register_schema
from hebbrun.core.declarations import (
    EPISODIC,
    STEP_REWARD,
    EnvDeclaration,
    config_value,
    register_env_declaration,
)
from hebbrun.envs.vector import gym_env, gym_horizon, gym_vector_env


@register_schema("env", "acrobot")
@dataclass
class AcrobotConfig:
    """Schema of ``conf/env/acrobot.yaml``."""

    name: str = "acrobot"
    #: the gymnasium id
    gym_id: str = "Acrobot-v1"
    #: cartpole_solve's default threshold: the mean return over its window that counts as
    #: solved (gymnasium's reward threshold of Acrobot-v1)
    solve_threshold: float = -100.0


@register_env_declaration("acrobot")
def acrobot_declaration(cfg: Any) -> EnvDeclaration:
    """6 observations, 3 discrete actions, reward -1 per step, episodes it ends itself."""
    gym_id = str(config_value(cfg, "gym_id", AcrobotConfig.gym_id))
    return EnvDeclaration(
        name=str(config_value(cfg, "name", "acrobot")), observation_dim=6, action="discrete",
        action_dim=3, episode_reward=True, capabilities=frozenset({STEP_REWARD, EPISODIC}),
        make_env=partial(gym_env, gym_id), make_vector_env=partial(gym_vector_env, gym_id),
        horizon=gym_horizon(gym_id),
        solve_threshold=float(config_value(cfg, "solve_threshold", AcrobotConfig.solve_threshold)))
