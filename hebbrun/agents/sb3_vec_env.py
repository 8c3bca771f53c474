"""stable-baselines3 vector-env adapter of the batched numpy double pendulum.

:func:`double_pendulum_vec_env` exposes a
:class:`~hebbrun.envs.double_pendulum.DoublePendulumBatch` as an SB3 ``VecEnv`` (PPO's
training env when ``agent.batched_env`` is true). stable-baselines3 is imported on first use,
so that loading the config registry stays cheap.
"""

from __future__ import annotations

from typing import Any

import numpy as np

_VEC_ENV_CLASS = None


def _vec_env_class():
    """The adapter class (built on first use: it subclasses SB3's VecEnv)."""
    global _VEC_ENV_CLASS
    if _VEC_ENV_CLASS is not None:
        return _VEC_ENV_CLASS
    from stable_baselines3.common.vec_env import VecEnv

    class DoublePendulumVecEnv(VecEnv):
        """SB3 VecEnv over a :class:`DoublePendulumBatch` with auto-reset (SB3 semantics:
        ``terminal_observation`` and ``TimeLimit.truncated`` in the infos)."""

        def __init__(self, batch) -> None:
            self.batch = batch
            super().__init__(batch.batch_size, batch.observation_space, batch.action_space)
            self._actions: np.ndarray | None = None

        def reset(self):
            if self._seeds[0] is not None:
                self.batch.seed(self._seeds[0])
            self._reset_seeds()
            self._reset_options()
            return self.batch.reset()

        def step_async(self, actions: np.ndarray) -> None:
            self._actions = np.asarray(actions)

        def step_wait(self):
            obs, rewards, terminated, truncated = self.batch.step(self._actions)
            dones = terminated | truncated
            infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
            if dones.any():
                for i in np.flatnonzero(dones):
                    infos[i]["terminal_observation"] = obs[i].copy()
                    infos[i]["TimeLimit.truncated"] = bool(truncated[i])
                self.batch.reset_where(dones)
                obs = self.batch.observations()
            return obs, rewards.astype(np.float32), dones, infos

        def close(self) -> None:
            pass

        def get_attr(self, attr_name, indices=None):
            return [getattr(self.batch.single, attr_name) for _ in self._get_indices(indices)]

        def set_attr(self, attr_name, value, indices=None) -> None:
            setattr(self.batch.single, attr_name, value)

        def env_method(self, method_name, *args, indices=None, **kwargs):
            return [getattr(self.batch.single, method_name)(*args, **kwargs)
                    for _ in self._get_indices(indices)]

        def env_is_wrapped(self, wrapper_class, indices=None):
            return [False for _ in self._get_indices(indices)]

    _VEC_ENV_CLASS = DoublePendulumVecEnv
    return DoublePendulumVecEnv


def double_pendulum_vec_env(batch) -> Any:
    """An SB3 ``VecEnv`` over ``batch`` (a DoublePendulumBatch) with SB3's auto-reset."""
    return _vec_env_class()(batch)
