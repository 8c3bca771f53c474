"""Pooling and labelling runs by their flat configs.

The report compares runs by their resolved configs (:mod:`hebbrun.core.flat`, per arm
:mod:`hebbrun.engine.run_configs`): runs whose configs agree in every key except the ones in
:data:`POOLING_IGNORED` are one sample (a ``-m seed=0,1,2`` sweep), and the keys that
differ label the groups.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from typing import Any

from hebbrun.core.flat import flatten, format_value, freeze  # noqa: F401  (the report's helpers)
from hebbrun.engine.run_configs import arm_configs, flat_arm_configs  # noqa: F401

#: Keys that do not change what a run measures: the root seed (one draw of the sample),
#: the number of repeats (the sample size), and where and how the runner ran.
POOLING_IGNORED = ("seed", "repeats", "runner", "hydra", "objective")


def ignored_key(key: str, ignored: Iterable[str]) -> bool:
    """``key`` is one of ``ignored`` or below one of them."""
    return any(key == prefix or key.startswith(prefix + ".") for prefix in ignored)


def pooling_key(config: Mapping[str, Any]) -> tuple[tuple[str, Any], ...]:
    """The flattened config without :data:`POOLING_IGNORED`: equal keys pool."""
    flat = flatten(config)
    return tuple(sorted((k, v) for k, v in flat.items() if not ignored_key(k, POOLING_IGNORED)))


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


def label(flat: Mapping[str, Any], keys: Iterable[str]) -> str:
    """``env.sensor_length=450, agent.learning_rate=0.5`` for the given keys (absent: -)."""
    return ", ".join(f"{k}={format_value(flat[k]) if k in flat else '-'}" for k in keys)
