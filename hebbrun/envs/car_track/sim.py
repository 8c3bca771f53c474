"""The batched core of the car track: B cars on one track, stepped by numba kernels.

The physics is described in :mod:`hebbrun.envs.car_track`; the kernels are in
:mod:`hebbrun.envs.car_track.kernels`; the gymnasium views in :mod:`hebbrun.envs.car_track.gym`.
"""

from __future__ import annotations

from typing import Any

import numba
import numpy as np

from hebbrun.core.config import ConfigError
from hebbrun.envs.car_track.config import (
    CarTrackConfig,
    as_car_track_config,
    car_track_config,
)
from hebbrun.envs.car_track.kernels import (
    P_SOFF,
    P_SSPACE,
    P_VMAX,
    P_YRATIO,
    PARALLEL_MIN_BATCH,
    degrade_sensors,
    sense_masked,
    step_parallel,
    step_serial,
)
from hebbrun.envs.tracks import Track, check_pose_clear, load_track

#: ``info["feeler_angle"]`` while no wall is within the feeler's length
NO_WALL_ANGLE = -1.0


class CarTrackSim:
    """B independent cars on one track, advanced in lockstep by numba kernels.

    Args:
        track: the map.
        batch_size: number of cars B.
        controls: 1 (steering) or 2 (steering + acceleration).
        parallel: "auto" (both cores from ``PARALLEL_MIN_BATCH`` cars on), True/"true"
            (prange kernel), False/"false" (one core; use it when worker processes already
            occupy the cores).
        keys: (B,) uint64 per-car seed keys (``BatchRNG.keys``) for the sensor noise;
            needed only when ``sensor_noise > 0`` (see :meth:`seed_sensors`).
        **physics: other fields of :class:`CarTrackConfig` (``n_sensors``,
            ``sensor_length``, ``sensor_offset``, ``sensor_spacing``, ``feeler_length``,
            ``max_turn``, ``acceleration``, ``min_speed``, ``max_speed``, ``speed_y_ratio``,
            ``crash_resets_speed``, the degradation options ``sensor_noise`` and
            ``dead_sensors``), validated by the schema (:func:`car_track_config`): the one
            place they are checked. :meth:`from_config` takes a validated config instead.

    Sensor degradation (off by default; then nothing below runs): after the rangefinders
    are cast, each car's activations get Gaussian noise (``sensor_noise``, clipped to
    [0, 1]) and the ``dead_sensors`` read 0. ``activations`` holds the degraded values,
    which is what agents observe. Noise numbers depend only on the car's key and its
    observation count (``observations``), not on its batch-mates.

    State attributes (leading batch axis B, updated in place; the ones protocols read are
    the :class:`hebbrun.core.declarations.TickSim` interface): ``position`` (B,2),
    ``heading`` (B,) degrees, ``speed`` (B,2) (speed_x, speed_y), ``laps`` (B,),
    ``crashes`` (B,) int, ``crashed`` (B,) bool (a crash happened this tick), ``blocked``
    (B,) bool, ``tick`` (B,) int, ``activations`` (B, n_sensors), ``feeler_wall`` (B,)
    int (-1 = none), ``feeler_angle`` (B,) degrees (NaN when none), ``feeler_distance``
    (B,) (= feeler_length when none), ``lap_angle`` (B,) signed accumulated degrees,
    ``observations`` (B,) uint64 (sensor readings made, for the noise stream).
    """

    def __init__(self, track: Track, batch_size: int, controls: int = 1,
                 parallel: bool | str = "auto", keys: np.ndarray | None = None,
                 **physics: Any):
        config = car_track_config(controls=controls, parallel=str(parallel).lower(), **physics)
        self._setup(track, batch_size, config, keys)

    @classmethod
    def from_config(cls, track: Track, batch_size: int, config: CarTrackConfig,
                    keys: np.ndarray | None = None) -> CarTrackSim:
        """B cars of a validated :class:`CarTrackConfig` (its ``track`` field is not read:
        ``track`` is the loaded map)."""
        sim = cls.__new__(cls)
        sim._setup(track, batch_size, config, keys)
        return sim

    def _setup(self, track: Track, batch_size: int, config: CarTrackConfig,
               keys: np.ndarray | None) -> None:
        if int(batch_size) < 1:
            raise ValueError(f"batch_size must be >= 1, got {batch_size}")
        self.track = track
        self.config = config
        self.batch_size = int(batch_size)
        self.controls = config.controls
        self.n_sensors = config.n_sensors
        # Only the acceleration control resets speed on a crash (controls=1 keeps max speed).
        reset_speed = config.crash_resets_speed and self.controls == 2
        self._params = np.array(
            [config.max_turn, config.acceleration, config.min_speed, config.max_speed,
             config.speed_y_ratio, config.sensor_length, config.sensor_offset,
             config.sensor_spacing, config.feeler_length, 1.0 if reset_speed else 0.0],
            dtype=np.float64,
        )
        # Own (writable) copies: the track's arrays are read-only and shared via the cache.
        self._walls = np.array(track.walls, dtype=np.float64, order="C")
        self._centre = np.array(track.centre, dtype=np.float64, order="C")
        self._kernel = _choose_kernel(config.parallel, self.batch_size)
        noise, dead = float(config.sensor_noise), list(config.dead_sensors)
        B = self.batch_size
        self.position = np.zeros((B, 2))
        self.heading = np.zeros(B)
        self.speed = np.zeros((B, 2))
        self.lap_angle = np.zeros(B)
        self.laps = np.zeros(B)
        self.crashes = np.zeros(B, dtype=np.int64)
        self.crashed = np.zeros(B, dtype=np.bool_)
        self.blocked = np.zeros(B, dtype=np.bool_)
        self.tick = np.zeros(B, dtype=np.int64)
        self.activations = np.zeros((B, self.n_sensors))
        self.feeler_wall = np.full(B, -1, dtype=np.int64)
        self.feeler_angle = np.full(B, np.nan)
        self.feeler_distance = np.zeros(B)
        self.sensor_noise = noise
        self.dead_sensors = np.array(dead, dtype=np.int64)
        self.degraded = noise > 0.0 or len(dead) > 0
        self.observations = np.zeros(B, dtype=np.uint64)
        self._all = np.ones(B, dtype=np.bool_)
        self.keys = np.zeros(B, dtype=np.uint64)
        if keys is not None:
            self.seed_sensors(keys)
        elif noise > 0.0:
            raise ValueError("sensor_noise > 0 needs per-car seed keys (keys=BatchRNG.keys)")
        self.reset()

    def seed_sensors(self, keys: np.ndarray) -> None:
        """Set the per-car seed keys of the sensor noise and restart its streams."""
        k = np.asarray(keys, dtype=np.uint64)
        if k.shape != (self.batch_size,):
            raise ValueError(f"keys must have shape ({self.batch_size},), got {k.shape}")
        self.keys = k.copy()
        self.observations[:] = 0

    def _degrade(self, mask: np.ndarray) -> None:
        if self.degraded:
            degrade_sensors(mask, self.activations, self.keys, self.observations,
                             self.sensor_noise, self.dead_sensors)

    @property
    def walls(self) -> np.ndarray:
        """(W, 4) the track's walls (x1, y1, x2, y2): the static data learners get."""
        return self.track.walls

    @property
    def sensor_angles(self) -> np.ndarray:
        """(n_sensors,) sensor directions relative to the heading, degrees."""
        p = self._params
        return p[P_SOFF] + p[P_SSPACE] * np.arange(self.n_sensors)

    def reset(self, mask: np.ndarray | None = None, pose: np.ndarray | None = None) -> None:
        """Put all (or the masked) cars at the start pose or at given poses.

        Resets their speed to the maximum, laps, crashes, blocked flag and tick counter, and
        recomputes their sensors and feeler.

        Args:
            mask: (B,) bool, which cars to reset; None = all.
            pose: (B, 3) or (3,) poses (x, y, heading degrees); rows of unmasked cars are
                ignored. None = the track's start pose.

        Raises:
            ConfigError: a given pose lies on or within 3 units of a wall.
        """
        B = self.batch_size
        m = np.ones(B, dtype=np.bool_) if mask is None else np.asarray(mask, dtype=np.bool_)
        if m.shape != (B,):
            raise ValueError(f"mask must have shape ({B},), got {m.shape}")
        if pose is None:
            poses = np.broadcast_to(np.asarray(self.track.start, dtype=np.float64), (B, 3))
        else:
            poses = np.broadcast_to(np.asarray(pose, dtype=np.float64), (B, 3))
            if not np.isfinite(poses[m]).all():
                raise ValueError("reset pose must be finite")
            for row in np.unique(poses[m], axis=0):
                check_pose_clear(self._walls, tuple(row), f"reset pose for {self.track.source}")
        self.position[m] = poses[m, :2]
        self.heading[m] = poses[m, 2] % 360.0
        self.speed[m, 0] = self._params[P_VMAX]
        self.speed[m, 1] = self._params[P_VMAX] * self._params[P_YRATIO]
        self.lap_angle[m] = 0.0
        self.laps[m] = 0.0
        self.crashes[m] = 0
        self.crashed[m] = False
        self.blocked[m] = False  # Car.last_can_move starts True: the first block is a crash.
        self.tick[m] = 0
        sense_masked(m, self._walls, self._params, self.position, self.heading,
                      self.activations, self.feeler_wall, self.feeler_angle,
                      self.feeler_distance)
        self._degrade(m)

    def step(self, actions: np.ndarray) -> None:
        """Advance every car by one tick.

        Args:
            actions: (B, controls) controls in [-0.1, 1.1] (clipped); a (B,) array is
                accepted for controls=1.
        """
        a = np.asarray(actions, dtype=np.float64)
        if a.ndim == 1 and self.controls == 1 and a.shape[0] == self.batch_size:
            a = a.reshape(-1, 1)
        if a.shape != (self.batch_size, self.controls):
            raise ValueError(
                f"actions must have shape ({self.batch_size}, {self.controls}), got {a.shape}"
            )
        if not np.isfinite(a).all():
            raise ValueError("actions must be finite")
        self._kernel(self._walls, self._centre, np.ascontiguousarray(a), self._params,
                     self.position, self.heading, self.speed, self.lap_angle, self.laps,
                     self.crashes, self.crashed, self.blocked, self.tick, self.activations,
                     self.feeler_wall, self.feeler_angle, self.feeler_distance)
        self._degrade(self._all)

    def info(self, b: int | None = None) -> dict[str, Any]:
        """The state as a dict (copies): of car b, or batched arrays when b is None.

        Unlike the ``feeler_angle`` array (NaN while no wall is within the feeler's
        length), ``info["feeler_angle"]`` is :data:`NO_WALL_ANGLE` (-1) then: infos are
        compared with ``==`` (gymnasium's determinism check) and NaN != NaN.
        """
        sel: Any = slice(None) if b is None else b
        out = {
            "position": self.position[sel].copy(),
            "heading": self.heading[sel].copy(),
            "speed": self.speed[sel].copy(),
            "laps": self.laps[sel].copy(),
            "crashes": self.crashes[sel].copy(),
            "crashed": self.crashed[sel].copy(),
            "blocked": self.blocked[sel].copy(),
            "tick": self.tick[sel].copy(),
            "feeler_wall": self.feeler_wall[sel].copy(),
            "feeler_angle": np.where(self.feeler_wall[sel] >= 0, self.feeler_angle[sel],
                                     NO_WALL_ANGLE),
            "feeler_distance": self.feeler_distance[sel].copy(),
        }
        if b is not None:  # plain Python scalars for the single-car view
            out = {k: (v.item() if np.ndim(v) == 0 else v) for k, v in out.items()}
        return out


def make_car_sim(env_cfg: Any, batch_size: int, keys: np.ndarray | None = None) -> CarTrackSim:
    """Build a :class:`CarTrackSim` from a validated ``env`` config (node, mapping or
    :class:`CarTrackConfig`); ``keys``: the (B,) per-car seed keys (``BatchRNG.keys``) for
    ``sensor_noise``."""
    config = as_car_track_config(env_cfg)
    return CarTrackSim.from_config(load_track(config.track), batch_size, config, keys=keys)


def _choose_kernel(parallel: str, batch_size: int):
    """The serial or the prange kernel (``parallel``: auto, true or false)."""
    mode = str(parallel).lower()
    if mode not in ("auto", "true", "false"):
        raise ConfigError(f"env.parallel: must be auto, true or false, got {parallel!r}")
    use_parallel = mode == "true" or (
        mode == "auto" and batch_size >= PARALLEL_MIN_BATCH
        and numba.config.NUMBA_NUM_THREADS > 1
    )
    return step_parallel if use_parallel else step_serial
