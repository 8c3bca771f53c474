"""novelty-RAAHN (thesis 2-2): 11 -> 5 tied-weight autoencoder -> 1 Hebbian output.

The autoencoder (:mod:`hebbrun.agents.autoencoder`, eqs. 2-6 .. 2-11) learns features
x_hat = s(W y) from 20 distinct random samples of the novelty buffer
(:mod:`hebbrun.agents.novelty_buffer`) per tick; the Hebbian output layer learns
u = s(w x_hat) + noise from the features with eq. 2-12 and (by default) the wall-avoidance
modulation. The loop is :class:`hebbrun.agents.car_learner.CarStructureLearner`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from hebbrun.agents.base import register_agent
from hebbrun.agents.car_learner import CarStructureLearner
from hebbrun.agents.hebbian import HebbianConfig
from hebbrun.core.config import bounded
from hebbrun.core.declarations import EnvDeclaration


@dataclass
class RaahnConfig(HebbianConfig):
    """Schema of ``conf/agent/raahn.yaml``."""

    name: str = "raahn"
    #: autoencoder features (hidden neurons)
    features: int = bounded(5, min=1)
    #: alpha of eq. 2-11
    autoencoder_rate: float = bounded(0.1, min=0.0)
    #: novelty buffer capacity
    buffer_capacity: int = bounded(500, min=1)
    #: k of the novelty score (sum of distances to the k nearest other experiences)
    novelty_neighbours: int = bounded(20, min=1)
    #: distinct buffer samples the autoencoder trains on per tick
    samples_per_tick: int = bounded(20, min=1)


@register_agent
class RaahnLearner(CarStructureLearner):
    """``agent: raahn``: 11 -> 5 -> 1 on the car, 4 -> 5 -> 1 on cart-pole (eq. 5-3)."""

    name = "raahn"
    config_class = RaahnConfig
    feature_layer = True

    @classmethod
    def planned_bytes(cls, cfg: Any, env: EnvDeclaration, batch_size: int) -> int:
        """The novelty buffer's arrays (hebbrun.agents.novelty_buffer.BatchNoveltyBuffer:
        experiences, scores, the k + k nearest-neighbour distances and indices, their
        counts; 8 bytes each) and the autoencoder weights, per seed times the batch."""
        capacity, k = int(cfg.buffer_capacity), int(cfg.novelty_neighbours)
        dim, features = env.observation_dim, int(cfg.features)
        per_seed = capacity * (dim + 1 + 2 * (2 * k) + 1) + features * dim
        return 8 * per_seed * int(batch_size)
