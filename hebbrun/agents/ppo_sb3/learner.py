"""PPO baseline (stable-baselines3, CPU torch, one thread per process): the agent ``ppo_sb3``,
the reference of the batched ``ppo``.

:class:`PPOLearner` is the agent behind the learner interface (:mod:`hebbrun.agents.base`):
on an env with a gymnasium factory it learns in its own training loop (``learns: trainer``;
:mod:`hebbrun.agents.ppo_sb3.trainer`, on the env's natively batched vector env when it
declares one: :mod:`hebbrun.agents.ppo_sb3.vec_env`), on the car track it learns online from
the protocol's ticks (``learns: online``; :mod:`hebbrun.agents.ppo_sb3.online`); it acts with
each seed's policy; its saved state is its policy parameters as plain arrays (an npz through
:meth:`Learner.dump` / :meth:`Learner.load`, never SB3's pickled zip). The schema and the model
are in :mod:`hebbrun.agents.ppo_sb3.config`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import gymnasium as gym
import numpy as np

from hebbrun.agents.base import Learner, register_agent
from hebbrun.agents.ppo.config import ppo_declaration
from hebbrun.agents.ppo_sb3.config import PPOConfig, as_ppo_config, check_sb3_kwargs, make_model
from hebbrun.agents.ppo_sb3.online import OnlineSeed, build_online_models, sample_action
from hebbrun.agents.ppo_sb3.trainer import EpisodeCallback, PPOTrainer, policy_actor
from hebbrun.agents.ppo_sb3.vec_env import EnvFactory
from hebbrun.core.declarations import (
    NATIVE_BATCH,
    EnvDeclaration,
    Feedback,
    LearnerDeclaration,
)
from hebbrun.core.rng import BatchRNG
from hebbrun.modulation.base import Modulation


@register_agent
class PPOLearner(Learner):
    """B seeds of PPO, each its own SB3 model. It takes no modulation.

    - On an env with a gymnasium factory (``EnvDeclaration.make_env``: cart-pole, the double
      pendulum) it learns in its own training loop (``learns: trainer``, :meth:`train` per
      seed), then acts with each seed's trained (or loaded) policy.
    - On an env without one (the car track) it learns online (``learns: online``) from the
      ticks a protocol drives, with the protocol's reward (``Feedback.reward``): SB3's
      rollout buffer and ``train()`` driven from outside (:mod:`hebbrun.agents.ppo_sb3.online`).

    :meth:`act` samples the policy where ``learning`` (noise from the seeds' counter-based
    streams) and takes its mode elsewhere; continuous actions are clipped to the env's
    action box (``EnvDeclaration.action_bounds``). The saved state is the policy's parameters
    (``state_dict``: SB3's ``policy.state_dict()`` keys), loaded into a model built from the
    run's config.
    """

    name = "ppo_sb3"
    config_class = PPOConfig
    has_frozen_policy = True

    @classmethod
    def declaration(cls, cfg: Any, env: EnvDeclaration) -> LearnerDeclaration:
        return ppo_declaration(env, "make_env")

    @classmethod
    def check(cls, cfg: Any, env: EnvDeclaration, where: str) -> None:
        from hebbrun.core.config import ConfigError

        online = env.make_env is None
        check_sb3_kwargs(cfg, where, online)
        if not online:
            return
        if cfg.n_envs != 1:
            raise ConfigError(f"{where}.n_envs: {cls.name} learns online on env '{env.name}', "
                              f"from the protocol's one env per seed, so n_envs must be 1, got "
                              f"{cfg.n_envs} (agent=ppo_car_sb3 is set up for the car)")
        if cfg.lr_schedule != "constant":
            raise ConfigError(f"{where}.lr_schedule: '{cfg.lr_schedule}' needs a step budget "
                              f"known in advance; learning online on env '{env.name}' there is "
                              "none (use constant)")

    def __init__(self, cfg: Any, modulation: Modulation, env: EnvDeclaration, batch_size: int,
                 rng: BatchRNG) -> None:
        self.cfg = cfg = as_ppo_config(cfg)
        self.env = env
        self.rng = rng
        self.batch_size = B = int(batch_size)
        self.diverged = np.zeros(B, dtype=bool)
        self.trainers: list[PPOTrainer | None] = [None] * B
        self.models: list[Any] = [None] * B
        self.discrete = env.action == "discrete"
        self.online = env.make_env is None
        low, high = env.action_bounds or (-np.inf, np.inf)
        self.action_low, self.action_high = float(low), float(high)
        self._actions = (np.zeros(B, dtype=np.int64) if self.discrete
                         else np.zeros((B, env.action_dim)))
        self.online_seeds: list[OnlineSeed | None] = [None] * B
        if self.online:
            self.online_seeds = build_online_models(cfg, *self._spaces(), rng.keys)
            self.models = [seed.model for seed in self.online_seeds]

    def _spaces(self) -> tuple[gym.Space, gym.Space]:
        env = self.env
        observation = gym.spaces.Box(-np.inf, np.inf, (env.observation_dim,), np.float32)
        if self.discrete:
            return observation, gym.spaces.Discrete(env.action_dim)
        return observation, gym.spaces.Box(self.action_low, self.action_high, (env.action_dim,),
                                           np.float32)

    def _model(self, index: int):
        """Seed ``index``'s model; before training, a fresh one on the env's spaces (what
        :meth:`load` writes a saved policy into)."""
        if self.models[index] is None:
            from stable_baselines3.common.vec_env import DummyVecEnv

            from hebbrun.agents.ppo_sb3.online import ProtocolEnv

            spaces = self._spaces()
            venv = DummyVecEnv([lambda: ProtocolEnv(*spaces)])
            seed = int(self.rng.keys[index] % np.uint64(2**31))
            model = make_model(venv, self.cfg, seed, self.cfg.learning_rate,
                               min(self.cfg.batch_size, self.cfg.n_steps))
            model.policy.set_training_mode(False)
            self.models[index] = model
        return self.models[index]

    def train(self, index: int, make_env: EnvFactory, seed: int, total_steps: int,
              on_episode: EpisodeCallback | None = None,
              progress: Callable[..., Any] | None = None, desc: str = "ppo",
              schedule_steps: int | None = None) -> None:
        """Train seed ``index`` (see :class:`PPOTrainer`); ``on_episode`` may call
        :meth:`policy` / :meth:`trained_steps` of this seed while it trains."""
        native = NATIVE_BATCH in self.env.capabilities
        trainer = PPOTrainer(make_env, self.cfg, seed, schedule_steps=schedule_steps,
                             vector_factory=self.env.make_vector_env if native else None)
        self.trainers[index], self.models[index] = trainer, trainer.model
        try:
            trainer.learn(total_steps, on_episode, progress, desc=desc)
        finally:
            trainer.vec_env.close()

    def trained_steps(self, index: int) -> int:
        trainer = self.trainers[index]
        return 0 if trainer is None else trainer.steps

    def policy(self, index: int, deterministic: bool = True) -> Callable[[np.ndarray], np.ndarray]:
        return policy_actor(self._model(index), deterministic=deterministic)

    def frozen_policy(self) -> Callable[[np.ndarray], np.ndarray]:
        """Every seed's deterministic policy (:meth:`Learner.frozen_policy`): the mode of a
        copy of each model's policy, continuous actions clipped to the box as in
        :meth:`act`."""
        import copy

        import torch

        policies = [copy.deepcopy(self._model(b).policy) for b in range(self.batch_size)]
        template = self._actions

        def act(observations: np.ndarray) -> np.ndarray:
            obs = torch.as_tensor(np.asarray(observations, dtype=np.float32))
            actions = np.zeros_like(template)
            with torch.no_grad():
                for b, policy in enumerate(policies):
                    mode = policy.get_distribution(obs[b:b + 1]).mode()
                    actions[b] = mode.numpy().reshape(actions[b].shape)
            if self.discrete:
                return actions
            return np.clip(actions, self.action_low, self.action_high)

        return act

    # --- driven step by step (online learning on the car; acting anywhere) --------------

    def act(self, observation: np.ndarray, learning: np.ndarray) -> np.ndarray:
        """Each seed's action: a sample of its policy where ``learning`` (stored for the
        online update), the mode elsewhere; continuous actions clipped to the env's box."""
        import torch

        learning = np.asarray(learning, dtype=bool)
        # one lockstep draw per tick for every seed (counter-based streams)
        noise = self.rng.random((1,)) if self.discrete else self.rng.normal((self.env.action_dim,))
        obs = torch.as_tensor(np.asarray(observation, dtype=np.float32))
        for b in range(self.batch_size):
            model = self._model(b)
            obs_b = obs[b:b + 1]
            online = self.online_seeds[b]
            if online is not None:
                online.before_act(obs_b, bool(learning[b]))
            with torch.no_grad():
                distribution = model.policy.get_distribution(obs_b)
                if learning[b]:
                    action = sample_action(distribution, noise[b], self.discrete)
                    if online is not None:
                        online.remember(obs_b, action, distribution)
                else:
                    action = distribution.mode()
                    if online is not None:
                        online.pending = None
            self._actions[b] = action.numpy().reshape(self._actions[b].shape)
        if self.discrete:
            return self._actions
        return np.clip(self._actions, self.action_low, self.action_high)

    def observe(self, feedback: Feedback, learning: np.ndarray) -> None:
        """Online: store each learning seed's transition with the protocol's reward."""
        if not self.online:
            return
        if feedback.reward is None:
            raise RuntimeError(f"{self.name} learns online from Feedback.reward; the protocol "
                               "passed none")
        after = feedback.after.observation
        for b, online in enumerate(self.online_seeds):
            if learning[b] and online.pending is not None:
                online.add(float(feedback.reward[b]), after[b])

    def end_episode(self, mask: np.ndarray | None = None) -> None:
        """Online: the masked seeds' episodes ended (a truncation, see the online module)."""
        if not self.online:
            return
        mask = np.ones(self.batch_size, dtype=bool) if mask is None else np.asarray(mask, bool)
        for b in np.flatnonzero(mask):
            self.online_seeds[b].end_episode()

    # --- state -------------------------------------------------------------------------

    def state_dict(self) -> dict[str, np.ndarray]:
        """The policy parameters of every seed, stacked (a seed not trained yet gives those of
        a fresh model)."""
        params = [self._model(b).policy.state_dict() for b in range(self.batch_size)]
        return {key: np.stack([p[key].detach().cpu().numpy() for p in params])
                for key in params[0]}

    def load_state_dict(self, state: Mapping[str, np.ndarray]) -> None:
        import torch

        for b in range(self.batch_size):
            policy = self._model(b).policy
            policy.load_state_dict({key: torch.as_tensor(np.asarray(value)[b])
                                    for key, value in state.items()})
