"""PPO batched over seeds (the agents ``ppo`` and ``ppo_car``; ``conf/agent/ppo.yaml``,
``ppo_car.yaml``): :mod:`~hebbrun.agents.ppo.config` (schema), :mod:`~.trainer` (the training
loop of all seeds at once), :mod:`~.learner` (:class:`BatchedPPOLearner`, the learner interface
over the training-loop and the online modes). The algorithm is :mod:`hebbrun.rl.ppo`."""

from hebbrun.agents.ppo.config import BatchedPPOConfig, as_batched_ppo_config
from hebbrun.agents.ppo.learner import BatchedPPOLearner

__all__ = ["BatchedPPOConfig", "BatchedPPOLearner", "as_batched_ppo_config"]
