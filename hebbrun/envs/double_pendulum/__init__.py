"""Inverted double pendulum on a cart (``hebbrun/DoublePendulumCart-v0``), after BSc Table 4.

The package: :mod:`~hebbrun.envs.double_pendulum.config` (the schema
``conf/env/double_pendulum.yaml`` selects: every physical parameter and its default),
:mod:`~hebbrun.envs.double_pendulum.declaration` (what the env declares to protocols and
learners), :mod:`~hebbrun.envs.double_pendulum.dynamics` (the Lagrangian model and
its one integration formula), :mod:`~hebbrun.envs.double_pendulum.env` (the one-cart
gymnasium env, whose docstring has the observation/action tables) and
:mod:`~hebbrun.envs.double_pendulum.vector` (B carts as a gymnasium ``VectorEnv``, its
``vector_entry_point``).
"""

from hebbrun.envs.double_pendulum.config import (
    ENV_ID,
    PENDULUM_VELOCITY_RANGES,
    DoublePendulumConfig,
    pendulum_config,
    pendulum_preprocessing,
)
from hebbrun.envs.double_pendulum.declaration import double_pendulum_declaration
from hebbrun.envs.double_pendulum.dynamics import INTEGRATORS, DoublePendulumDynamics, integrate
from hebbrun.envs.double_pendulum.env import DoublePendulumCartEnv, render_frame
from hebbrun.envs.double_pendulum.vector import DoublePendulumVectorEnv

__all__ = [
    "ENV_ID", "INTEGRATORS", "PENDULUM_VELOCITY_RANGES", "DoublePendulumCartEnv",
    "DoublePendulumConfig", "DoublePendulumDynamics", "DoublePendulumVectorEnv",
    "double_pendulum_declaration", "integrate", "pendulum_config", "pendulum_preprocessing",
    "render_frame",
]
