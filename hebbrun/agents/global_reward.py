"""The global-reward car agent (thesis Algorithm 2, 5-1): raahn's structure with two outputs,
steering and acceleration (env ``controls=2``), usually paired with the global-reward
modulation (:mod:`hebbrun.modulation.global_reward`, eqs. 3-1 .. 3-6, 5-1). Both outputs
learn from the same scalar modulation. The loop is
:class:`hebbrun.agents.car_learner.CarStructureLearner`.
"""

from __future__ import annotations

from dataclasses import dataclass

from hebbrun.agents.base import register_agent
from hebbrun.agents.raahn import RaahnConfig, RaahnLearner


@dataclass
class GlobalRewardAgentConfig(RaahnConfig):
    """Schema of ``conf/agent/global_reward.yaml`` (same keys as raahn)."""

    name: str = "global_reward"


@register_agent
class GlobalRewardLearner(RaahnLearner):
    """``agent: global_reward``: 11 -> 5 -> 2 (steering, acceleration); car only."""

    name = "global_reward"
    config_class = GlobalRewardAgentConfig
    n_outputs = 2
    role = "steers and accelerates (2 outputs)"
