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


def int_seed(seed: Any) -> Any:
    """A seed gymnasium's own envs accept: a ``SeedSequence`` becomes a 31-bit int of its
    state; ints, None and lists of them are returned as they are."""
    if isinstance(seed, np.random.SeedSequence):
        return int(seed.generate_state(1, np.uint32)[0] >> 1)
    if isinstance(seed, (list, tuple)):
        return [int_seed(s) for s in seed]
    return seed


def gym_vector_env(gym_id: str, num_envs: int, autoreset_mode: Any = None,
                   dtype: Any = np.float32, **kwargs: Any):
    """``num_envs`` copies of ``gym_id``: ``gymnasium.make_vec`` (a ``SyncVectorEnv`` of
    ``gymnasium.make(gym_id, **kwargs)``) with ``autoreset_mode`` (default DISABLED: the
    caller resets), whose ``reset(seed=...)`` also takes ``SeedSequence`` seeds
    (:func:`int_seed`), as hebbrun's own vector envs do. ``dtype`` is accepted for the
    factory contract: these envs have no state finer than their own observations, which
    they return as they are."""
    import gymnasium as gym
    from gymnasium.vector import AutoresetMode, VectorWrapper

    class SeedSequenceSeeds(VectorWrapper):
        """Passes ``SeedSequence`` seeds to gymnasium's envs as ints."""

        def reset(self, *, seed=None, options=None):
            return self.env.reset(seed=int_seed(seed), options=options)

    mode = autoreset_mode or AutoresetMode.DISABLED
    return SeedSequenceSeeds(gym.make_vec(gym_id, num_envs=int(num_envs),
                                          vectorization_mode="sync",
                                          vector_kwargs={"autoreset_mode": mode}, **kwargs))


def gym_horizon(gym_id: str) -> int | None:
    """The ``max_episode_steps`` gymnasium registers for ``gym_id`` (its truncation)."""
    import gymnasium as gym

    return gym.spec(gym_id).max_episode_steps
