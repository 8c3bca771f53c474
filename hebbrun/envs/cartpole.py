"""gymnasium's CartPole, used as is (MSc 4-3, 5-2): the env entry of ``conf/env/cartpole.yaml``.

The thesis uses ``CartPole-v0``: episodes end when the pole leaves +-12 degrees (the thesis
footnote says 15, gym's code says 12) or the cart leaves +-2.4, or after 200 steps; reward 1
per step. The eq. 5-3 preprocessing is declared here (the car structure applies it).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import partial
from typing import Any

import numpy as np

from hebbrun.core.config import CrossFieldRule, register_schema
from hebbrun.core.declarations import (
    EPISODIC,
    STEP_REWARD,
    EnvDeclaration,
    config_value,
    register_env_declaration,
)
from hebbrun.envs.vector import gym_env, gym_horizon, gym_vector_env


@register_schema("env", "cartpole")
@dataclass
class CartPoleConfig:
    """Schema of ``conf/env/cartpole.yaml``."""

    name: str = "cartpole"
    #: gymnasium id (CartPole-v1: 500 steps)
    gym_id: str = "CartPole-v0"
    #: cartpole_solve's default threshold: the mean return over its window that counts as
    #: solved (gym's definition, MSc 5-2: 195)
    solve_threshold: float = 195.0

    #: checked with the schema (hebbrun.core.config.check_cross_fields), before any run
    CROSS_FIELD_RULES = (CrossFieldRule(("gym_id",), lambda values, prefix: _gym_id_problem(
        values["gym_id"], f"{prefix}gym_id")),)


def _gym_id_problem(gym_id: str, where: str) -> str | None:
    """The one-line problem of a gymnasium id that names no registered env, or None."""
    import gymnasium

    try:
        gymnasium.spec(str(gym_id))
    except (gymnasium.error.Error, ImportError, ValueError) as err:
        first = str(err).splitlines()[0] if str(err) else type(err).__name__
        return f"{where}: {first}"
    return None


#: eq. 5-3 preprocessing of the cart-pole state (scale, offset)
CARTPOLE_SCALE = np.array([1.0, 1.0 / 4.0, 2.0, 1.0 / 6.0])
CARTPOLE_OFFSET = np.array([0.5, 0.5, 0.25, 0.5])


def preprocess_cartpole(state: np.ndarray) -> np.ndarray:
    """Eq. 5-3: x_p = (1, 1/4, 2, 1/6) (.) x + (0.5, 0.5, 0.25, 0.5), shape (B, 4)."""
    return state * CARTPOLE_SCALE[None, :] + CARTPOLE_OFFSET[None, :]


def cartpole_linear_model(gym_id: str = "CartPole-v0") -> tuple[np.ndarray, np.ndarray, float]:
    """(A, B, tau) of gymnasium's CartPole linearised about the upright rest state.

    gymnasium's equations (Florian 2007, as in ``CartPoleEnv.step``), with M = cart + pole
    mass, m the pole mass, l the half-length, F the force: theta'' = (g sin(theta) -
    cos(theta) (F + m l theta'^2 sin(theta)) / M) / (l (4/3 - m cos^2(theta) / M)) and
    x'' = (F + m l theta'^2 sin(theta)) / M - m l theta'' cos(theta) / M. At theta = theta' = 0,
    with d = l (4/3 - m / M): theta'' = (g theta - F / M) / d, x'' = F / M - (m l / M) theta''.
    State (x, x', theta, theta'); the constants are read from the env itself.
    """
    env = gym_env(gym_id).unwrapped
    big_m, m, half_length = float(env.total_mass), float(env.masspole), float(env.length)
    d = half_length * (4.0 / 3.0 - m / big_m)
    theta_theta, theta_force = float(env.gravity) / d, -1.0 / (big_m * d)
    ratio = m * half_length / big_m
    a = np.array([[0.0, 1.0, 0.0, 0.0],
                  [0.0, 0.0, -ratio * theta_theta, 0.0],
                  [0.0, 0.0, 0.0, 1.0],
                  [0.0, 0.0, theta_theta, 0.0]])
    b = np.array([[0.0], [1.0 / big_m - ratio * theta_force], [0.0], [theta_force]])
    tau = float(env.tau)
    env.close()
    return a, b, tau


@register_env_declaration("cartpole")
def cartpole_declaration(cfg: Any) -> EnvDeclaration:
    """What cart-pole offers a learner: 4 state variables, 2 discrete actions, reward 1 per
    step (capability ``step_reward``: an episode's return exists, at most the id's step
    limit: ``step_reward_range``), episodes it ends itself
    (``episodic``: the pole falls, the cart leaves, the id's step limit), particular reward
    eqs. 5-5/5-6, the eq. 5-3 preprocessing of the car structure, its linearised model (LQR:
    a ceiling), gymnasium factories (one env; B copies through ``gymnasium.make_vec``) and
    its solve threshold (``env.solve_threshold``, 195)."""
    gym_id = str(config_value(cfg, "gym_id", CartPoleConfig.gym_id))
    return EnvDeclaration(name=str(config_value(cfg, "name", "cartpole")), observation_dim=4,
                          action="discrete", action_dim=2, rewards=("state_norm",),
                          episode_reward=True, preprocessing=(CARTPOLE_SCALE, CARTPOLE_OFFSET),
                          linear_model=partial(cartpole_linear_model, gym_id),
                          make_env=partial(gym_env, gym_id),
                          capabilities=frozenset({STEP_REWARD, EPISODIC}),
                          make_vector_env=partial(gym_vector_env, gym_id),
                          horizon=gym_horizon(gym_id), step_reward_range=(1.0, 1.0),
                          solve_threshold=float(config_value(cfg, "solve_threshold",
                                                             CartPoleConfig.solve_threshold)))
