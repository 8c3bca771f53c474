"""SAC learning online on the car: batched over seeds (the agent ``sac``,
:mod:`~hebbrun.agents.sac.learner`, the algorithm in :mod:`hebbrun.rl.sac`) and
stable-baselines3's, one model per seed (``sac_sb3``, :mod:`~hebbrun.agents.sac.sb3`: the
reference); the schemas in :mod:`~hebbrun.agents.sac.config`."""

from hebbrun.agents.sac.config import SACConfig, SB3SACConfig
from hebbrun.agents.sac.learner import BatchedSACLearner
from hebbrun.agents.sac.sb3 import SB3SACLearner

__all__ = ["BatchedSACLearner", "SACConfig", "SB3SACConfig", "SB3SACLearner"]
