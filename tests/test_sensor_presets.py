"""The sensor degradation presets (docs/sensor-degradation.md):
arms, their names and the one env key each varies."""

from __future__ import annotations

import re
from functools import cache

import pytest
from hydra import compose, initialize_config_dir

from hebbrun.core.config import to_container, validate_node
from hebbrun.engine.cli import CONFIG_DIR, compose_group
from hebbrun.engine.experiment import build_experiment

AGENTS = {"hebbian": "wall_avoidance", "raahn": "wall_avoidance",
          "global_reward": "global_reward"}
SWEEPS = {
    # preset: (env key, label pattern, values in arm order)
    "sensor_degradation": ("sensor_length", "len{}", [350, 400, 450, 500, 550, 600, 700, 1000]),
    "sensor_noise": ("sensor_noise", "noise{}", [0, 0.05, 0.1, 0.2, 0.3]),
    "sensor_dead": ("dead_sensors", "dead{}", [[], [5], [0], [4, 6]]),
}


def label(pattern: str, value) -> str:
    if isinstance(value, list):
        return "dead_none" if not value else "dead" + "_".join(map(str, value))
    return pattern.format(value)


@cache
def group_file(group: str, option: str) -> dict:
    """The validated config of ``group=option``, as the command line would compose it."""
    return to_container(validate_node(group, compose_group(group, option)))


def build(preset: str):
    with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
        cfg = compose(config_name="config", overrides=[f"experiment={preset}"])
    return build_experiment(cfg)


@pytest.mark.parametrize("preset", SWEEPS)
def test_each_arm_is_one_agent_at_one_value_of_one_env_key(preset):
    key, pattern, values = SWEEPS[preset]
    experiment = build(preset)
    assert experiment.name == preset and experiment.repeats >= 100
    assert experiment.protocol.cfg.name == "laps" and experiment.protocol.cfg.ticks == 10_000
    assert experiment.protocol.cfg.learning
    names = [arm.name for arm in experiment.arms]
    assert names == [f"{agent}_{label(pattern, v)}" for agent in AGENTS for v in values]
    defaults = group_file("env", "car_track")
    for arm in experiment.arms:
        agent, tail = re.fullmatch(r"(hebbian|raahn|global_reward)_(.+)", arm.name).groups()
        value = values[[label(pattern, v) for v in values].index(tail)]
        # the agent and modulation are exactly the group files' (agent=..., modulation=...)
        assert to_container(arm.agent) == group_file("agent", agent)
        assert to_container(arm.modulation) == group_file("modulation", AGENTS[agent])
        # the env differs from the defaults in the track, the swept key and (global_reward)
        # the acceleration control only
        env = to_container(arm.env)
        assert env[key] == value
        assert env["track"] == "raahn"
        assert arm.inputs[f"arms.{arm.name}.env.track"]["path"].endswith("raahn.xml")
        controls = 2 if agent == "global_reward" else 1
        assert env["controls"] == controls
        differ = {k for k in env if env[k] != defaults[k]} - {"track", key, "controls"}
        assert not differ, (arm.name, differ)
