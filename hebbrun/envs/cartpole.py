"""gymnasium's CartPole, used as is (MSc 4-3, 5-2): the env entry of ``conf/env/cartpole.yaml``.

The thesis uses ``CartPole-v0``: episodes end when the pole leaves +-12 degrees (the thesis
footnote says 15, gym's code says 12) or the cart leaves +-2.4, or after 200 steps; reward 1
per step. Preprocessing (eq. 5-3) belongs to the agent, not the env.
"""

from __future__ import annotations

from dataclasses import dataclass

from hebbrun.config import register_schema


@register_schema("env", "cartpole")
@dataclass
class CartPoleConfig:
    """Schema of ``conf/env/cartpole.yaml``."""

    name: str = "cartpole"
    #: gymnasium id (CartPole-v1: 500 steps)
    gym_id: str = "CartPole-v0"
