"""PPO's training vector env: an env's natively batched gymnasium ``VectorEnv`` behind
stable-baselines3's ``VecEnv`` interface, or SB3's ``DummyVecEnv`` of single envs.

:func:`make_vec_env` picks by what the env declares (``EnvDeclaration.make_vector_env`` and the
capability ``native_batch``, passed in as ``vector_factory``), never by its class.
stable-baselines3 is imported on first use, so that loading the config registry stays cheap.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from hebbrun.agents.ppo_sb3.config import as_ppo_config

if TYPE_CHECKING:  # pragma: no cover
    from stable_baselines3.common.vec_env import VecEnv

EnvFactory = Callable[[], Any]
#: ``(num_envs, autoreset_mode) -> gymnasium.vector.VectorEnv`` (EnvDeclaration.make_vector_env)
VectorFactory = Callable[..., Any]

_VEC_ENV_CLASS = None


def _vec_env_class():
    """The adapter class (built on first use: it subclasses SB3's VecEnv)."""
    global _VEC_ENV_CLASS
    if _VEC_ENV_CLASS is not None:
        return _VEC_ENV_CLASS
    from stable_baselines3.common.vec_env import VecEnv

    class GymnasiumVecEnv(VecEnv):
        """SB3 VecEnv over a gymnasium ``VectorEnv`` in SAME_STEP autoreset mode (SB3's
        semantics: a finished copy is reset within the step, its last observation goes to
        ``infos[i]["terminal_observation"]`` and ``TimeLimit.truncated`` says whether the
        episode was cut by the horizon)."""

        def __init__(self, venv) -> None:
            self.venv = venv
            super().__init__(venv.num_envs, venv.single_observation_space,
                             venv.single_action_space)
            self._actions: np.ndarray | None = None

        def reset(self):
            # SB3's seed(s) sets seeds s, s+1, ...; the vector env takes the first for all
            seed = self._seeds[0]
            self._reset_seeds()
            self._reset_options()
            observations, _ = self.venv.reset(seed=seed)
            return observations

        def step_async(self, actions: np.ndarray) -> None:
            self._actions = np.asarray(actions)

        def step_wait(self):
            observations, rewards, terminated, truncated, infos = self.venv.step(self._actions)
            dones = terminated | truncated
            out: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
            for i in np.flatnonzero(dones):
                out[i]["terminal_observation"] = infos["final_obs"][i]
                out[i]["TimeLimit.truncated"] = bool(truncated[i])
            return observations, np.asarray(rewards, dtype=np.float32), dones, out

        def close(self) -> None:
            self.venv.close()

        def get_attr(self, attr_name, indices=None):
            return [getattr(self.venv, attr_name) for _ in self._get_indices(indices)]

        def set_attr(self, attr_name, value, indices=None) -> None:
            setattr(self.venv, attr_name, value)

        def env_method(self, method_name, *args, indices=None, **kwargs):
            return [getattr(self.venv, method_name)(*args, **kwargs)
                    for _ in self._get_indices(indices)]

        def env_is_wrapped(self, wrapper_class, indices=None):
            return [False for _ in self._get_indices(indices)]

    _VEC_ENV_CLASS = GymnasiumVecEnv
    return GymnasiumVecEnv


def sb3_vec_env(venv) -> Any:
    """An SB3 ``VecEnv`` over a gymnasium ``VectorEnv`` built with SAME_STEP autoreset."""
    from gymnasium.vector import AutoresetMode

    if venv.metadata.get("autoreset_mode") != AutoresetMode.SAME_STEP:
        raise ValueError("the vector env must autoreset in SAME_STEP mode for SB3")
    return _vec_env_class()(venv)


def make_vec_env(env_fn: EnvFactory, agent_cfg: Any, seed: int,
                 vector_factory: VectorFactory | None = None) -> VecEnv:
    """The monitored training vector env of ``agent_cfg.n_envs`` copies: the env's native
    vector env (``vector_factory``, given when the env declares ``native_batch``) when
    ``agent.batched_env`` is true, else a DummyVecEnv of ``env_fn()`` copies."""
    from gymnasium.vector import AutoresetMode
    from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor

    cfg = as_ppo_config(agent_cfg)
    if cfg.batched_env and vector_factory is not None:
        venv = sb3_vec_env(vector_factory(cfg.n_envs, AutoresetMode.SAME_STEP))
    else:
        venv = DummyVecEnv([env_fn for _ in range(cfg.n_envs)])
    venv.seed(seed)
    return VecMonitor(venv)
