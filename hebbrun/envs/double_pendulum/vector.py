"""B double pendulums on carts as one gymnasium ``VectorEnv`` (the ``vector_entry_point`` of
``hebbrun/DoublePendulumCart-v0``), stepped together in numpy.

Same physics, observations, rewards and episode ends as the one-cart env
(:class:`~hebbrun.envs.double_pendulum.env.DoublePendulumCartEnv`); the batched integration is
the same formula (:func:`~hebbrun.envs.double_pendulum.dynamics.integrate`) on numpy columns.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from hebbrun.envs.double_pendulum.config import DoublePendulumConfig, as_pendulum_config
from hebbrun.envs.double_pendulum.dynamics import DoublePendulumDynamics
from hebbrun.envs.double_pendulum.env import is_terminal, observation_space

Seed = int | np.random.SeedSequence


class DoublePendulumVectorEnv(VectorEnv):
    """B independent carts (``gymnasium.make_vec(ENV_ID, B, vectorization_mode=
    "vector_entry_point")``).

    Autoreset (``metadata["autoreset_mode"]``, gymnasium 1.x): NEXT_STEP (gymnasium's
    default: the step after an episode ended resets that cart, its action ignored, reward 0),
    SAME_STEP (the ended cart is reset within the step; its last observation is in
    ``infos["final_obs"]``, mask ``infos["_final_obs"]``: what stable-baselines3 expects) or
    DISABLED (the caller resets with ``reset(options={"reset_mask": mask})``).

    Start noise: ``reset(seed=s)`` with an int or a ``SeedSequence`` seeds one generator for
    the batch (each reset draws U(-start_noise, start_noise) for the reset carts at once, in
    cart order); with a list (one seed per cart) every cart has its own generator and draws
    start_noise * U(-1, 1) per component, so a cart's episodes do not depend on its
    batch-mates. ``seed=None`` goes on with the generators there are.

    Args:
        num_envs: number of carts B.
        config: a validated :class:`DoublePendulumConfig` (None: defaults), or its fields as
            keyword arguments.
        autoreset_mode: see above.
        dtype: of the observations: float32 (as the one-cart env) or float64 (the exact
            state, for learners that observe it unrounded).
    """

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int, config: DoublePendulumConfig | None = None,
                 autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
                 dtype: Any = np.float32, **fields: Any) -> None:
        self.config = config = as_pendulum_config(config, **fields)
        self.model = DoublePendulumDynamics(config)
        self.num_envs = int(num_envs)
        self.autoreset_mode = AutoresetMode(autoreset_mode)
        self.metadata = {**self.metadata, "autoreset_mode": self.autoreset_mode}
        self.dtype = np.dtype(dtype)
        self.render_mode = None
        self.single_observation_space = observation_space(config, self.dtype)
        self.single_action_space = spaces.Discrete(2)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.start = np.array([0.0, 0.0, config.theta0, 0.0, config.phi0, 0.0])
        self.state = np.zeros((self.num_envs, 6))
        self.steps = np.zeros(self.num_envs, dtype=np.int64)
        self._rng = np.random.default_rng()
        self._rngs: list[np.random.Generator] | None = None
        self._needs_reset = np.zeros(self.num_envs, dtype=bool)

    def _observations(self) -> np.ndarray:
        return self.state.copy() if self.dtype == np.float64 else self.state.astype(self.dtype)

    def _restart(self, mask: np.ndarray) -> None:
        """The masked carts to the start state plus their start noise."""
        n = int(mask.sum())
        if not n:
            return
        a = self.config.start_noise
        if self._rngs is None:
            noise = self._rng.uniform(-a, a, size=(n, 6))
        else:
            noise = a * np.stack([self._rngs[b].uniform(-1.0, 1.0, 6)
                                  for b in np.flatnonzero(mask)])
        self.state[mask] = self.start + noise
        self.steps[mask] = 0

    def reset(self, *, seed: Seed | list[Seed] | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset every cart, or those of ``options["reset_mask"]`` ((B,) bool)."""
        if isinstance(seed, (list, tuple)):
            if len(seed) != self.num_envs:
                raise ValueError(f"seed: {len(seed)} seeds for {self.num_envs} carts")
            self._rngs = [np.random.default_rng(s) for s in seed]
        elif seed is not None:
            self._rng, self._rngs = np.random.default_rng(seed), None
        mask = (options or {}).get("reset_mask")
        mask = (np.ones(self.num_envs, dtype=bool) if mask is None
                else np.asarray(mask, dtype=bool))
        self._restart(mask)
        self._needs_reset &= ~mask
        return self._observations(), {}

    def step(self, actions: Any):
        """Push every cart (action 1: +force, 0: -force) for one control interval; reward 1
        per step; termination by :func:`~hebbrun.envs.double_pendulum.env.is_terminal`,
        truncation at ``horizon``."""
        config = self.config
        force = np.where(np.asarray(actions).reshape(-1) == 1, config.force, -config.force)
        self.state = self.model.step(self.state, force, config.tau, config.substeps,
                                     config.integrator)
        self.steps += 1
        s = self.state
        terminated = np.asarray(is_terminal(config, s[:, 0], s[:, 2], s[:, 4]))
        truncated = (self.steps >= config.horizon) & ~terminated
        rewards = np.ones(self.num_envs)
        infos: dict[str, Any] = {}
        if self.autoreset_mode == AutoresetMode.NEXT_STEP:
            ended_before = self._needs_reset
            if ended_before.any():
                self._restart(ended_before)
                rewards[ended_before] = 0.0
                terminated &= ~ended_before
                truncated &= ~ended_before
            self._needs_reset = terminated | truncated
        observations = self._observations()
        if self.autoreset_mode == AutoresetMode.SAME_STEP:
            done = terminated | truncated
            if done.any():
                final = np.empty(self.num_envs, dtype=object)
                for b in np.flatnonzero(done):
                    final[b] = observations[b].copy()
                infos = {"final_obs": final, "_final_obs": done.copy()}
                self._restart(done)
                observations = self._observations()
        return observations, rewards, terminated, truncated, infos
