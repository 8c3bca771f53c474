"""novelty-RAAHN (MSc thesis, sec. 2-2): 11 -> 5 tied-weight autoencoder -> 1 Hebbian output
(the novelty-RAAHN arm of the laps and train_eval runs of sec. 2-2-4 and of the crash
experiment of sec. 5-1-2, Figs. 5-2 and 5-3).

The autoencoder (:mod:`hebbrun.agents.autoencoder`, eqs. 2-6 .. 2-11) learns features
x_hat = s(W y) from 20 distinct random samples of the novelty buffer
(:mod:`hebbrun.agents.novelty_buffer`) per tick; the Hebbian output layer learns
u = s(w x_hat) + noise from the features with eq. 2-12 and (by default) the wall-avoidance
modulation. Ablations of that mechanism (off by default): ``agent.encoder_learning: false``
keeps the random initial encoder, ``agent.buffer: fifo`` trains it on the most recent
experiences instead of the most novel. The loop is
:class:`hebbrun.agents.car_learner.CarStructureLearner`; the schema,
:class:`RaahnConfig`, lives with the network in :mod:`hebbrun.agents.hebbian_network`.
"""

from __future__ import annotations

from typing import Any

from hebbrun.agents.base import register_agent
from hebbrun.agents.car_learner import CarStructureLearner
from hebbrun.agents.hebbian_network import RaahnConfig
from hebbrun.core.declarations import EnvDeclaration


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
        counts; 8 bytes each; a FIFO buffer, ``agent.buffer: fifo``, only the experiences)
        and the autoencoder weights, per seed times the batch."""
        capacity, k = int(cfg.buffer_capacity), int(cfg.novelty_neighbours)
        dim, features = env.observation_dim, int(cfg.features)
        per_experience = dim if cfg.buffer == "fifo" else dim + 1 + 2 * (2 * k) + 1
        per_seed = capacity * per_experience + features * dim
        return 8 * per_seed * int(batch_size)


__all__ = ["RaahnConfig", "RaahnLearner"]
