"""No modulation: m = 0 on every tick, so the Hebbian layer learns nothing: with eq. 2-12's
weight noise on every learning tick (the default) it only random-walks, with
``agent.noise_when_unmodulated: false`` it never changes. The autoencoder and the novelty
buffer still learn: a control arm for ablations."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hebbrun.core.declarations import UNMODULATED
from hebbrun.modulation.base import Credit, Modulation, register_modulation


@dataclass
class NoModulationConfig:
    """Schema of ``conf/modulation/none.yaml``."""

    name: str = "none"


@register_modulation
class NoModulation(Modulation):
    """m = 0 for every seed on every tick, the current sample 'due' (it learns nothing)."""

    name = "none"
    config_class = NoModulationConfig
    kind = UNMODULATED

    def step(self, pre: np.ndarray, post: np.ndarray, feedback) -> Credit:
        return self._zeros, pre, post, self._everyone
