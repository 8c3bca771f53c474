"""The pure Hebbian car agent: 11 rangefinders -> 1 logistic steering output (MSc thesis,
sec. 2-2-1; the Hebbian arm of the laps and train_eval runs of sec. 2-2-4 and of the crash
experiment of sec. 5-1-2, Figs. 5-2 and 5-3).

u_k = s(w y_k) + U(-0.1, 0.1) (eq. 2-3 with output noise), learned with the modulated
Hebbian rule of eq. 2-12 (postsynaptic normalisation 2u - 1, weight noise, cap +-10). On a
discrete-action env (cart-pole) the same 1-output network acts on the eq. 5-3 preprocessed
state (sec. 5-2). The loop is :class:`hebbrun.agents.car_learner.CarStructureLearner`;
its schema, :class:`HebbianConfig` (shared by all car agents), lives with the network it
configures in :mod:`hebbrun.agents.hebbian_network`; this module registers the agent.
"""

from __future__ import annotations

from hebbrun.agents.base import register_agent
from hebbrun.agents.car_learner import CarStructureLearner
from hebbrun.agents.hebbian_network import HebbianConfig


@register_agent
class HebbianLearner(CarStructureLearner):
    """``agent: hebbian``: 11 -> 1 on the car, 4 -> 1 on cart-pole (eq. 5-3)."""

    name = "hebbian"
    config_class = HebbianConfig


__all__ = ["HebbianConfig", "HebbianLearner"]
