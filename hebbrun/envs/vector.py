"""Gymnasium envs by id as hebbrun vector envs: the factories an env declaration hands out
(``EnvDeclaration.make_env`` / ``make_vector_env``) for an env that gymnasium registers, such
as cart-pole or a plugin's env. ``gymnasium.make_vec`` builds a ``SyncVectorEnv`` of single
envs (gymnasium's own wrappers included: the TimeLimit of the id's ``max_episode_steps``).
"""

from __future__ import annotations

from typing import Any

import numpy as np


def gym_env(gym_id: str, **kwargs: Any):
    """``gymnasium.make(gym_id, **kwargs)``."""
    import gymnasium as gym

    return gym.make(gym_id, **kwargs)


def gym_vector_env(gym_id: str, num_envs: int, autoreset_mode: Any = None,
                   dtype: Any = np.float32, **kwargs: Any):
    """``num_envs`` copies of ``gym_id`` as a ``SyncVectorEnv`` with ``autoreset_mode``
    (default DISABLED: the caller resets). ``dtype`` is accepted for the factory contract:
    these envs have no state finer than their own observations, which they return as is."""
    import gymnasium as gym
    from gymnasium.vector import AutoresetMode

    mode = autoreset_mode or AutoresetMode.DISABLED
    return gym.make_vec(gym_id, num_envs=int(num_envs), vectorization_mode="sync",
                        vector_kwargs={"autoreset_mode": mode}, **kwargs)


def gym_horizon(gym_id: str) -> int | None:
    """The ``max_episode_steps`` gymnasium registers for ``gym_id`` (its truncation)."""
    import gymnasium as gym

    return gym.spec(gym_id).max_episode_steps
