"""The training loop of the batched PPO (``learns: trainer``): SB3's ``learn`` for S seeds at
once on one vector env of S * n_envs copies.

Per step, as SB3's ``collect_rollouts``: every seed acts on its copies' observations, the
vector env steps (autoreset DISABLED: finished copies are reset here, after their last
observation served a truncation's bootstrap), the step goes into the rollout (a truncated
episode's reward gets gamma * V(terminal observation)), the finished episodes are reported
(``on_episode``; SB3's callback runs after the step, before the update), and a full rollout
updates every seed. Training ends for a seed when ``on_episode`` returns True (it is frozen
there, ``stop``) and for all at the first rollout boundary at or past ``total_steps`` env
steps per seed (SB3 trains whole rollouts).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np


def train_lockstep(agent, venv, copy_seeds: Sequence[int], total_steps: int,
                   on_episode: Callable[[int, float, int], bool] | None,
                   stop: Callable[[int], None], bar: Any = None,
                   reward_norm: Any = None) -> None:
    """Train ``agent`` (a :class:`~hebbrun.rl.ppo.BatchedPPO` of S seeds x n_envs copies) on
    ``venv`` (S * n_envs copies, seed-major, autoreset DISABLED) reset with ``copy_seeds``;
    see the module docstring. ``reward_norm``: a
    :class:`~hebbrun.rl.normalize.RunningReturnNormalizer` (S, n_envs) the stored rewards go
    through (SB3's VecNormalize; ``on_episode`` still gets the raw returns), or None."""
    S, E = agent.n_seeds, agent.n_envs
    observations, _ = venv.reset(seed=list(copy_seeds))
    obs = np.asarray(observations, dtype=np.float32).reshape(S, E, -1)
    episode_starts = np.ones((S, E), dtype=bool)
    returns = np.zeros((S, E))
    lengths = np.zeros((S, E), dtype=np.int64)
    running = np.ones(S, dtype=bool)
    while running.any():
        actions, values, log_probs = agent.act(obs)
        env_actions = agent.env_actions(actions)
        flat_actions = (env_actions.reshape(S * E) if agent.discrete
                        else env_actions.reshape(S * E, -1))
        next_observations, rewards, terminated, truncated, _ = venv.step(flat_actions)
        next_obs = np.asarray(next_observations, dtype=np.float32).reshape(S, E, -1)
        rewards = np.asarray(rewards, dtype=np.float32).reshape(S, E)
        truncated = np.asarray(truncated, dtype=bool).reshape(S, E)
        done = truncated | np.asarray(terminated, dtype=bool).reshape(S, E)
        stored = rewards
        if reward_norm is not None:
            stored = reward_norm.step(rewards, mask=running).astype(np.float32)
            reward_norm.reset(done)
        agent.store(obs, actions, stored, episode_starts, values, log_probs,
                    truncated, next_obs)
        returns += rewards
        lengths += 1
        if bar is not None:
            bar.update(int(E * running.sum()))
        for s, e in zip(*np.nonzero(done), strict=True):
            if running[s] and on_episode is not None and on_episode(int(s), float(returns[s, e]),
                                                                  int(lengths[s, e])):
                running[s] = False
                stop(int(s))
        if done.any():
            mask = done.reshape(S * E)
            reset, _ = venv.reset(options={"reset_mask": mask})
            next_obs[done] = np.asarray(reset, dtype=np.float32).reshape(S, E, -1)[done]
            returns[done] = 0.0
            lengths[done] = 0
        obs = next_obs
        episode_starts = done
        if agent.rollout_full:
            # the last rollout still trains (SB3's learn); seeds already stopped are frozen
            # as they were then, so their updates are skipped (they cost nothing)
            agent.update(obs, done, frozen=~running)
            if agent.num_timesteps >= total_steps:
                for s in np.flatnonzero(running):
                    running[s] = False
                    stop(int(s))
