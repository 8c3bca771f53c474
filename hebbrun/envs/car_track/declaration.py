"""What the car track declares to protocols and learners (:class:`EnvDeclaration`)."""

from __future__ import annotations

from dataclasses import asdict
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from hebbrun.core.declarations import (
    TICK_SIM,
    EnvDeclaration,
    config_value,
    register_env_declaration,
)
from hebbrun.envs.car_track.config import (
    ACTION_HIGH,
    ACTION_LOW,
    CarTrackConfig,
    as_car_track_config,
)
from hebbrun.envs.car_track.sim import CarTrackSim, make_car_sim


def track_label(track: str) -> str:
    """A track spec as a short name: a built-in's name, a map file's stem."""
    return Path(track).stem if "/" in track or "." in track else track


def _make_sim(cfg: dict[str, Any], batch_size: int,
              keys: np.ndarray | None = None) -> CarTrackSim:
    return make_car_sim(cfg, batch_size, keys=keys)


@register_env_declaration("car_track")
def car_track_declaration(cfg: Any) -> EnvDeclaration:
    """What the car track offers a learner: the rangefinders (``n_sensors``), ``controls``
    continuous controls in [0, 1] (clipped to [ACTION_LOW, ACTION_HIGH]); per-tick signals
    speed, heading and the modulation feeler's wall; the walls as static data; particular
    rewards eq. 5-1 (first: ``auto``) and eq. 3-5; a batched tick simulation (capability
    ``tick_sim``): the car protocols decide episode ends themselves and pass their own
    per-step reward to learners that read one."""
    track = str(config_value(cfg, "track", CarTrackConfig.track))
    values = None if isinstance(cfg, str) else asdict(as_car_track_config(cfg))
    return EnvDeclaration(
        name=str(config_value(cfg, "name", "car_track")),
        observation_dim=int(config_value(cfg, "n_sensors", CarTrackConfig.n_sensors)),
        action="continuous", action_dim=int(config_value(cfg, "controls", 1)),
        signals=frozenset({"speed", "heading", "feeler_wall"}),
        statics=frozenset({"walls"}), rewards=("distance_speed", "front_distance"),
        episode_reward=True, action_bounds=(ACTION_LOW, ACTION_HIGH),
        capabilities=frozenset({TICK_SIM}),
        make_sim=None if values is None else partial(_make_sim, values),
        variant_keys=("track",), label=track_label(track))
