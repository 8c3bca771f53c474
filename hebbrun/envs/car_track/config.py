"""The car track's config schema (``conf/env/car_track.yaml``).

Every key, its meaning and its default live in :class:`CarTrackConfig`; the simulation
(:mod:`hebbrun.envs.car_track.sim`) is built from the validated dataclass and checks nothing
the schema checked (:func:`car_track_config` validates keyword fields given in Python).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hebbrun.core.config import (
    ConfigError,
    bounded,
    merge_into_schema,
    register_schema,
    schema_instance,
)
from hebbrun.envs.tracks import BUILTIN_TRACKS, load_track_file

ACTION_LOW = -0.1
ACTION_HIGH = 1.1


@register_schema("env", "car_track")
@dataclass
class CarTrackConfig:
    """Config schema of ``conf/env/car_track.yaml`` (defaults = thesis/RAAHN simulation)."""

    name: str = "car_track"
    #: Built-in track (raahn = the original RAAHN map, cross, oval, clover) or a path to a
    #: RAAHN .xml or plain .yaml/.json map
    #: (relative paths resolve against the directory hebbrun was started in)
    track: str = "cross"
    #: 1 = steering only (speed stays at its maximum); 2 = steering + acceleration
    controls: int = bounded(1, min=1, max=2)
    #: Gymnasium views only: truncate an episode after this many ticks (0 = never)
    max_ticks: int = bounded(10000, min=0)
    #: Gymnasium views only: end the episode at the first crash
    terminate_on_crash: bool = False
    #: Number of rangefinders
    n_sensors: int = bounded(11, min=1)
    #: Rangefinder length (activation = (length - distance) / length)
    sensor_length: float = bounded(350.0, above=0.0)
    #: Direction of rangefinder 0 relative to the heading (-90 = left)
    sensor_offset: float = -90.0
    #: Angle between neighbouring rangefinders
    sensor_spacing: float = 18.0
    #: Additive Gaussian noise on every rangefinder activation: SD in activation units (0 =
    #: off). Drawn per car and observation from the seed's own stream; the noisy activation
    #: is clipped to [0, 1]. The agent observes (and the particular reward eq. 5-1 uses) the
    #: degraded activations; the modulation feeler is not a rangefinder and stays exact.
    sensor_noise: float = bounded(0.0, min=0.0)
    #: Dead rangefinders: indices (0 .. n_sensors-1) that always read 0, noise or not
    dead_sensors: list[int] = bounded(default_factory=list, min=0)
    #: Length of the modulation feeler (ray along the heading)
    feeler_length: float = bounded(400.0, above=0.0)
    #: Largest heading change per tick: heading += 2*max_turn*u - max_turn
    max_turn: float = 2.0
    #: Largest speed_x change per tick: speed_x += 2*acceleration*u - acceleration
    acceleration: float = 0.08
    #: Bounds of speed_x (speed_y = speed_y_ratio * speed_x); min_speed <= max_speed
    min_speed: float = bounded(10.0, above=0.0)
    max_speed: float = bounded(15.0, above=0.0)
    speed_y_ratio: float = bounded(0.8, above=0.0)
    #: controls=2: a crash sets speed_x to min_speed
    crash_resets_speed: bool = True
    #: Batched simulation on both cores: auto (from 16 cars on), true, or false (one core; use
    #: it when worker processes already occupy the cores)
    parallel: str = "auto"

    def check(self, where: str = "env") -> CarTrackConfig:
        """The checks that involve several fields (the schema checks each field alone):
        ``dead_sensors`` against ``n_sensors``, ``min_speed <= max_speed``, a finite
        ``sensor_noise``. Returns self."""
        check_dead_sensors(self.dead_sensors, self.n_sensors, f"{where}.dead_sensors")
        if not self.min_speed <= self.max_speed:
            raise ConfigError(f"{where}.min_speed: must be <= {where}.max_speed "
                              f"({self.max_speed}), got {self.min_speed}")
        if not math.isfinite(self.sensor_noise):
            raise ConfigError(f"{where}.sensor_noise: must be finite, got {self.sensor_noise}")
        return self

    @staticmethod
    def prepare(node: Any, cwd: Any, where: str) -> dict[str, dict[str, str]]:
        """Load and check the track before anything runs (hebbrun.core.config.prepare_inputs):
        a relative path becomes absolute (against ``cwd``); the loaded track is cached by
        content, so the run uses this very object. Also runs :meth:`check`. Returns the
        track file's record (resolved path and sha256 of its content) under
        ``<where>.track``."""
        spec = str(node.track)
        _track, path, digest = load_track_file(spec, Path(cwd))  # ConfigError when broken
        if spec not in BUILTIN_TRACKS:
            node.track = str(path)
        schema_instance(CarTrackConfig, node).check(where)
        return {f"{where}.track": {"spec": spec, "path": str(path), "sha256": digest}}


def car_track_config(where: str = "env", **fields: Any) -> CarTrackConfig:
    """A validated :class:`CarTrackConfig` from keyword fields (for envs and sims built in
    Python: the same one-line ConfigErrors as a YAML config)."""
    node = merge_into_schema(CarTrackConfig, {"name": "car_track", **fields}, where,
                             what="env 'car_track'")
    return schema_instance(CarTrackConfig, node).check(where)


def as_car_track_config(cfg: Any) -> CarTrackConfig:
    """The :class:`CarTrackConfig` of a validated config node, mapping or the dataclass."""
    if isinstance(cfg, CarTrackConfig):
        return cfg
    return schema_instance(CarTrackConfig, cfg)


def check_dead_sensors(dead: Any, n_sensors: int, where: str = "env.dead_sensors") -> list[int]:
    """The dead rangefinder indices as a list; ConfigError for an index outside
    0 .. n_sensors-1 or one listed twice."""
    indices = [int(i) for i in (dead or [])]
    for i in indices:
        if not 0 <= i < n_sensors:
            raise ConfigError(f"{where}: index {i} is not a rangefinder "
                              f"(n_sensors={n_sensors}: indices 0 .. {n_sensors - 1})")
    if len(set(indices)) != len(indices):
        twice = sorted({i for i in indices if indices.count(i) > 1})
        raise ConfigError(f"{where}: index {twice[0]} is listed twice")
    return indices
