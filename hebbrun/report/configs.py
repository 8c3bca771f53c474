"""A run's ``config.yaml`` as flat ``dotted.key -> value`` pairs, per run and per arm.

The report compares runs by their resolved configs: runs whose configs agree in every key
except the ones in :data:`POOLING_IGNORED` are one sample (a ``-m seed=0,1,2`` sweep), and
the keys that differ label the groups. Per arm, the ``agent``, ``modulation`` and ``env``
nodes are resolved exactly as the runner built the arm (:func:`hebbrun.engine.experiment.
build_arms`: an arm's node is merged over the top-level one when it names the same
component, and replaces it when it names another).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from typing import Any

from omegaconf import OmegaConf

from hebbrun.engine.experiment import ARM_KEYS, _merge_component

#: Keys that do not change what a run measures: the root seed (one draw of the sample),
#: the number of repeats (the sample size), and where and how the runner ran.
POOLING_IGNORED = ("seed", "repeats", "runner", "hydra", "objective")


def freeze(value: Any) -> Any:
    """A hashable form of a config value: lists become tuples (``dead_sensors: [4, 6]``)."""
    if isinstance(value, list | tuple):
        return tuple(freeze(v) for v in value)
    if isinstance(value, Mapping):
        return tuple(sorted((str(k), freeze(v)) for k, v in value.items()))
    return value


def flatten(node: Mapping[str, Any] | None, prefix: str = "") -> dict[str, Any]:
    """``{"agent": {"learning_rate": 1.0}}`` -> ``{"agent.learning_rate": 1.0}`` (lists are
    kept whole, as tuples; empty mappings give no key)."""
    flat: dict[str, Any] = {}
    for key, value in (node or {}).items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            flat.update(flatten(value, f"{name}."))
        else:
            flat[name] = freeze(value)
    return flat


def ignored_key(key: str, ignored: Iterable[str]) -> bool:
    return any(key == prefix or key.startswith(prefix + ".") for prefix in ignored)


def pooling_key(config: Mapping[str, Any]) -> tuple[tuple[str, Any], ...]:
    """The flattened config without :data:`POOLING_IGNORED`: equal keys pool."""
    flat = flatten(config)
    return tuple(sorted((k, v) for k, v in flat.items() if not ignored_key(k, POOLING_IGNORED)))


def arm_configs(config: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    """Per arm, the resolved ``agent``, ``modulation`` and ``env`` nodes as plain dicts.

    With no ``arms`` the experiment has one arm named after the agent (as the runner does).
    """
    specs = config.get("arms") or {}
    top = {group: config.get(group) or {} for group in ARM_KEYS}
    if not specs:
        return {str(top["agent"].get("name", "arm")): {g: dict(top[g]) for g in ARM_KEYS}}
    resolved = {}
    for name, spec in specs.items():
        spec = spec or {}
        nodes = {}
        for group in ARM_KEYS:
            override = spec.get(group)
            merged = _merge_component(group, OmegaConf.create(dict(top[group])),
                                      None if override is None else OmegaConf.create(override))
            nodes[group] = OmegaConf.to_container(merged)
        resolved[str(name)] = nodes
    return resolved


def flat_arm_configs(config: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    """Per arm, the resolved arm nodes and the rest of the config (without ``arms``,
    ``runner`` and ``hydra``) as one flat dict: the columns of :func:`hebbrun.load`."""
    rest = {k: v for k, v in config.items() if k not in (*ARM_KEYS, "arms", "runner", "hydra")}
    common = flatten(rest)
    return {arm: {**common, **flatten(nodes)} for arm, nodes in arm_configs(config).items()}


def differing_keys(flats: list[Mapping[str, Any]]) -> list[str]:
    """Keys whose value differs between the flat configs (absent counts as a value), sorted."""
    if len(flats) < 2:
        return []
    keys = sorted(set().union(*flats))
    missing = object()
    return [k for k in keys if len({_hashable(f.get(k, missing)) for f in flats}) > 1]


def _hashable(value: Any) -> Any:
    if isinstance(value, float) and math.isnan(value):
        return "nan"
    return value


def format_value(value: Any) -> str:
    """A config value as printed in labels: ``[4, 6]`` for lists, ``none`` for None."""
    if value is None:
        return "none"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, tuple):
        return "[" + ", ".join(format_value(v) for v in value) + "]"
    if isinstance(value, float) and value.is_integer() and abs(value) < 1e15:
        return f"{value:g}"
    return str(value)


def label(flat: Mapping[str, Any], keys: Iterable[str]) -> str:
    """``env.sensor_length=450, agent.learning_rate=0.5`` for the given keys (absent: -)."""
    return ", ".join(f"{k}={format_value(flat[k]) if k in flat else '-'}" for k in keys)
