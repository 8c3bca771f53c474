"""Typed config schemas and their validation right after Hydra composition.

Each config group entry (``conf/agent/raahn.yaml`` ...) carries a ``name`` that selects a
dataclass schema registered here by the module implementing it (``hebbrun/agents/raahn.py``
registers ``("agent", "raahn")``). :func:`validate_node` merges the composed node into its
schema, so an unknown key, a wrong type, a value outside its choices or below its minimum
becomes a one-line :class:`ConfigError` naming the key, before anything is created.

Schemas say more than OmegaConf can check on its own:

- **choices**: a field annotated ``Literal["code", "equation"]`` (or ``Literal[...] | None``)
  accepts only those values. OmegaConf has no Literal type, so the merge runs against a
  shadow schema with the field as ``str`` (:func:`omegaconf_schema`) and the choice is checked
  afterwards;
- **bounds**: ``field(default=..., metadata=bounds(min=1))`` (or :func:`bounded`) refuses
  smaller values (every element, for a list); ``above=0.0`` refuses values <= 0.
- **integers**: an ``int`` field refuses 1.5, "two" and booleans (OmegaConf does this; the
  message says ``must be an integer, got 1.5``).
"""

from __future__ import annotations

import dataclasses
import difflib
import re
import types
import typing
from typing import Any, Literal, Union, get_args, get_origin

from omegaconf import DictConfig, OmegaConf, open_dict
from omegaconf.errors import OmegaConfBaseException

SCHEMAS: dict[tuple[str, str], type] = {}


class ConfigError(ValueError):
    """A user-facing configuration problem; printed as one line, exit code 2."""


def register_schema(group: str, name: str):
    """Class decorator: ``cls`` is the schema of ``group`` entries whose ``name`` is ``name``.

    The schema is also stored in Hydra's ConfigStore as ``<group>/<name>_schema`` (every key
    with its default), so a group's YAML file starts from it (``defaults: [<name>_schema,
    _self_]``) and only overrides: the schema is the one source of every default, and any
    key can be overridden from the command line (``agent.learning_rate=0.5``).
    """

    def decorate(cls: type) -> type:
        if not dataclasses.is_dataclass(cls):
            raise TypeError(f"schema {cls.__name__} must be a dataclass")
        SCHEMAS[(group, name)] = cls
        _store_defaults(group, name, cls)
        return cls

    return decorate


def _store_defaults(group: str, name: str, schema: type) -> None:
    from hydra.core.config_store import ConfigStore

    # plain values, not the structured node: composed configs stay picklable (launchers), and
    # types, choices and bounds are checked by validate_node with one-line messages
    defaults = OmegaConf.to_container(OmegaConf.structured(omegaconf_schema(schema)))
    ConfigStore.instance().store(group=group, name=f"{name}_schema", node=defaults)


# --------------------------------------------------------------------------- constraints


def bounds(min: float | None = None, above: float | None = None,
           max: float | None = None) -> dict[str, float]:
    """Field metadata: value >= ``min``, value > ``above``, value <= ``max`` (each optional)."""
    return {key: value for key, value in (("min", min), ("above", above), ("max", max))
            if value is not None}


def bounded(default: Any = dataclasses.MISSING, *, default_factory: Any = dataclasses.MISSING,
            min: float | None = None, above: float | None = None,
            max: float | None = None) -> Any:
    """A dataclass field with bounds: ``ticks: int = bounded(10_000, min=1)``."""
    return dataclasses.field(default=default, default_factory=default_factory,
                             metadata=bounds(min, above, max))


def literal_choices(annotation: Any) -> tuple[Any, ...] | None:
    """The allowed values of a ``Literal[...]`` (or ``Literal[...] | None``) annotation."""
    if get_origin(annotation) is Literal:
        return get_args(annotation)
    if get_origin(annotation) in (Union, types.UnionType):
        for arg in get_args(annotation):
            if get_origin(arg) is Literal:
                return get_args(arg)
    return None


def _plain(annotation: Any) -> Any:
    """``annotation`` with any Literal replaced by the type of its first value."""
    choices = literal_choices(annotation)
    if choices is None:
        return annotation
    base = type(choices[0])
    return base | None if type(None) in get_args(annotation) else base


_SHADOWS: dict[type, type] = {}


def omegaconf_schema(schema: type) -> type:
    """``schema`` as OmegaConf can read it: Literal fields become their base type (cached)."""
    if schema in _SHADOWS:
        return _SHADOWS[schema]
    hints = typing.get_type_hints(schema)
    if all(literal_choices(hints[f.name]) is None for f in dataclasses.fields(schema)):
        _SHADOWS[schema] = schema
        return schema
    specs = []
    for f in dataclasses.fields(schema):
        kwargs: dict[str, Any] = {"metadata": f.metadata}
        if f.default is not dataclasses.MISSING:
            kwargs["default"] = f.default
        if f.default_factory is not dataclasses.MISSING:
            kwargs["default_factory"] = f.default_factory
        specs.append((f.name, _plain(hints[f.name]), dataclasses.field(**kwargs)))
    shadow = dataclasses.make_dataclass(schema.__name__, specs)
    _SHADOWS[schema] = shadow
    return shadow


def _format(value: Any) -> str:
    return f"'{value}'" if isinstance(value, str) else str(value)


def check_constraints(schema: type, node: Any, where: str) -> None:
    """Raise ConfigError for a value outside its Literal choices or its bounds.

    Args:
        schema: the dataclass schema (with its Literal annotations and bounds metadata).
        node: the merged config node (or a dict) of that schema.
        where: dotted prefix for messages (``"protocol"``, ``"arms.raahn.agent"``, ``""``).
    """
    prefix = f"{where}." if where else ""
    hints = typing.get_type_hints(schema)
    for f in dataclasses.fields(schema):
        if f.name not in node:
            continue
        value = node[f.name]
        if value is None:
            continue
        choices = literal_choices(hints[f.name])
        if choices is not None and value not in choices:
            raise ConfigError(f"{prefix}{f.name}: {_format(value)} is not one of "
                              f"{', '.join(_format(c) for c in choices)}")
        values = list(value) if isinstance(value, (list, tuple)) or OmegaConf.is_list(value) \
            else [value]
        for item in values:
            if "min" in f.metadata and item < f.metadata["min"]:
                raise ConfigError(f"{prefix}{f.name}: must be >= {f.metadata['min']}, "
                                  f"got {item}")
            if "above" in f.metadata and item <= f.metadata["above"]:
                raise ConfigError(f"{prefix}{f.name}: must be > {f.metadata['above']}, "
                                  f"got {item}")
            if "max" in f.metadata and item > f.metadata["max"]:
                raise ConfigError(f"{prefix}{f.name}: must be <= {f.metadata['max']}, "
                                  f"got {item}")


def did_you_mean(key: str, known: typing.Iterable[str]) -> str:
    """`` (did you mean 'x'?)`` for the closest known key, or an empty string."""
    close = difflib.get_close_matches(str(key), list(known), n=1, cutoff=0.6)
    return f" (did you mean '{close[0]}'?)" if close else ""


def unknown_key(key: str, fields: typing.Sequence[str], what: str = "") -> ConfigError:
    """The one-line error for an unknown ``key`` (dotted) where ``fields`` are accepted.

    ``what`` names the owner (``"agent 'raahn'"``). Used for schema merges and for Hydra's
    composition errors (``agent.etaa=0.1`` on the command line), so both read the same.
    """
    leaf = str(key).split(".")[-1]
    owner = f" for {what}" if what else ""
    accepts = f" (accepts: {', '.join(fields)})" if fields else ""
    return ConfigError(f"{key}: unknown key{owner}{did_you_mean(leaf, fields)}{accepts}")


_TYPE_NAMES = {"Integer": "an integer", "Float": "a number", "Boolean": "true or false",
               "String": "a string"}


def _type_problem(reason: str) -> str:
    """OmegaConf's type error as ``must be an integer, got 1.5`` (else its first line)."""
    converted = re.match(r"Value '(.*)' of type '(\w+)' could not be converted to (\w+)", reason)
    if converted and converted.group(3) in _TYPE_NAMES:
        value, kind = converted.group(1), converted.group(2)
        shown = f"'{value}'" if kind == "str" else value
        return f"must be {_TYPE_NAMES[converted.group(3)]}, got {shown}"
    incompatible = re.match(r"Incompatible value '(.*)' for field of type '(\w+)'", reason)
    if incompatible:
        names = {"int": "Integer", "float": "Float", "bool": "Boolean", "str": "String"}
        kind = _TYPE_NAMES.get(names.get(incompatible.group(2), ""), incompatible.group(2))
        value = "null" if incompatible.group(1) == "None" else incompatible.group(1)
        return f"must be {kind}, got {value}"
    return reason


# --------------------------------------------------------------------------- validation


def merge_into_schema(schema: type, node: Any, where: str, what: str = "") -> DictConfig:
    """``node`` merged into ``schema`` (typed, defaults filled), constraints checked.

    Args:
        schema: a dataclass schema.
        node: a DictConfig or dict.
        where: dotted location for messages ("" for the top level).
        what: how to name the schema in an unknown-key message (``"agent 'raahn'"``).

    Raises:
        ConfigError: unknown key (with a did-you-mean), wrong type, choice or bound.
    """
    prefix = f"{where}." if where else ""
    base = OmegaConf.structured(omegaconf_schema(schema))
    try:
        merged = OmegaConf.merge(base, node)
    except OmegaConfBaseException as err:
        key = getattr(err, "full_key", None) or getattr(err, "key", None) or "?"
        reason = str(err).splitlines()[0]
        if "not in" in reason or "Key '" in reason and "not" in reason:
            fields = [f.name for f in dataclasses.fields(schema)]
            raise unknown_key(f"{prefix}{key}", fields, what) from None
        raise ConfigError(f"{prefix}{key}: {_type_problem(reason)}") from None
    check_constraints(schema, merged, where)
    if omegaconf_schema(schema) is not schema:
        # the shadow class cannot be pickled (worker processes): keep the values, not the type
        merged = OmegaConf.create(OmegaConf.to_container(merged))
    OmegaConf.set_struct(merged, True)
    return merged


def validate_node(group: str, node: DictConfig, where: str | None = None) -> DictConfig:
    """Return ``node`` merged into its registered schema (typed, defaults filled).

    Args:
        group: config group ("env", "agent", "modulation", "protocol").
        node: the composed config of that group (must have a ``name``).
        where: dotted location for messages (defaults to ``group``).

    Raises:
        ConfigError: unknown name, unknown key, wrong type, a value outside its choices or
            bounds, naming the key.
    """
    where = where or group
    if node is None or "name" not in node:
        raise ConfigError(f"{where}: missing 'name' (which {group} to use)")
    name = node.name
    schema = SCHEMAS.get((group, name))
    if schema is None:
        known = sorted(n for g, n in SCHEMAS if g == group)
        raise ConfigError(f"{where}.name: unknown {group} '{name}'{did_you_mean(name, known)} "
                          f"(known: {', '.join(known)})")
    return merge_into_schema(schema, node, where, what=f"{group} '{name}'")


def schema_instance(schema: type, node: Any) -> Any:
    """The schema dataclass filled from a validated node (nested schema fields included):
    what components are built from, so that types and defaults live only in the schema
    and no component re-casts or re-defaults a value."""
    values = OmegaConf.to_container(node, resolve=True) if OmegaConf.is_config(node) else node
    hints = typing.get_type_hints(schema)
    kwargs = {}
    for item in dataclasses.fields(schema):
        if item.name not in values:
            continue
        value, kind = values[item.name], hints.get(item.name)
        if dataclasses.is_dataclass(kind) and isinstance(value, dict):
            value = schema_instance(kind, value)
        kwargs[item.name] = value
    return schema(**kwargs)


def typed(group: str, node: Any) -> Any:
    """The registered schema instance of a validated ``group`` node (see
    :func:`schema_instance`); ``node.name`` selects the schema.

    A node that already is an instance of its registered schema (a component built directly,
    ``WallAvoidance(WallAvoidanceConfig(variant="equation"), ...)``) is returned as it is.

    Raises:
        TypeError: ``node`` is a dataclass instance of another schema.
    """
    schema = SCHEMAS[(group, str(node.name))]
    if dataclasses.is_dataclass(node) and not isinstance(node, type):
        if not isinstance(node, schema):
            raise TypeError(f"{group} '{node.name}': expected a {schema.__name__}, "
                            f"got a {type(node).__name__}")
        return node
    return schema_instance(schema, node)


def prepare_inputs(group: str, node: DictConfig, cwd: Any, where: str) -> dict[str, dict]:
    """Run the schema's optional ``prepare`` hook on a validated node; returns its inputs.

    A schema class may define ``prepare(node, cwd, where) -> {name: record}`` (a staticmethod):
    it loads and checks the files the node names (tracks, saved agents), rewrites relative
    paths in ``node`` to absolute ones (resolved against ``cwd``, the directory hebbrun was
    started in) and returns one record per file (``{"path": ..., "sha256": ...}``), keyed by
    the dotted config key. It raises :class:`ConfigError` for bad input, so every input is
    checked before a run folder exists.
    """
    schema = SCHEMAS.get((group, str(node.name)))
    hook = getattr(schema, "prepare", None)
    if hook is None:
        return {}
    with open_dict(node):
        return dict(hook(node, cwd, where) or {})


def to_container(node: DictConfig) -> dict[str, Any]:
    """Plain dict of a resolved config node."""
    return OmegaConf.to_container(node, resolve=True)  # type: ignore[return-value]
