"""PPO batched over seeds (:class:`~hebbrun.rl.ppo.BatchedPPO`): the agents ``ppo`` and
``ppo_car`` behind the learner interface (:mod:`hebbrun.agents.base`).

- On an env with a gymnasium factory (cart-pole, the double pendulum) all seeds of a batch
  train together in one loop (``learns: trainer``, :meth:`BatchedPPOLearner.train_batch`):
  seed s steps its own ``n_envs`` copies of the env's vector env (one vector env of
  S * n_envs copies, each copy seeded from its seed's training seed), SB3's
  ``collect_rollouts`` and ``train`` for every seed at once.
- On the car track it learns online from the ticks a protocol drives (``learns: online``),
  with the protocol's reward (``Feedback.reward``), one car per seed, as the SB3 reference
  (:mod:`hebbrun.agents.ppo_sb3.online`) does: a protocol's episode end is a truncation (the
  last reward gets gamma * V(next observation)); the update runs at the first act after the
  rollout filled (when it is known whether the episode went on).

All seeds step in lockstep (one set of tensors with a leading seed axis); nothing couples
them: a seed's numbers come from its own counter-based stream (``rng``) and its own
initial-parameter seed (``rng.keys mod 2**31``), so a seed's CSVs do not depend on its
batch-mates (``runner.batch_size``). A seed whose learning is off while others learn acts with
its policy's mode; the rollouts it was paused in are stored (lockstep) but it does not learn
from them (``BatchedPPO.update(frozen=...)``). A seed whose training stopped (solved, budget)
is frozen as it was then: its saved state, policy and step count are those of that moment.

The saved state of a seed is its policy parameters as plain arrays (``params.<layer>``,
npz through :meth:`Learner.dump` / :meth:`Learner.load`), rebuilt on the run's config.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np

from hebbrun.agents.base import Learner, register_agent
from hebbrun.agents.ppo.config import (
    BatchedPPOConfig,
    as_batched_ppo_config,
    hyperparameters,
    ppo_declaration,
)
from hebbrun.agents.rl_extra import require_rl_extra
from hebbrun.core.declarations import (
    EnvDeclaration,
    Feedback,
    LearnerDeclaration,
)
from hebbrun.core.rng import BatchRNG
from hebbrun.modulation.base import Modulation
from hebbrun.rl.normalize import RunningReturnNormalizer

#: (index, episode return, episode length) -> stop this seed's training
EpisodeCallback = Callable[[int, float, int], bool]


def init_seeds(rng: BatchRNG) -> list[int]:
    """One 31-bit initial-parameter seed per stream (its key mod 2**31, as SB3's models of
    the reference learner are seeded)."""
    return [int(key % np.uint64(2**31)) for key in rng.keys]


def action_space(env: EnvDeclaration) -> gym.Space:
    """The env's action space as gymnasium's (continuous: the declared action box)."""
    if env.action == "discrete":
        return gym.spaces.Discrete(env.action_dim)
    low, high = env.action_bounds or (-np.inf, np.inf)
    return gym.spaces.Box(float(low), float(high), (env.action_dim,), np.float32)


def copy_seeds(train_seed: int, n_envs: int) -> list[int]:
    """The reset seeds of one seed's ``n_envs`` training copies (independent children of its
    training seed)."""
    children = np.random.SeedSequence(int(train_seed)).spawn(n_envs)
    return [int(child.generate_state(1)[0]) for child in children]


@register_agent
class BatchedPPOLearner(Learner):
    """B seeds of PPO as one :class:`~hebbrun.rl.ppo.BatchedPPO` (see the module docstring).
    It takes no modulation."""

    name = "ppo"
    config_class = BatchedPPOConfig
    has_frozen_policy = True

    @classmethod
    def declaration(cls, cfg: Any, env: EnvDeclaration) -> LearnerDeclaration:
        return ppo_declaration(env, "make_vector_env", trains_batched=True)

    @classmethod
    def check(cls, cfg: Any, env: EnvDeclaration, where: str) -> None:
        from hebbrun.core.config import ConfigError

        cfg = as_batched_ppo_config(cfg)
        require_rl_extra(where, cfg.name)
        rollout = cfg.n_envs * cfg.n_steps
        if cfg.normalize_advantage and min(cfg.batch_size, rollout) < 2:
            raise ConfigError(f"{where}.batch_size: advantage normalisation needs minibatches "
                              "of at least 2 samples (or agent.normalize_advantage=false)")
        if env.make_env is not None:
            return
        if cfg.lr_schedule != "constant":
            raise ConfigError(f"{where}.lr_schedule: '{cfg.lr_schedule}' needs a step budget "
                              f"known in advance; learning online on env '{env.name}' there is "
                              "none (use constant)")

    def __init__(self, cfg: Any, modulation: Modulation, env: EnvDeclaration, batch_size: int,
                 rng: BatchRNG) -> None:
        import torch

        self.cfg = cfg = as_batched_ppo_config(cfg)
        torch.set_num_threads(cfg.threads)
        self.env = env
        self.rng = rng
        self.batch_size = B = int(batch_size)
        if rng.batch_size != B:
            raise ValueError(f"rng has {rng.batch_size} streams for {B} seeds")
        self.diverged = np.zeros(B, dtype=bool)
        self.online = env.make_env is None
        self.space = action_space(env)
        self.discrete = env.action == "discrete"
        self.agent = None
        #: state, policy and steps of seeds whose training stopped (trainer mode)
        self._stopped_state: dict[int, dict[str, np.ndarray]] = {}
        self._stopped_steps: dict[int, int] = {}
        self._stopped_policy: dict[int, Callable[[np.ndarray], np.ndarray]] = {}
        if self.online:
            if cfg.n_envs != 1:
                logging.getLogger(__name__).info(
                    "agent.n_envs=%d not used: %s learns online on env '%s' from the protocol's "
                    "one env per seed (n_envs applies to its training loop)", cfg.n_envs,
                    cfg.name, env.name)
            self._build(n_envs=1, schedule_steps=None)
            self._pending: tuple | None = None  # (obs, actions, values, log_probs) of the act
            self._episode_start = np.ones(B, dtype=bool)
            self._open = np.zeros(B, dtype=bool)  # the last stored transition's episode goes on
            self._paused = np.zeros(B, dtype=bool)  # learning was off during this rollout
            self._next_observation = np.zeros((B, env.observation_dim), dtype=np.float32)
        else:
            # a policy to act with or load into before any training
            self._build(n_envs=cfg.n_envs, schedule_steps=None)

    def _build(self, n_envs: int, schedule_steps: int | None) -> None:
        import dataclasses

        from hebbrun.rl.ppo import BatchedPPO

        cfg = self.cfg
        if schedule_steps is None and not self.online:
            # the policy before train_batch (acting, loading): it never updates
            cfg = dataclasses.replace(cfg, lr_schedule="constant")
        hp = hyperparameters(cfg, n_envs * cfg.n_steps, schedule_steps)
        self.agent = BatchedPPO(self.env.observation_dim, self.space, hp, self.rng,
                                init_seeds(self.rng), n_envs=n_envs)
        #: the rewards' running return normalisation (agent.normalize_reward), or None
        self.reward_norm = (RunningReturnNormalizer(self.batch_size, n_envs, cfg.gamma,
                                                    cfg.clip_reward)
                            if cfg.normalize_reward else None)

    # --- the training loop (trainer mode) -----------------------------------------------

    def train_batch(self, make_vector_env: Callable[..., Any], train_seeds: Sequence[int],
                    total_steps: int, on_episode: EpisodeCallback | None = None,
                    progress: Callable[..., Any] | None = None, desc: str = "ppo",
                    schedule_steps: int | None = None) -> None:
        """Train every seed at once: at most ``total_steps`` env steps per seed (whole
        rollouts, as SB3's ``learn``), ``on_episode(index, return, length)`` after every
        finished training episode of seed ``index`` (copies in order within a step);
        returning True stops that seed (frozen as it is then; the others go on).

        Args:
            make_vector_env: the env's ``make_vector_env(num_envs, autoreset_mode)``.
            train_seeds: one training seed per seed (its copies' reset seeds).
            schedule_steps: step budget of a ``linear`` lr schedule (default total_steps).
        """
        from gymnasium.vector import AutoresetMode

        from hebbrun.agents.ppo.trainer import train_lockstep

        cfg = self.cfg
        S, E = self.batch_size, cfg.n_envs
        if len(train_seeds) != S:
            raise ValueError(f"{len(train_seeds)} training seeds for {S} seeds")
        self._build(n_envs=E, schedule_steps=int(schedule_steps or total_steps))
        self._stopped_state.clear()
        self._stopped_steps.clear()
        self._stopped_policy.clear()
        venv = make_vector_env(S * E, AutoresetMode.DISABLED)
        seeds = [seed for train_seed in train_seeds for seed in copy_seeds(train_seed, E)]

        def stop(index: int) -> None:
            self._stopped_state[index] = {key: value[index].copy()
                                          for key, value in self._policy_state().items()}
            self._stopped_steps[index] = self.agent.num_timesteps
            self._stopped_policy[index] = self.agent.policy(index)

        bar = progress(total=S * int(total_steps), desc=desc, unit="step") if progress else None
        try:
            train_lockstep(self.agent, venv, seeds, int(total_steps), on_episode, stop, bar,
                           reward_norm=self.reward_norm)
        finally:
            venv.close()
            if bar is not None:
                bar.close()

    def trained_steps(self, index: int) -> int:
        if index in self._stopped_steps:
            return self._stopped_steps[index]
        return int(self.agent.num_timesteps)

    def policy(self, index: int, deterministic: bool = True) -> Callable[[np.ndarray], np.ndarray]:
        """Seed ``index``'s deterministic policy (a snapshot; the frozen one of a seed whose
        training stopped)."""
        if index in self._stopped_policy:
            return self._stopped_policy[index]
        return self.agent.policy(int(index))

    def frozen_policy(self) -> Callable[[np.ndarray], np.ndarray]:
        """Every seed's deterministic policy, batched (:meth:`Learner.frozen_policy`): the
        mean action clipped to the box (the most probable discrete action) of copies of the
        actor's parameters (those of the moment training stopped, for a stopped seed)."""
        import torch

        from hebbrun.rl.batched_nets import BackpropMLP

        params = self.state_dict()
        layers = sum(1 for key in params if key.startswith("params.actor.")
                     and key.endswith(".weight"))
        # the inference pass with its buffers made once: a frozen drive is thousands of
        # ticks of small products, where allocations would cost more than the arithmetic
        actor = BackpropMLP([torch.from_numpy(params[f"params.actor.{i}.weight"])
                             for i in range(layers)],
                            [torch.from_numpy(params[f"params.actor.{i}.bias"])
                             for i in range(layers)], self.agent.hp.activation)
        agent, B = self.agent, self.batch_size

        def act(observations: np.ndarray) -> np.ndarray:
            obs = np.ascontiguousarray(observations, dtype=np.float32).reshape(B, 1, -1)
            with torch.no_grad():
                out = actor.forward(torch.from_numpy(obs), train=False)[:, 0]
            if agent.discrete:
                return torch.argmax(out, dim=-1).numpy()
            return agent.env_actions(out.numpy())

        return act

    # --- driven tick by tick (online on the car; acting anywhere) -----------------------

    def act(self, observation: np.ndarray, learning: np.ndarray) -> np.ndarray:
        """Every seed's action: a sample of its policy where ``learning`` (stored with its
        value and log-probability), the mode elsewhere; continuous actions clipped to the
        env's box."""
        agent = self.agent
        obs = np.asarray(observation, dtype=np.float32).reshape(self.batch_size, 1, -1)
        learning = np.asarray(learning, dtype=bool)
        if not self.online:
            actions, _, _ = agent.act(obs, deterministic=True)
            return agent.env_actions(actions)[:, 0]
        paused_now = ~learning & self._open
        if paused_now.any():  # learning switched off mid-episode: a truncation
            self._close_episodes(paused_now, obs)
        if agent.rollout_full:
            agent.update(obs, self._episode_start[:, None], frozen=self._paused)
            self._paused[:] = False
        self._paused |= ~learning
        if not learning.any():
            self._pending = None
            actions, _, _ = agent.act(obs, deterministic=True)
            return agent.env_actions(actions)[:, 0]
        actions, values, log_probs = agent.act(obs)
        if not learning.all():
            modes, _, _ = agent.act(obs, deterministic=True)
            actions[~learning] = modes[~learning]
        self._pending = (obs, actions, values, log_probs)
        return agent.env_actions(actions)[:, 0]

    def observe(self, feedback: Feedback, learning: np.ndarray) -> None:
        """Online: store the tick of every seed (lockstep) with the protocol's reward."""
        if not self.online or self._pending is None:
            return
        if feedback.reward is None:
            raise RuntimeError(f"{self.name} learns online from Feedback.reward; the protocol "
                               "passed none")
        obs, actions, values, log_probs = self._pending
        rewards = np.asarray(feedback.reward, dtype=np.float32).reshape(self.batch_size, 1)
        if self.reward_norm is not None:
            rewards = self.reward_norm.step(rewards, mask=learning).astype(np.float32)
        self.agent.store(obs, actions, rewards, self._episode_start[:, None], values, log_probs)
        self._episode_start[:] = False
        self._open[:] = True
        self._next_observation[:] = feedback.after.observation
        self._pending = None

    def _close_episodes(self, mask: np.ndarray, next_obs: np.ndarray) -> None:
        """Truncation of the masked seeds' open episodes: their last stored reward gets
        gamma * V(next observation) (SB3's ``TimeLimit.truncated`` bootstrap)."""
        agent = self.agent
        mask = mask & self._open
        rollout = agent.rollout
        if mask.any() and rollout.pos > 0:
            values = agent.predict_values(next_obs.reshape(self.batch_size, 1, -1))[:, 0]
            rewards = rollout.rewards[:, rollout.pos - 1, 0]
            rewards[mask] += np.float32(self.cfg.gamma) * values[mask]
        self._open[mask] = False
        self._episode_start[mask] = True
        if self.reward_norm is not None:
            self.reward_norm.reset(mask)

    def end_episode(self, mask: np.ndarray | None = None) -> None:
        """Online: the masked seeds' episodes ended (a truncation, see the module docstring)."""
        if not self.online:
            return
        mask = np.ones(self.batch_size, dtype=bool) if mask is None else np.asarray(mask, bool)
        self._close_episodes(mask, self._next_observation)
        self._episode_start[mask] = True

    # --- state ------------------------------------------------------------------------

    def _policy_state(self) -> dict[str, np.ndarray]:
        return {key: value for key, value in self.agent.state_dict().items()
                if key.startswith("params.")}

    def state_dict(self) -> dict[str, np.ndarray]:
        """Every seed's policy parameters (``params.<layer>``, seed axis first); a seed whose
        training stopped gives those of that moment."""
        state = self._policy_state()
        for index, row in self._stopped_state.items():
            for key, value in row.items():
                state[key][index] = value
        return state

    def load_state_dict(self, state: Mapping[str, np.ndarray]) -> None:
        full = self.agent.state_dict()
        for key, value in state.items():
            full[key] = np.asarray(value)
        self.agent.load_state_dict(full)
        self._stopped_state.clear()
        self._stopped_policy.clear()
        self._stopped_steps.clear()
