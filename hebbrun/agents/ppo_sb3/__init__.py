"""PPO baseline on stable-baselines3 (the agent ``ppo_sb3``; ``conf/agent/ppo_sb3.yaml``,
``ppo_seed.yaml``, ``ppo_car_sb3.yaml``).

The package: :mod:`~hebbrun.agents.ppo_sb3.config` (schema, SB3 model), :mod:`~.trainer` (the
training-loop mode), :mod:`~.online` (the online mode: SB3's update driven by a protocol's
ticks), :mod:`~.vec_env` (the training vector env) and :mod:`~.learner` (:class:`PPOLearner`,
the learner interface over both modes). stable-baselines3 and torch are imported lazily, so
that loading the config registry stays cheap.
"""

from hebbrun.agents.ppo_sb3.config import PPOConfig, as_ppo_config, check_sb3_kwargs, make_model
from hebbrun.agents.ppo_sb3.learner import PPOLearner
from hebbrun.agents.ppo_sb3.trainer import PPOTrainer, evaluate_policy, policy_actor, train_ppo
from hebbrun.agents.ppo_sb3.vec_env import make_vec_env, sb3_vec_env

__all__ = [
    "PPOConfig", "PPOLearner", "PPOTrainer", "as_ppo_config", "check_sb3_kwargs",
    "evaluate_policy", "make_model", "make_vec_env", "policy_actor", "sb3_vec_env", "train_ppo",
]
