"""A run folder's ``config.yaml`` per arm: the ``agent``, ``modulation`` and ``env`` nodes
resolved exactly as the runner built the arms (:func:`hebbrun.engine.experiment.build_arms`:
an arm's node is merged over the top-level one when it names the same component, and
replaces it when it names another).

Read by the end-of-run summary (the published-scale check looks at every arm) and by the
report (pooling, labels, :func:`hebbrun.load`'s config columns).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from omegaconf import OmegaConf

from hebbrun.core.flat import flatten
from hebbrun.engine.experiment import ARM_KEYS, merge_component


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
            merged = merge_component(group, OmegaConf.create(dict(top[group])),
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
