"""What the built-in envs offer a learner (:class:`~hebbrun.agents.base.EnvSpec`).

- ``car_track``: the rangefinders (``n_sensors``, 11), ``controls`` continuous controls in
  [0, 1]; per-tick signals speed, heading and the modulation feeler's wall; the track's
  walls as static data; particular rewards eq. 5-1 (first: ``auto``) and eq. 3-5. The car
  protocols decide episode ends themselves and pass no env reward.
- ``cartpole``: gymnasium's CartPole, 4 state variables, 2 discrete actions, reward 1 per
  step (an episode's return exists), particular reward eqs. 5-5/5-6, the eq. 5-3
  preprocessing of the car structure, a gymnasium factory.
- ``double_pendulum``: the BSc double pendulum on a cart, 6 state variables, 2 discrete
  actions, reward 1 per balanced step, its linearised model (LQR) and a gymnasium factory.
  No eq. 5-3-style preprocessing and no particular reward are defined for it yet.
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
    return EnvSpec(name=str(_get(cfg, "name", "car_track")),
                   observation_dim=int(_get(cfg, "n_sensors", 11)), action="continuous",
                   action_dim=int(_get(cfg, "controls", 1)),
                   signals=frozenset({"speed", "heading", "feeler_wall"}),
                   statics=frozenset({"walls"}), rewards=("distance_speed", "front_distance"))


def _gym_make(gym_id: str):
    import gymnasium as gym

    return gym.make(gym_id)


@register_env_spec("cartpole")
def cartpole_spec(cfg: Any) -> EnvSpec:
    return EnvSpec(name=str(_get(cfg, "name", "cartpole")), observation_dim=4,
                   action="discrete", action_dim=2, rewards=("state_norm",),
                   episode_reward=True, preprocessing=(CARTPOLE_SCALE, CARTPOLE_OFFSET),
                   make_env=partial(_gym_make, str(_get(cfg, "gym_id", "CartPole-v0"))))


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


@register_env_spec("double_pendulum")
def double_pendulum_spec(cfg: Any) -> EnvSpec:
    kwargs = double_pendulum_kwargs(cfg)
    return EnvSpec(name=str(_get(cfg, "name", "double_pendulum")), observation_dim=6,
                   action="discrete", action_dim=2, episode_reward=True,
                   linear_model=partial(_pendulum_linear_model, kwargs),
                   make_env=partial(_pendulum_env, kwargs))
