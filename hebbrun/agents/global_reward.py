"""The global-reward car agent (MSc thesis, Algorithm 2, sec. 5-1): raahn's structure with two
outputs, steering and acceleration (env ``controls=2``), usually paired with the global-reward
modulation (:mod:`hebbrun.modulation.global_reward`, eqs. 3-1 .. 3-6, 5-1). Both outputs
learn from the same scalar modulation. It is the learner of the convergence experiment
(secs. 5-1 and 5-1-1, Fig. 5-1) and the global-reward arm of the crash experiment (sec. 5-1-2,
Figs. 5-2 and 5-3). The loop is
:class:`hebbrun.agents.car_learner.CarStructureLearner`.
"""

from __future__ import annotations

from dataclasses import dataclass

from hebbrun.agents.base import register_agent
from hebbrun.agents.hebbian_network import RaahnConfig
from hebbrun.agents.raahn import RaahnLearner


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
