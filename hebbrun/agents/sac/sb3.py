"""stable-baselines3's SAC learning online on the car, one model per seed: the agent
``sac_sb3`` (``conf/agent/sac_car_sb3.yaml``), the reference of the batched ``sac``.

What SB3's ``learn`` loop does for one env is done here from the protocol's ticks, in its order
(``OffPolicyAlgorithm.collect_rollouts``, ``_sample_action``, ``_store_transition``):

- ``act``: for the first ``learning_starts`` ticks a uniform random action, then a sample of
  the actor's squashed Gaussian (``tanh(mean + std * z)``); the mode (``tanh(mean)``) where
  learning is off; the env gets it rescaled to the action box (``policy.unscale_action``);
- ``observe``: the transition (the scaled action in [-1, 1], the protocol's reward
  ``Feedback.reward``, never done: car episodes are truncations) goes into the model's replay
  buffer; every ``train_freq`` ticks after ``learning_starts``, SB3's ``train()``.

Determinism: the action noise comes from the seeds' counter-based streams (one uniform and
one normal draw per tick for every seed); SB3's ``train()`` samples its replay indices from
numpy's global generator and its actor noise from torch's, so both are seeded before every
training from the seed and the training's index; the initial weights from SB3's seeding of
each model (``rng.keys mod 2**31``). A seed's numbers do not depend on its batch-mates.

The saved state is the policy's parameters (SB3's ``policy.state_dict()`` keys) and the
entropy coefficient, as plain arrays (npz through :meth:`Learner.dump` / :meth:`Learner.load`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import gymnasium as gym
import numpy as np

from hebbrun.agents.base import Learner, register_agent
from hebbrun.agents.ppo.learner import action_space, init_seeds
from hebbrun.agents.rl_extra import require_rl_extra
from hebbrun.agents.sac.config import (
    SB3SACConfig,
    as_sac_config,
    check_sac_config,
    sb3_arguments,
)
from hebbrun.agents.sac.learner import replay_bytes, sac_declaration
from hebbrun.core.declarations import EnvDeclaration, Feedback, LearnerDeclaration
from hebbrun.core.rng import BatchRNG
from hebbrun.modulation.base import Modulation


def _train_seed(seed: int, index: int) -> int:
    """The global-generator seed of training ``index`` of a model seeded ``seed``."""
    return int(np.random.SeedSequence([seed, index]).generate_state(1)[0])


@register_agent
class SB3SACLearner(Learner):
    """B seeds of stable-baselines3's SAC, one model each (see the module docstring)."""

    name = "sac_sb3"
    config_class = SB3SACConfig
    has_frozen_policy = True

    @classmethod
    def declaration(cls, cfg: Any, env: EnvDeclaration) -> LearnerDeclaration | None:
        return sac_declaration(env)

    @classmethod
    def check(cls, cfg: Any, env: EnvDeclaration, where: str) -> None:
        require_rl_extra(where, as_sac_config(cfg, SB3SACConfig).name)
        check_sac_config(as_sac_config(cfg, SB3SACConfig), where)
        if as_sac_config(cfg, SB3SACConfig).normalize_reward:
            from hebbrun.core.config import ConfigError

            raise ConfigError(f"{where}.normalize_reward: not supported by sac_sb3 (the "
                              "batched agent=sac_car has it)")

    @classmethod
    def planned_bytes(cls, cfg: Any, env: EnvDeclaration, batch_size: int) -> int:
        return replay_bytes(as_sac_config(cfg, SB3SACConfig), env, batch_size)

    def __init__(self, cfg: Any, modulation: Modulation, env: EnvDeclaration, batch_size: int,
                 rng: BatchRNG) -> None:
        import torch
        from stable_baselines3 import SAC
        from stable_baselines3.common.logger import Logger
        from stable_baselines3.common.vec_env import DummyVecEnv

        from hebbrun.agents.ppo_sb3.online import ProtocolEnv

        self.cfg = cfg = as_sac_config(cfg, SB3SACConfig)
        torch.set_num_threads(cfg.threads)
        self.env = env
        self.rng = rng
        self.batch_size = B = int(batch_size)
        self.diverged = np.zeros(B, dtype=bool)
        self.action_dim = env.action_dim
        observation = gym.spaces.Box(-np.inf, np.inf, (env.observation_dim,), np.float32)
        space = action_space(env)
        self.seeds = init_seeds(rng)
        self.models = []
        for seed in self.seeds:
            venv = DummyVecEnv([lambda: ProtocolEnv(observation, space)])
            model = SAC("MlpPolicy", venv, seed=seed, device="cpu", verbose=0,
                        **sb3_arguments(cfg))
            model.set_logger(Logger(folder=None, output_formats=[]))
            model.policy.set_training_mode(False)
            self.models.append(model)
        self._pending: list[tuple[np.ndarray, np.ndarray] | None] = [None] * B

    def act(self, observation: np.ndarray, learning: np.ndarray) -> np.ndarray:
        import torch

        learning = np.asarray(learning, dtype=bool)
        A = self.action_dim
        # one lockstep draw of each kind per tick for every seed (counter-based streams)
        uniform = self.rng.random((A,))
        normal = self.rng.normal((A,))
        obs = np.asarray(observation, dtype=np.float32)
        out = np.zeros((self.batch_size, A))
        for b, model in enumerate(self.models):
            obs_b = torch.as_tensor(obs[b:b + 1])
            if learning[b] and model.num_timesteps < model.learning_starts:
                scaled = (2.0 * uniform[b] - 1.0).astype(np.float32)[None]
            else:
                with torch.no_grad():
                    mean, log_std, _ = model.actor.get_action_dist_params(obs_b)
                    if learning[b]:
                        z = torch.as_tensor(normal[b:b + 1], dtype=mean.dtype)
                        scaled = torch.tanh(mean + torch.exp(log_std) * z).numpy()
                    else:
                        scaled = torch.tanh(mean).numpy()
            self._pending[b] = (obs[b:b + 1].copy(), scaled) if learning[b] else None
            out[b] = model.policy.unscale_action(scaled)[0]
        return out

    def observe(self, feedback: Feedback, learning: np.ndarray) -> None:
        import torch

        if feedback.reward is None:
            raise RuntimeError("sac_sb3 learns online from Feedback.reward; the protocol "
                               "passed none")
        after = np.asarray(feedback.after.observation, dtype=np.float32)
        cfg = self.cfg
        for b, model in enumerate(self.models):
            pending = self._pending[b]
            if pending is None:
                continue
            obs, scaled = pending
            model.replay_buffer.add(obs, after[b:b + 1], scaled,
                                    np.array([feedback.reward[b]], dtype=np.float32),
                                    np.array([False]), [{}])
            model.num_timesteps += 1
            self._pending[b] = None
            if (model.num_timesteps % cfg.train_freq == 0
                    and model.num_timesteps > model.learning_starts):
                steps = cfg.gradient_steps if cfg.gradient_steps >= 0 else cfg.train_freq
                index = int(model._n_updates)
                np.random.seed(_train_seed(self.seeds[b], index) % 2**32)
                torch.manual_seed(_train_seed(self.seeds[b], index))
                model.train(gradient_steps=steps, batch_size=model.batch_size)
                model.policy.set_training_mode(False)

    def policy(self, index: int, deterministic: bool = True) -> Callable[[np.ndarray], np.ndarray]:
        model = self.models[int(index)]

        def act(observation: np.ndarray) -> np.ndarray:
            actions, _ = model.predict(np.asarray(observation, dtype=np.float32),
                                       deterministic=True)
            return np.asarray(actions)

        return act

    def frozen_policy(self) -> Callable[[np.ndarray], np.ndarray]:
        """Every seed's deterministic policy (:meth:`Learner.frozen_policy`): ``tanh(mean)``
        of a copy of each model's actor, rescaled to the action box as :meth:`act` does."""
        import copy

        import torch

        actors = [copy.deepcopy(model.actor) for model in self.models]
        policies = [model.policy for model in self.models]  # unscale_action: the box only

        def act(observations: np.ndarray) -> np.ndarray:
            obs = torch.as_tensor(np.asarray(observations, dtype=np.float32))
            out = np.zeros((len(actors), self.action_dim))
            with torch.no_grad():
                for b, actor in enumerate(actors):
                    mean, _, _ = actor.get_action_dist_params(obs[b:b + 1])
                    out[b] = policies[b].unscale_action(torch.tanh(mean).numpy())[0]
            return out

        return act

    def state_dict(self) -> dict[str, np.ndarray]:
        """Every seed's policy parameters (actor, critics, targets) and log entropy
        coefficient, stacked."""
        states = []
        for model in self.models:
            state = {key: value.detach().cpu().numpy()
                     for key, value in model.policy.state_dict().items()}
            if model.log_ent_coef is not None:
                state["log_ent_coef"] = model.log_ent_coef.detach().cpu().numpy()
            states.append(state)
        return {key: np.stack([state[key] for state in states]) for key in states[0]}

    def load_state_dict(self, state: Mapping[str, np.ndarray]) -> None:
        import torch

        for b, model in enumerate(self.models):
            model.policy.load_state_dict({key: torch.as_tensor(np.asarray(value)[b])
                                          for key, value in state.items()
                                          if key != "log_ent_coef"})
            if "log_ent_coef" in state and model.log_ent_coef is not None:
                with torch.no_grad():
                    model.log_ent_coef.copy_(torch.as_tensor(np.asarray(state["log_ent_coef"])[b]))
