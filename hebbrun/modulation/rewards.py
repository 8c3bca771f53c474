"""Particular reward functions r_k (MSc thesis, eqs. 3-5, 5-1, 5-5/5-6) and their registry.

Batched: each takes (B, ...) arrays and returns (B,) rewards. :data:`PARTICULAR_REWARDS`
maps a ``modulation.reward`` name to a builder ``(GlobalRewardConfig) -> fn(signals)`` and the
Signals entries it reads; an env lists the rewards defined on it (``EnvDeclaration.rewards``),
and a reward may declare further envs it fits (``ParticularReward.fits``). A user's own
reward is one module that calls :func:`register_reward` (loaded through ``HEBBRUN_PLUGINS``;
example: ``tests/plugins/speed_reward.py``).
The eq. 5-1 weights are owned here (:data:`EQ_5_1_DISTANCE_WEIGHT`, :data:`EQ_5_1_SPEED_WEIGHT`,
:func:`eq_5_1_weights`): the global-reward modulation exposes them as options, and the car
protocols measure ``mean_reward`` and the convergence optimum with the same weights.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from hebbrun.core.declarations import config_value

#: eq. 5-1 weight w_d of the front distance d_k = 1 - y_k[5] (MSc thesis, sec. 5-1)
EQ_5_1_DISTANCE_WEIGHT = 1.3
#: eq. 5-1 weight w_s of the speed s_k = |(speed_x, speed_y)|
EQ_5_1_SPEED_WEIGHT = 0.3


def eq_5_1_weights(modulation_cfg: Any = None) -> tuple[float, float]:
    """(w_d, w_s) of eq. 5-1: the validated modulation config's (node or schema instance)
    ``distance_weight`` / ``speed_weight`` when it has them (global_reward), else
    :data:`EQ_5_1_DISTANCE_WEIGHT` and :data:`EQ_5_1_SPEED_WEIGHT` (1.3, 0.3)."""
    return (config_value(modulation_cfg, "distance_weight", EQ_5_1_DISTANCE_WEIGHT),
            config_value(modulation_cfg, "speed_weight", EQ_5_1_SPEED_WEIGHT))


def distance_speed_reward(activations: np.ndarray, speed: np.ndarray, distance_weight: float,
                          speed_weight: float) -> np.ndarray:
    """Eq. 5-1: r_k = w_d d_k + w_s s_k (thesis: 1.3, 0.3) with d_k = 1 - y_k[5] (front
    rangefinder, index 5) and s_k = |(speed_x, speed_y)|. Shapes: (B, 11), (B, 2) -> (B,)."""
    front_distance = 1.0 - activations[:, 5]
    speed_norm = np.sqrt(speed[:, 0] * speed[:, 0] + speed[:, 1] * speed[:, 1])
    return distance_weight * front_distance + speed_weight * speed_norm


def front_distance_reward(activations: np.ndarray) -> np.ndarray:
    """Eq. 3-5: r_k = 1 - y_k(6), the front sensor (index 5 of 11). (B, 11) -> (B,)."""
    return 1.0 - activations[:, 5]


def state_norm_reward(state: np.ndarray, weights) -> np.ndarray:
    """Eqs. 5-5, 5-6: r_k = -||w_r (.) x_k||_2 (distance of the weighted state from x_d = 0;
    see hebbrun.modulation.global_reward on the printed square-root form). (B, n) -> (B,)."""
    weighted = state * np.asarray(weights, dtype=np.float64)[None, :]
    return -np.sqrt((weighted * weighted).sum(axis=1))


RewardFn = Callable[[Any], np.ndarray]


@dataclass(frozen=True)
class ParticularReward:
    """A particular reward: ``build(cfg)`` gives ``fn(signals) -> (B,)`` for the modulation's
    schema instance (:class:`~hebbrun.modulation.global_reward.GlobalRewardConfig`);
    ``signals`` are the Signals entries it reads besides the observation; ``check(cfg, env)``
    returns ``"<key>: <problem>"`` when an option does not fit the env, else None;
    ``fits(env)`` says whether it is defined on an env that does not list it in
    ``EnvDeclaration.rewards`` (None: only on the envs that list it)."""

    build: Callable[[Any], RewardFn]
    signals: tuple[str, ...] = ()
    check: Callable[[Any, Any], str | None] = lambda cfg, env: None
    fits: Callable[[Any], bool] | None = None

    def applies_to(self, name: str, env: Any) -> bool:
        """Whether this reward (registered as ``name``) is defined on ``env`` (a declaration)."""
        return name in env.rewards or (self.fits is not None and bool(self.fits(env)))


def _distance_speed(cfg: Any) -> RewardFn:
    w_d, w_s = cfg.distance_weight, cfg.speed_weight
    return lambda signals: distance_speed_reward(signals.observation, signals.speed, w_d, w_s)


def _front_distance(cfg: Any) -> RewardFn:
    return lambda signals: front_distance_reward(signals.observation)


def _state_norm(cfg: Any) -> RewardFn:
    weights = np.asarray(cfg.state_weights, dtype=np.float64)
    return lambda signals: state_norm_reward(signals.observation, weights)


def _state_norm_check(cfg: Any, env: Any) -> str | None:
    if len(cfg.state_weights) != env.observation_dim:
        return (f"state_weights: needs {env.observation_dim} values (one per state variable "
                f"of env '{env.name}'), got {len(cfg.state_weights)}")
    return None


#: Every particular reward by its ``modulation.reward`` name (:func:`register_reward` adds one).
PARTICULAR_REWARDS: dict[str, ParticularReward] = {}


def register_reward(name: str, reward: ParticularReward) -> ParticularReward:
    """Make ``reward`` selectable as ``modulation.reward=<name>``; returns it.

    Raises:
        ValueError: ``name`` is taken (``auto``, or a reward registered before).
    """
    if name == "auto" or name in PARTICULAR_REWARDS:
        raise ValueError(f"particular reward {name!r} is already defined")
    PARTICULAR_REWARDS[name] = reward
    return reward


register_reward("distance_speed", ParticularReward(_distance_speed, ("speed",)))
register_reward("front_distance", ParticularReward(_front_distance))
register_reward("state_norm", ParticularReward(_state_norm, check=_state_norm_check))
