"""SAC batched over seeds (:class:`~hebbrun.rl.sac.BatchedSAC`) learning online on the car:
the agent ``sac`` (``conf/agent/sac_car.yaml``) behind the learner interface.

Each tick, for every seed at once: the action (uniform random for the first
``learning_starts`` ticks, then a sample of the squashed Gaussian; the mode where learning is
off), the car moves, the transition with the protocol's reward (``Feedback.reward``) goes into
the seed's replay buffer, and every ``train_freq`` ticks ``gradient_steps`` gradient steps
run. A car-protocol episode end is a truncation, never a termination (the car's dynamics never
end), so every target bootstraps (SB3's ``handle_timeout_termination``) and an episode end
changes nothing for SAC. Seeds whose learning is off while their batch-mates learn keep their
parameters and cost no gradient step (``BatchedSAC.update(learning=...)``); their transitions
(off-policy data) still enter their replay buffers.

Randomness from the seeds' counter-based streams, initial parameters from ``rng.keys mod
2**31``: a seed's CSVs do not depend on its batch-mates. The saved state of a seed is its
actor, critics, target critics and entropy coefficient as plain arrays (npz through
:meth:`Learner.dump` / :meth:`Learner.load`), without the replay buffer.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from hebbrun.agents.base import Learner, register_agent
from hebbrun.agents.ppo.learner import action_space, init_seeds
from hebbrun.agents.rl_extra import require_rl_extra
from hebbrun.agents.sac.config import SACConfig, as_sac_config, check_sac_config, hyperparameters
from hebbrun.core.declarations import UNMODULATED, EnvDeclaration, Feedback, LearnerDeclaration
from hebbrun.core.rng import BatchRNG
from hebbrun.modulation.base import Modulation
from hebbrun.rl.normalize import RunningReturnNormalizer

#: the parts of BatchedSAC.state_dict that are the learned agent (not streams, counters, replay)
SAVED_PREFIXES = ("actor.", "critic.", "critic_target.", "log_ent_coef")


def sac_declaration(env: EnvDeclaration) -> LearnerDeclaration | None:
    """Online on an env a protocol drives tick by tick with continuous controls (the car);
    None elsewhere (SAC here has no training-loop mode and no discrete actions)."""
    if env.action != "continuous":
        return None
    return LearnerDeclaration(observation_dims=None, action="continuous", action_dims=None,
                              learns="online", modulations=(UNMODULATED,),
                              env_features=("episode_reward", "action_bounds"),
                              uses_reward=True, role="learns from the protocol's reward")


def replay_bytes(cfg: SACConfig, env: EnvDeclaration, batch_size: int) -> int:
    """Bytes of the replay buffers of ``batch_size`` seeds (float32 observations twice,
    actions, reward, done)."""
    per_slot = 4 * (2 * env.observation_dim + env.action_dim + 2)
    return int(batch_size) * int(cfg.buffer_size) * per_slot


@register_agent
class BatchedSACLearner(Learner):
    """B seeds of SAC as one :class:`~hebbrun.rl.sac.BatchedSAC` (see the module docstring).
    It takes no modulation."""

    name = "sac"
    config_class = SACConfig
    has_frozen_policy = True

    @classmethod
    def declaration(cls, cfg: Any, env: EnvDeclaration) -> LearnerDeclaration | None:
        return sac_declaration(env)

    @classmethod
    def check(cls, cfg: Any, env: EnvDeclaration, where: str) -> None:
        require_rl_extra(where, as_sac_config(cfg).name)
        check_sac_config(as_sac_config(cfg), where)

    @classmethod
    def planned_bytes(cls, cfg: Any, env: EnvDeclaration, batch_size: int) -> int:
        return replay_bytes(as_sac_config(cfg), env, batch_size)

    def __init__(self, cfg: Any, modulation: Modulation, env: EnvDeclaration, batch_size: int,
                 rng: BatchRNG) -> None:
        import torch

        from hebbrun.rl.sac import BatchedSAC

        self.cfg = cfg = as_sac_config(cfg)
        torch.set_num_threads(cfg.threads)
        self.env = env
        self.batch_size = B = int(batch_size)
        self.diverged = np.zeros(B, dtype=bool)
        self.agent = BatchedSAC(env.observation_dim, action_space(env), hyperparameters(cfg),
                                rng, init_seeds(rng))
        #: agent.normalize_reward: the running return statistics the sampled rewards are
        #: scaled with (the replay keeps the raw rewards, as SB3 with VecNormalize)
        self.reward_norm = (RunningReturnNormalizer(B, 1, cfg.gamma, cfg.clip_reward)
                            if cfg.normalize_reward else None)
        self.agent.reward_scale = self.reward_norm.normalize if self.reward_norm else None
        self._pending: tuple[np.ndarray, np.ndarray] | None = None

    def act(self, observation: np.ndarray, learning: np.ndarray) -> np.ndarray:
        """Every seed's controls: its policy's sample where ``learning`` (kept for the
        replay), its mode elsewhere."""
        agent = self.agent
        obs = np.asarray(observation, dtype=np.float32).reshape(self.batch_size, 1, -1)
        learning = np.asarray(learning, dtype=bool)
        if not learning.any():
            self._pending = None
            return agent.env_actions(agent.act(obs, deterministic=True))[:, 0]
        actions = agent.act(obs)
        if not learning.all():
            modes = agent.act(obs, deterministic=True)
            actions[~learning] = modes[~learning]
        self._pending = (obs, actions)
        return agent.env_actions(actions)[:, 0]

    def observe(self, feedback: Feedback, learning: np.ndarray) -> None:
        """Store every seed's transition (lockstep) and train when due; seeds not learning
        now keep their parameters."""
        if self._pending is None:
            return
        if feedback.reward is None:
            raise RuntimeError("sac learns online from Feedback.reward; the protocol passed none")
        obs, actions = self._pending
        agent = self.agent
        B = self.batch_size
        next_obs = np.asarray(feedback.after.observation, dtype=np.float32).reshape(B, 1, -1)
        rewards = np.asarray(feedback.reward, dtype=np.float32).reshape(B, 1)
        if self.reward_norm is not None:
            self.reward_norm.update(rewards, mask=learning)
        agent.store(obs, actions, rewards, next_obs, np.zeros((B, 1), dtype=bool))
        self._pending = None
        if agent.update_due:
            agent.update(learning=learning)

    def end_episode(self, mask: np.ndarray | None = None) -> None:
        """The masked seeds' running returns restart (VecNormalize at an episode end)."""
        if self.reward_norm is not None:
            self.reward_norm.reset(np.ones(self.batch_size, dtype=bool) if mask is None
                                   else np.asarray(mask, dtype=bool))

    def policy(self, index: int, deterministic: bool = True) -> Callable[[np.ndarray], np.ndarray]:
        return self.agent.policy(int(index))

    def frozen_policy(self) -> Callable[[np.ndarray], np.ndarray]:
        """Every seed's deterministic policy, batched (:meth:`Learner.frozen_policy`):
        ``tanh(mean)`` of copies of the actor's layers, rescaled to the action box."""
        import torch

        from hebbrun.rl.batched_nets import BackpropMLP

        agent, B = self.agent, self.batch_size
        net, A = agent.actor_net, agent.action_dim
        # the actor's layers (copies of the seeds' rows), run as BatchedSAC.policy runs them
        snapshot = BackpropMLP([w[:B].clone() for w in net._weights],
                               [b[:B, 0].clone() for b in net._biases], agent.hp.activation)

        def act(observations: np.ndarray) -> np.ndarray:
            obs = np.ascontiguousarray(observations, dtype=np.float32).reshape(B, 1, -1)
            with torch.no_grad():
                mean = snapshot.forward(torch.from_numpy(obs), train=False)[:, 0, :A]
            return agent.env_actions(torch.tanh(mean).numpy())

        return act

    def state_dict(self) -> dict[str, np.ndarray]:
        """Every seed's actor, critics, targets and entropy coefficient (seed axis first)."""
        return {key: value for key, value in self.agent.state_dict(include_replay=False).items()
                if key.startswith(SAVED_PREFIXES)}

    def load_state_dict(self, state: Mapping[str, np.ndarray]) -> None:
        full = self.agent.state_dict(include_replay=False)
        for key, value in state.items():
            full[key] = np.asarray(value)
        self.agent.load_state_dict(full)
