"""What the double pendulum declares to protocols and learners (:class:`EnvDeclaration`)."""

from __future__ import annotations

from functools import partial
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode

from hebbrun.core.declarations import (
    EPISODIC,
    NATIVE_BATCH,
    SETTABLE_START,
    STEP_REWARD,
    EnvDeclaration,
    config_value,
    register_env_declaration,
)
from hebbrun.envs.double_pendulum.config import (
    DoublePendulumConfig,
    as_pendulum_config,
    pendulum_preprocessing,
)
from hebbrun.envs.double_pendulum.dynamics import DoublePendulumDynamics
from hebbrun.envs.double_pendulum.env import DoublePendulumCartEnv
from hebbrun.envs.double_pendulum.vector import DoublePendulumVectorEnv


def _make_env(config: DoublePendulumConfig) -> DoublePendulumCartEnv:
    return DoublePendulumCartEnv(config)


def _make_vector_env(config: DoublePendulumConfig, num_envs: int, autoreset_mode: Any = None,
                     dtype: Any = np.float32) -> DoublePendulumVectorEnv:
    return DoublePendulumVectorEnv(num_envs, config,
                                   autoreset_mode=autoreset_mode or AutoresetMode.DISABLED,
                                   dtype=dtype)


def _linear_model(config: DoublePendulumConfig) -> tuple[np.ndarray, np.ndarray, float]:
    a, b = DoublePendulumDynamics(config).linear_model()
    return a, b, config.tau


@register_env_declaration("double_pendulum")
def double_pendulum_declaration(cfg: Any) -> EnvDeclaration:
    """What the double pendulum offers a learner: 6 state variables, 2 discrete actions,
    reward 1 per balanced step, episodes it ends itself (termination, the ``horizon``), a
    start pair (theta0, phi0) that can be set, its linearised model (LQR), a gymnasium env
    and a natively batched vector env, the particular reward eqs. 5-5/5-6 (6 weights) and an
    eq. 5-3-style preprocessing."""
    config = as_pendulum_config(None if isinstance(cfg, str) else cfg)
    return EnvDeclaration(
        name=str(config_value(cfg, "name", "double_pendulum")), observation_dim=6,
        action="discrete", action_dim=2, rewards=("state_norm",), episode_reward=True,
        preprocessing=pendulum_preprocessing(config.x_threshold, config.angle_threshold_deg),
        linear_model=partial(_linear_model, config), make_env=partial(_make_env, config),
        capabilities=frozenset({SETTABLE_START, STEP_REWARD, EPISODIC, NATIVE_BATCH}),
        make_vector_env=partial(_make_vector_env, config),
        start_keys=("theta0", "phi0"), variant_keys=("theta0", "phi0"),
        label=f"theta0={config.theta0:.2f} phi0={config.phi0:.2f}", horizon=config.horizon,
        step_reward_range=(0.0, 1.0))
