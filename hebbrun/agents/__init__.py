"""Agents behind one learner interface (:mod:`hebbrun.agents.base`): the Hebbian car
structure (hebbian, raahn, global_reward; on the car track and on cart-pole), the sign network
(sign_net), the PPO, SAC and LQR baselines (batched over seeds, and their
stable-baselines3 references), and the non-learning random and constant-action policies.

Importing this package registers every agent (with its config schema). Protocols build
learners and check pairings with :mod:`hebbrun.engine.assembly`.
"""

from hebbrun.agents.base import AGENTS, Learner, learner_class, register_agent
from hebbrun.agents.baselines import ConstantActionLearner, RandomActionLearner
from hebbrun.agents.car_learner import CarStructureLearner
from hebbrun.agents.global_reward import GlobalRewardAgentConfig, GlobalRewardLearner
from hebbrun.agents.hebbian import HebbianConfig, HebbianLearner
from hebbrun.agents.hebbian_network import HebbianNetwork, LearnerDiagnostics
from hebbrun.agents.lqr import LQRConfig, LQRLearner
from hebbrun.agents.novelty_buffer import BatchNoveltyBuffer, NoveltyBuffer
from hebbrun.agents.ppo import BatchedPPOConfig, BatchedPPOLearner
from hebbrun.agents.ppo_sb3 import PPOConfig, PPOLearner
from hebbrun.agents.raahn import RaahnConfig, RaahnLearner
from hebbrun.agents.sac import BatchedSACLearner, SACConfig, SB3SACConfig, SB3SACLearner
from hebbrun.agents.sign_net import SignNetConfig, SignNetLearner

__all__ = [
    "AGENTS", "BatchNoveltyBuffer", "BatchedPPOConfig", "BatchedPPOLearner",
    "CarStructureLearner", "ConstantActionLearner", "GlobalRewardAgentConfig",
    "GlobalRewardLearner", "HebbianConfig", "HebbianLearner", "HebbianNetwork", "LQRConfig",
    "LQRLearner", "Learner", "LearnerDiagnostics", "NoveltyBuffer", "PPOConfig", "PPOLearner",
    "RaahnConfig", "RaahnLearner", "RandomActionLearner", "SACConfig", "SB3SACConfig",
    "SB3SACLearner", "BatchedSACLearner", "SignNetConfig", "SignNetLearner", "learner_class",
    "register_agent",
]
