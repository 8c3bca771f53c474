"""Configs as flat ``dotted.key -> value`` pairs (plain dicts in, plain dicts out).

Runs are compared by their resolved configs: the end-of-run summary and the report check a
run against the published scale key by key, and the report pools and labels runs by the
keys in which they differ. Lists become tuples so that values are hashable.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any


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
