"""Agents behind one learner interface (:mod:`hebbrun.agents.base`): the Hebbian car
structure (hebbian, raahn, global_reward; on the car track and on cart-pole), the sign network
(sign_net), and the PPO and LQR baselines.

Importing this package registers every agent (with its config schema) and the built-in envs'
specs. Protocols build learners with :func:`build_learner` and check pairings with
:func:`check_pairing`.
"""

from hebbrun.agents.base import (
    AGENTS,
    ENV_SPECS,
    EnvSpec,
    Feedback,
    Learner,
    LearnerSpec,
    Signals,
    build_learner,
    check_learner,
    check_pairing,
    env_spec,
    learner_class,
    register_agent,
    register_env_spec,
)
from hebbrun.agents.car_learner import CarStructureLearner
from hebbrun.agents.global_reward import GlobalRewardAgentConfig, GlobalRewardLearner
from hebbrun.agents.hebbian import HebbianConfig, HebbianLearner
from hebbrun.agents.hebbian_network import HebbianNetwork, LearnerDiagnostics
from hebbrun.agents.lqr import LQRConfig, LQRLearner
from hebbrun.agents.novelty_buffer import BatchNoveltyBuffer, NoveltyBuffer
from hebbrun.agents.ppo import PPOConfig, PPOLearner
from hebbrun.agents.raahn import RaahnConfig, RaahnLearner
from hebbrun.agents.sign_net import SignNetConfig, SignNetLearner

__all__ = [
    "AGENTS", "ENV_SPECS", "BatchNoveltyBuffer", "CarStructureLearner", "EnvSpec", "Feedback",
    "GlobalRewardAgentConfig", "GlobalRewardLearner", "HebbianConfig", "HebbianLearner",
    "HebbianNetwork", "LQRConfig", "LQRLearner", "Learner", "LearnerDiagnostics",
    "LearnerSpec", "NoveltyBuffer", "PPOConfig", "PPOLearner", "RaahnConfig", "RaahnLearner",
    "Signals", "SignNetConfig", "SignNetLearner", "build_learner", "check_learner",
    "check_pairing", "env_spec", "learner_class", "register_agent", "register_env_spec",
]
