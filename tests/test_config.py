"""Schema validation: Literal choices, bounds, integers, did-you-mean, pickling; components
built from the schema instance (core.config.typed)."""

from __future__ import annotations

import pickle
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import pytest
from omegaconf import OmegaConf

from hebbrun.core import registry
from hebbrun.core.config import ConfigError, bounded, merge_into_schema, typed, validate_node


@dataclass
class Example:
    name: str = "example"
    variant: Literal["code", "equation"] = "code"
    optional_choice: Literal["a", "b"] | None = None
    ticks: int = bounded(10, min=1)
    rate: float = bounded(0.5, above=0.0, max=1.0)
    sizes: list[int] = bounded(default_factory=lambda: [3, 4], min=1)
    plain: list[int] = field(default_factory=list)


def merge(**values):
    return merge_into_schema(Example, OmegaConf.create(values), "thing", what="thing 'example'")


def test_defaults_and_valid_values_pass():
    node = merge(variant="equation", optional_choice="b", ticks=3, rate=1.0, sizes=[1])
    assert (node.variant, node.optional_choice, node.ticks, node.rate) == ("equation", "b", 3, 1.0)
    assert merge().optional_choice is None


@pytest.mark.parametrize(("values", "message"), [
    ({"variant": "eq"}, "thing.variant: 'eq' is not one of 'code', 'equation'"),
    ({"optional_choice": "c"}, "thing.optional_choice: 'c' is not one of 'a', 'b'"),
    ({"ticks": 0}, "thing.ticks: must be >= 1, got 0"),
    ({"rate": 0.0}, "thing.rate: must be > 0.0, got 0.0"),
    ({"rate": 1.5}, "thing.rate: must be <= 1.0, got 1.5"),
    ({"sizes": [2, 0]}, "thing.sizes: must be >= 1, got 0"),
])
def test_choices_and_bounds_are_one_line_errors_naming_the_key(values, message):
    with pytest.raises(ConfigError) as caught:
        merge(**values)
    assert str(caught.value) == message


@pytest.mark.parametrize("value", [1.5, "two", True])
def test_integer_fields_take_integers_only(value):
    with pytest.raises(ConfigError, match=r"^thing\.ticks: "):
        merge(ticks=value)


def test_unknown_key_suggests_the_closest_one():
    with pytest.raises(ConfigError) as caught:
        merge(tiks=3)
    assert str(caught.value).startswith(
        "thing.tiks: unknown key for thing 'example' (did you mean 'ticks'?) (accepts: name,")


def test_unknown_component_name_suggests_the_closest_one():
    registry.load_all()
    with pytest.raises(ConfigError, match=r"agent.name: unknown agent 'rahn' \(did you mean "
                                          r"'raahn'\?\)"):
        validate_node("agent", OmegaConf.create({"name": "rahn"}))


def test_registered_choice_fields_are_checked_and_nodes_pickle():
    registry.load_all()
    with pytest.raises(ConfigError, match=r"^modulation.variant: 'eqn' is not one of"):
        validate_node("modulation", OmegaConf.create({"name": "wall_avoidance",
                                                      "variant": "eqn"}))
    node = validate_node("modulation", OmegaConf.create({"name": "wall_avoidance"}))
    assert pickle.loads(pickle.dumps(node)) == node  # worker processes receive arms


def test_group_yaml_files_only_select_their_schema_and_override():
    """One source per default: a group file named after its schema restates no default,
    and composing any group file gives every key of its schema."""
    import yaml
    from hydra import compose, initialize_config_dir

    from hebbrun.core.config import SCHEMAS, omegaconf_schema
    from hebbrun.engine.cli import CONFIG_DIR

    root = Path(CONFIG_DIR)
    checked = 0
    for group in ("agent", "modulation", "protocol", "env"):
        for path in sorted((root / group).glob("*.yaml")):
            data = yaml.safe_load(path.read_text())
            name = data["name"]
            assert data["defaults"] == [f"{name}_schema", "_self_"], path
            schema_defaults = OmegaConf.to_container(
                OmegaConf.structured(omegaconf_schema(SCHEMAS[(group, name)])))
            restated = {k for k, v in data.items()
                        if k not in ("defaults", "name") and schema_defaults.get(k) == v}
            assert not restated, f"{path} restates schema defaults {sorted(restated)}"
            with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
                composed = compose("config", overrides=[f"{group}={path.stem}"])[group]
            assert set(composed) == set(schema_defaults), path
            checked += 1
    assert checked >= 20


def test_typed_gives_the_schema_instance_of_a_validated_node():
    """One source per default: typed() fills the registered dataclass from the validated
    node, so values keep the schema's types (1 -> 1.0 for a float) and unset keys are the
    schema's defaults; an instance of the schema passes through, another schema's does not."""
    registry.load_all()
    from hebbrun.agents import RaahnConfig, SignNetConfig
    from hebbrun.modulation import GlobalRewardConfig

    node = validate_node("agent", OmegaConf.create({"name": "raahn", "learning_rate": 1,
                                                    "features": 3}))
    config = typed("agent", node)
    assert isinstance(config, RaahnConfig)
    assert config == RaahnConfig(learning_rate=1.0, features=3)
    assert isinstance(config.learning_rate, float) and config.buffer_capacity == 500
    sign_net = typed("agent", validate_node("agent", OmegaConf.create({"name": "sign_net"})))
    assert sign_net.hidden == [12, 24] and sign_net.weight_noise == [0.0, 0.0, 0.1]
    assert typed("agent", config) is config
    direct = GlobalRewardConfig(horizon=3)
    assert typed("modulation", direct) is direct
    with pytest.raises(TypeError, match="expected a RaahnConfig, got a SignNetConfig"):
        typed("agent", SignNetConfig(name="raahn"))


def test_learners_and_modulations_are_built_from_the_schema_instance():
    """A learner built from a validated node and one built from the same schema instance
    hold the instance's values and draw the same weights; the modulation holds its own."""
    import numpy as np

    from hebbrun.agents import HebbianConfig
    from hebbrun.core.declarations import env_declaration
    from hebbrun.core.rng import BatchRNG
    from hebbrun.engine.assembly import build_learner
    from hebbrun.modulation import EpisodicConfig

    registry.load_all()
    cartpole = env_declaration(OmegaConf.create({"name": "cartpole"}))
    node = validate_node("agent", OmegaConf.create({"name": "hebbian", "weight_cap": 5.0}))
    modulation = validate_node("modulation", OmegaConf.create({"name": "episodic",
                                                               "perfect_steps": 500}))
    learners = [build_learner(agent, modulation, cartpole, 2,
                              BatchRNG(np.array([1, 2], dtype=np.uint64)))
                for agent in (node, HebbianConfig(weight_cap=5.0))]
    for learner in learners:
        assert learner.config == HebbianConfig(weight_cap=5.0)
        assert learner.scheme.cfg == EpisodicConfig(perfect_steps=500)
    np.testing.assert_array_equal(learners[0].output, learners[1].output)
