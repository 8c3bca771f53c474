"""The pure Hebbian car agent: 11 rangefinders -> 1 logistic steering output (DESIGN 3).

u_k = s(w y_k) + U(-0.1, 0.1) (eq. 2-3 with output noise), learned with the modulated
Hebbian rule of eq. 2-12 (postsynaptic normalisation 2u - 1, weight noise, cap +-10). On a
discrete-action env (cart-pole) the same 1-output network acts on the eq. 5-3 preprocessed
state (thesis 5-2). The loop is :class:`hebbrun.agents.car_learner.CarStructureLearner`;
this module holds the config schema shared by all car agents and registers the agent.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from hebbrun.agents.base import register_agent
from hebbrun.agents.car_learner import CarStructureLearner
from hebbrun.core.config import bounded


@dataclass
class HebbianConfig:
    """Schema of ``conf/agent/hebbian.yaml`` (thesis / RAAHN defaults)."""

    name: str = "hebbian"
    #: eta of eq. 2-12
    learning_rate: float = bounded(1.0, min=0.0)
    #: output noise U(-a, a) added to every output (after the logistic)
    output_noise: float = bounded(0.1, min=0.0)
    #: keep the output noise when learning is off (evaluation)
    eval_output_noise: bool = True
    #: weight noise xi ~ U(-a, a) per weight of each Hebbian step (eq. 2-12)
    weight_noise: float = bounded(0.1, min=0.0)
    #: add xi on every learning tick, also when m = 0 or no sample is due (eq. 2-12 and the
    #: thesis code); false: no update at all when m = 0 (hebbrun before issue 13)
    noise_when_unmodulated: bool = True
    #: weights are capped at +-weight_cap
    weight_cap: float = bounded(10.0, above=0.0)
    #: initial weights: uniform = U(+-sqrt(6/(n_in+n_out))) (net3.py), normal = N(0,1) (Alg. 1)
    init: Literal["uniform", "normal"] = "uniform"


@register_agent
class HebbianLearner(CarStructureLearner):
    """``agent: hebbian``: 11 -> 1 on the car, 4 -> 1 on cart-pole (eq. 5-3)."""

    name = "hebbian"
    config_class = HebbianConfig
