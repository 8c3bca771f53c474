"""Modulation schemes behind one interface (:mod:`hebbrun.modulation.base`): wall_avoidance
(eqs. 2-13, 2-14), global_reward (eqs. 3-1 .. 3-6, 5-1, 5-5), episodic (eqs. 5-7 .. 5-9) and
none. Importing registers them and their config schemas."""

from hebbrun.modulation.base import (
    MODULATIONS,
    Modulation,
    ModulationContext,
    build_modulation,
    register_modulation,
)
from hebbrun.modulation.episodic import (
    EpisodicConfig,
    EpisodicModulation,
    episode_global_reward,
    episodic_modulation,
)
from hebbrun.modulation.global_reward import (
    DelayedCredit,
    GlobalRewardConfig,
    GlobalRewardModulation,
    ImmediateCredit,
    global_reward,
    global_reward_modulation,
)
from hebbrun.modulation.none import NoModulation, NoModulationConfig
from hebbrun.modulation.rewards import (
    PARTICULAR_REWARDS,
    distance_speed_reward,
    eq_5_1_weights,
    front_distance_reward,
    state_norm_reward,
)
from hebbrun.modulation.wall_avoidance import (
    WallAvoidance,
    WallAvoidanceConfig,
    wall_modulation,
    wall_turn_delta,
)

__all__ = [
    "MODULATIONS", "PARTICULAR_REWARDS", "DelayedCredit", "EpisodicConfig",
    "EpisodicModulation", "GlobalRewardConfig", "GlobalRewardModulation", "ImmediateCredit",
    "Modulation", "ModulationContext", "NoModulation", "NoModulationConfig", "WallAvoidance",
    "WallAvoidanceConfig", "build_modulation", "distance_speed_reward", "episode_global_reward",
    "episodic_modulation", "eq_5_1_weights", "front_distance_reward", "global_reward",
    "global_reward_modulation", "register_modulation", "state_norm_reward", "wall_modulation",
    "wall_turn_delta",
]
