"""Non-learning reference policies for discrete-action envs: what a learner must beat.

- ``agent: random``: every action uniformly at random, independently per step and seed
  (the floor a learning rule has to rise above: on the double pendulum, how long the rods
  stay up without control);
- ``agent: constant``: always the same action (``agent.action``; on the double pendulum 1 =
  push towards +x), the policy the car structure's thesis wiring falls into when its inputs
  are not centred (docs/model.md, "Bias input and centred inputs").

Both declare ``learns: never``, so protocols only evaluate them (``angle_sweep``: the
evaluation episodes from the same start states as every other agent of the seed;
``cartpole_solve`` likewise).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from hebbrun.agents.base import Learner, register_agent
from hebbrun.core.config import ConfigError, bounded, typed
from hebbrun.core.declarations import UNMODULATED, EnvDeclaration, LearnerDeclaration
from hebbrun.core.rng import BatchRNG
from hebbrun.modulation.base import Modulation


@dataclass
class RandomActionConfig:
    """Schema of ``conf/agent/random.yaml``: no options (every action equally likely)."""

    name: str = "random"


@dataclass
class ConstantActionConfig:
    """Schema of ``conf/agent/constant.yaml``."""

    name: str = "constant"
    #: the action taken at every step (0 .. the env's action count - 1; on the double
    #: pendulum and cart-pole 1 pushes towards +x)
    action: int = bounded(1, min=0)


class _FixedPolicy(Learner):
    """Shared parts of the non-learning baselines: the declaration and no learned state."""

    role: str = ""

    @classmethod
    def declaration(cls, cfg: Any, env: EnvDeclaration) -> LearnerDeclaration | None:
        if env.action != "discrete":
            return None
        return LearnerDeclaration(observation_dims=None, action="discrete", action_dims=None,
                                  learns="never", modulations=(UNMODULATED,), role=cls.role)

    def __init__(self, cfg: Any, modulation: Modulation, env: EnvDeclaration, batch_size: int,
                 rng: BatchRNG) -> None:
        self.batch_size = int(batch_size)
        self.config = typed("agent", cfg)
        self.actions = int(env.action_dim)
        self.rng = rng
        self.diverged = np.zeros(self.batch_size, dtype=bool)

    def state_dict(self) -> dict[str, np.ndarray]:
        """Nothing is learned; the per-seed ``diverged`` flags (always False) stand for it."""
        return {"diverged": self.diverged.copy()}

    def load_state_dict(self, state: Mapping[str, np.ndarray]) -> None:
        self.diverged[:] = np.asarray(state["diverged"], dtype=bool)


@register_agent
class RandomActionLearner(_FixedPolicy):
    """``agent: random``: uniform random actions, a seed's own stream."""

    name = "random"
    config_class = RandomActionConfig
    role = "acts uniformly at random"

    def act(self, observation: np.ndarray, learning: np.ndarray) -> np.ndarray:
        """One uniform draw per seed (the batch's lockstep stream): action floor(u n)."""
        u = self.rng.random()
        return np.minimum((u * self.actions).astype(np.int64), self.actions - 1)

    def policy(self, index: int, deterministic: bool = True) -> Callable[[np.ndarray], np.ndarray]:
        """Random actions for N observations per call, from a stream seeded by seed
        ``index``'s key (the same actions every time the policy is built). It has no
        deterministic form; ``deterministic`` is accepted so that protocols evaluate it as
        they evaluate every other agent."""
        stream = np.random.default_rng(int(self.rng.keys[index]))
        actions = self.actions
        return lambda obs: stream.integers(0, actions, size=np.asarray(obs).shape[0])


@register_agent
class ConstantActionLearner(_FixedPolicy):
    """``agent: constant``: ``agent.action`` at every step."""

    name = "constant"
    config_class = ConstantActionConfig
    role = "always takes the same action"

    @classmethod
    def check(cls, cfg: Any, env: EnvDeclaration, where: str) -> None:
        if int(cfg.action) >= env.action_dim:
            raise ConfigError(f"{where}.action: {cfg.action} is not an action of env "
                              f"'{env.name}' (0 .. {env.action_dim - 1})")

    def act(self, observation: np.ndarray, learning: np.ndarray) -> np.ndarray:
        return np.full(self.batch_size, int(self.config.action), dtype=np.int64)

    def policy(self, index: int, deterministic: bool = True) -> Callable[[np.ndarray], np.ndarray]:
        action = int(self.config.action)
        return lambda obs: np.full(np.asarray(obs).shape[0], action, dtype=np.int64)
