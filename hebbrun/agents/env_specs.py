"""What the built-in envs offer a learner (:class:`~hebbrun.agents.base.EnvSpec`).

- ``car_track``: the rangefinders (``n_sensors``, 11), ``controls`` continuous controls in
  [0, 1] (the env clips to [-0.1, 1.1]); per-tick signals speed, heading and the modulation
  feeler's wall; the track's walls as static data; particular rewards eq. 5-1 (first:
  ``auto``) and eq. 3-5. The car protocols decide episode ends themselves and pass their own
  per-step reward to learners that read one (:mod:`hebbrun.protocols.car_session`).
- ``cartpole``: gymnasium's CartPole, 4 state variables, 2 discrete actions, reward 1 per
  step (an episode's return exists), particular reward eqs. 5-5/5-6, the eq. 5-3
  preprocessing of the car structure, its linearised model (LQR: a ceiling), a gymnasium
  factory.
- ``double_pendulum``: the BSc double pendulum on a cart, 6 state variables, 2 discrete
  actions, reward 1 per balanced step, its linearised model (LQR), a gymnasium factory, the
  particular reward eqs. 5-5/5-6 (distance of the weighted state from upright, 6 weights) and
  an eq. 5-3-style preprocessing (:func:`pendulum_preprocessing`) for the car structure.
"""

from __future__ import annotations

from functools import partial
from typing import Any

import numpy as np

from hebbrun.agents.base import EnvSpec, _get, register_env_spec

#: eq. 5-3 preprocessing of the cart-pole state (scale, offset)
CARTPOLE_SCALE = np.array([1.0, 1.0 / 4.0, 2.0, 1.0 / 6.0])
CARTPOLE_OFFSET = np.array([0.5, 0.5, 0.25, 0.5])


def preprocess_cartpole(state: np.ndarray) -> np.ndarray:
    """Eq. 5-3: x_p = (1, 1/4, 2, 1/6) (.) x + (0.5, 0.5, 0.25, 0.5), shape (B, 4)."""
    return state * CARTPOLE_SCALE[None, :] + CARTPOLE_OFFSET[None, :]


@register_env_spec("car_track")
def car_track_spec(cfg: Any) -> EnvSpec:
    from hebbrun.envs.car_track import ACTION_HIGH, ACTION_LOW

    return EnvSpec(name=str(_get(cfg, "name", "car_track")),
                   observation_dim=int(_get(cfg, "n_sensors", 11)), action="continuous",
                   action_dim=int(_get(cfg, "controls", 1)),
                   signals=frozenset({"speed", "heading", "feeler_wall"}),
                   statics=frozenset({"walls"}), rewards=("distance_speed", "front_distance"),
                   episode_reward=True, action_bounds=(ACTION_LOW, ACTION_HIGH))


def _gym_make(gym_id: str):
    import gymnasium as gym

    return gym.make(gym_id)


def cartpole_linear_model(gym_id: str = "CartPole-v0") -> tuple[np.ndarray, np.ndarray, float]:
    """(A, B, tau) of gymnasium's CartPole linearised about the upright rest state.

    gymnasium's equations (Florian 2007, as in ``CartPoleEnv.step``), with M = cart + pole
    mass, m the pole mass, l the half-length, F the force: theta'' = (g sin(theta) -
    cos(theta) (F + m l theta'^2 sin(theta)) / M) / (l (4/3 - m cos^2(theta) / M)) and
    x'' = (F + m l theta'^2 sin(theta)) / M - m l theta'' cos(theta) / M. At theta = theta' = 0,
    with d = l (4/3 - m / M): theta'' = (g theta - F / M) / d, x'' = F / M - (m l / M) theta''.
    State (x, x', theta, theta'); the constants are read from the env itself.
    """
    env = _gym_make(gym_id).unwrapped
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


@register_env_spec("cartpole")
def cartpole_spec(cfg: Any) -> EnvSpec:
    gym_id = str(_get(cfg, "gym_id", "CartPole-v0"))
    return EnvSpec(name=str(_get(cfg, "name", "cartpole")), observation_dim=4,
                   action="discrete", action_dim=2, rewards=("state_norm",),
                   episode_reward=True, preprocessing=(CARTPOLE_SCALE, CARTPOLE_OFFSET),
                   linear_model=partial(cartpole_linear_model, gym_id),
                   make_env=partial(_gym_make, gym_id))


def double_pendulum_kwargs(cfg: Any) -> dict[str, Any]:
    """The DoublePendulumCartEnv / DoublePendulumBatch keyword arguments of an env config."""
    from omegaconf import OmegaConf

    kwargs = (OmegaConf.to_container(cfg, resolve=True) if OmegaConf.is_config(cfg)
              else dict(cfg))
    kwargs.pop("name", None)
    kwargs.pop("id", None)
    return kwargs


def _pendulum_env(kwargs: dict[str, Any]):
    from hebbrun.envs.double_pendulum import DoublePendulumCartEnv

    return DoublePendulumCartEnv(**kwargs)


def _pendulum_linear_model(kwargs: dict[str, Any]) -> tuple[np.ndarray, np.ndarray, float]:
    env = _pendulum_env(kwargs)
    a, b = env.model.linear_model()
    return a, b, float(env.tau)


#: half-ranges of the velocities (x', theta', phi') in the pendulum's preprocessing: the 99th
#: percentile of |v| over the states visited before termination, random actions, 2,000
#: episodes from each of the start pairs (0, 0), (0.05, 0.05), (0.15, 0.15), (0.15, 0)
#: (1.04-1.27 m/s, 2.42-3.23 rad/s, 1.28-2.70 rad/s; docs/versus.md)
PENDULUM_VELOCITY_RANGES = (1.25, 3.2, 2.5)


def pendulum_preprocessing(x_threshold: float = 2.4,
                           angle_threshold_deg: float = 12.0) -> tuple[np.ndarray, np.ndarray]:
    """(scale, offset) of the eq. 5-3-style map x_p = scale (.) x + offset of the pendulum
    state (x, x', theta, theta', phi, phi') into about [0, 1]: each variable v with half-range
    h maps to v / (2h) + 1/2, so -h -> 0 and +h -> 1. The positions' half-ranges are the
    termination limits (|x| <= x_threshold, |theta|, |phi| <= angle_threshold): inside an
    episode they stay in [0, 1] exactly; the velocities, which no limit bounds, use
    :data:`PENDULUM_VELOCITY_RANGES` (about 99 % of the visited states inside [0, 1]).
    """
    angle = np.radians(float(angle_threshold_deg))
    v_x, v_theta, v_phi = PENDULUM_VELOCITY_RANGES
    half = np.array([float(x_threshold), v_x, angle, v_theta, angle, v_phi])
    return 1.0 / (2.0 * half), np.full(6, 0.5)


@register_env_spec("double_pendulum")
def double_pendulum_spec(cfg: Any) -> EnvSpec:
    kwargs = double_pendulum_kwargs(cfg)
    preprocessing = pendulum_preprocessing(float(kwargs.get("x_threshold", 2.4)),
                                           float(kwargs.get("angle_threshold_deg", 12.0)))
    return EnvSpec(name=str(_get(cfg, "name", "double_pendulum")), observation_dim=6,
                   action="discrete", action_dim=2, rewards=("state_norm",),
                   episode_reward=True, preprocessing=preprocessing,
                   linear_model=partial(_pendulum_linear_model, kwargs),
                   make_env=partial(_pendulum_env, kwargs))
