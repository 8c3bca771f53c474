"""The gymnasium views of the car track: one car (``hebbrun/CarTrack-v0``) and B cars as a
native ``VectorEnv`` (its ``vector_entry_point``), both over one :class:`CarTrackSim`.

Observation, action, info and reward are described in :mod:`hebbrun.envs.car_track`.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from hebbrun.envs.car_track.config import ACTION_HIGH, ACTION_LOW, CarTrackConfig
from hebbrun.envs.car_track.sim import CarTrackSim
from hebbrun.envs.tracks import Track, load_track


def _random_keys(generator: np.random.Generator, n: int) -> np.ndarray:
    """n uint64 sensor-noise keys from a gymnasium env's generator."""
    return generator.integers(0, np.iinfo(np.uint64).max, size=n, dtype=np.uint64,
                              endpoint=True)


def _resolve_track(track: str | Track) -> Track:
    return track if isinstance(track, Track) else load_track(track)


class CarTrackEnv(gym.Env):
    """``hebbrun/CarTrack-v0``: one car (the B=1 view of :class:`CarTrackSim`).

    Args:
        track: built-in name, map path, or a :class:`Track`.
        controls: 1 (steering) or 2 (steering + acceleration).
        render_mode: None or "rgb_array".
        max_ticks: truncate the episode after this many ticks (0 = never).
        terminate_on_crash: end the episode at the first crash.
        **physics: physics overrides (see :class:`CarTrackSim`).

    ``reset(options={"pose": (x, y, heading_deg)})`` starts from a given pose. The
    observation, action and info are described in the module docstring; info holds
    position, heading, speed, laps, crashes, crashed, blocked, tick and the feeler.
    With ``sensor_noise`` the noise stream is keyed by ``reset(seed=...)`` (a fresh
    random key when the env was never seeded).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(self, track: str | Track = "cross", controls: int = 1,
                 render_mode: str | None = None, max_ticks: int = CarTrackConfig.max_ticks,
                 terminate_on_crash: bool = False, **physics: Any):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']}")
        self.sim = CarTrackSim(_resolve_track(track), 1, controls,
                               keys=np.zeros(1, dtype=np.uint64), **physics)
        self._sensors_seeded = False
        self.track = self.sim.track
        self.render_mode = render_mode
        self.max_ticks = int(max_ticks)
        self.terminate_on_crash = bool(terminate_on_crash)
        self.observation_space = spaces.Box(0.0, 1.0, (self.sim.n_sensors,), dtype=np.float64)
        self.action_space = spaces.Box(ACTION_LOW, ACTION_HIGH, (self.sim.controls,),
                                       dtype=np.float32)
        self._action = np.zeros((1, self.sim.controls))

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Reset to the track's start pose, or to ``options["pose"]`` (x, y, heading)."""
        super().reset(seed=seed)
        if seed is not None or not self._sensors_seeded:
            self.sim.seed_sensors(_random_keys(self.np_random, 1))
            self._sensors_seeded = True
        pose = None if not options or options.get("pose") is None else options["pose"]
        self.sim.reset(pose=None if pose is None else np.asarray(pose, dtype=np.float64))
        return self.sim.activations[0].copy(), self.sim.info(0)

    def step(self, action: Any):
        """Advance one tick; reward = lap progress of this tick."""
        self._action[0] = np.asarray(action, dtype=np.float64).reshape(self.sim.controls)
        laps_before = self.sim.laps[0]
        self.sim.step(self._action)
        reward = float(self.sim.laps[0] - laps_before)
        terminated = bool(self.terminate_on_crash and self.sim.crashed[0])
        truncated = bool(self.max_ticks > 0 and self.sim.tick[0] >= self.max_ticks)
        return self.sim.activations[0].copy(), reward, terminated, truncated, self.sim.info(0)

    def render(self):
        """An RGB frame (H, W, 3) uint8 of the track, the car and its sensor rays."""
        if self.render_mode != "rgb_array":
            return None
        from hebbrun.envs.render import render_frame

        return render_frame(
            self.track, self.sim.position[0], float(self.sim.heading[0]),
            activations=self.sim.activations[0], sensor_angles=self.sim.sensor_angles,
            sensor_length=self.sim.config.sensor_length,
        )


class CarTrackVectorEnv(VectorEnv):
    """B cars on one track as a gymnasium ``VectorEnv`` over one batched :class:`CarTrackSim`.

    The ``vector_entry_point`` of ``hebbrun/CarTrack-v0``
    (``gymnasium.make_vec("hebbrun/CarTrack-v0", 8, vectorization_mode="vector_entry_point")``).
    Autoreset (``metadata["autoreset_mode"]``): gymnasium's default NEXT_STEP, where the step
    after a car's episode ended resets that car (its action is ignored, reward 0) and returns
    its first observation; or DISABLED, where the caller resets finished cars with
    ``reset(options={"reset_mask": mask})``.

    Args:
        num_envs: number of cars B.
        track, controls, max_ticks, terminate_on_crash, **physics: as :class:`CarTrackEnv`.
        autoreset_mode: NEXT_STEP or DISABLED.
    """

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int, track: str | Track = "cross", controls: int = 1,
                 max_ticks: int = CarTrackConfig.max_ticks, terminate_on_crash: bool = False,
                 autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
                 **physics: Any):
        mode = AutoresetMode(autoreset_mode)
        if mode not in (AutoresetMode.NEXT_STEP, AutoresetMode.DISABLED):
            raise ValueError(f"autoreset_mode: {mode.value} is not supported "
                             "(NextStep or Disabled)")
        self.metadata = {**self.metadata, "autoreset_mode": mode}
        self.autoreset_mode = mode
        self.sim = CarTrackSim(_resolve_track(track), num_envs, controls,
                               keys=np.zeros(num_envs, dtype=np.uint64), **physics)
        self._sensors_seeded = False
        self.track = self.sim.track
        self.num_envs = int(num_envs)
        self.max_ticks = int(max_ticks)
        self.terminate_on_crash = bool(terminate_on_crash)
        self.render_mode = None
        self.single_observation_space = spaces.Box(0.0, 1.0, (self.sim.n_sensors,),
                                                   dtype=np.float64)
        self.single_action_space = spaces.Box(ACTION_LOW, ACTION_HIGH, (self.sim.controls,),
                                              dtype=np.float32)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._needs_reset = np.zeros(self.num_envs, dtype=np.bool_)

    def reset(self, *, seed: int | list[int] | None = None,
              options: dict[str, Any] | None = None):
        """Reset all cars, or those of ``options["reset_mask"]`` (gymnasium's name; also
        ``options["mask"]``); ``options["pose"]``: (3,) or (B, 3) start poses."""
        if seed is not None:
            self._np_random, self._np_random_seed = seeding.np_random(
                seed if isinstance(seed, int) else seed[0])
        if seed is not None or not self._sensors_seeded:
            self.sim.seed_sensors(_random_keys(self.np_random, self.num_envs))
            self._sensors_seeded = True
        options = options or {}
        mask = options.get("reset_mask", options.get("mask"))
        self.sim.reset(mask=mask, pose=options.get("pose"))
        self._needs_reset[:] = False if mask is None else self._needs_reset & ~np.asarray(mask)
        return self.sim.activations.copy(), self.sim.info()

    def step(self, actions: Any):
        """Advance every car one tick (NEXT_STEP autoreset for finished cars)."""
        laps_before = self.sim.laps.copy()
        self.sim.step(np.asarray(actions, dtype=np.float64).reshape(self.num_envs, -1))
        rewards = self.sim.laps - laps_before
        if self._needs_reset.any():
            self.sim.reset(mask=self._needs_reset)
            rewards[self._needs_reset] = 0.0
        terminated = (self.sim.crashed & self.terminate_on_crash) & ~self._needs_reset
        truncated = ((self.sim.tick >= self.max_ticks) if self.max_ticks > 0
                     else np.zeros(self.num_envs, dtype=np.bool_)) & ~self._needs_reset
        if self.autoreset_mode == AutoresetMode.NEXT_STEP:
            self._needs_reset = terminated | truncated
        return (self.sim.activations.copy(), rewards, terminated, truncated, self.sim.info())
