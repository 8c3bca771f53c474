"""Registries of the components (agents, modulations, protocols, envs) and loading them.

:class:`Registry` holds the components of one config group by name. :func:`load_all`
imports every component module so that its schema and component registrations run.

Extensions: modules named in the environment variable ``HEBBRUN_PLUGINS`` (comma-separated
importable module names) are imported too, so a user's own agents, modulation schemes or
protocols register exactly like the built-in ones (worker processes inherit the variable).

Schemas live beside the code they configure (``hebbrun/agents/raahn.py`` registers the
``raahn`` agent schema); this module only makes sure all of them have been imported.
"""

from __future__ import annotations

import importlib
import os
import pkgutil

from hebbrun.core.config import ConfigError, register_schema

PACKAGES = ("hebbrun.envs", "hebbrun.agents", "hebbrun.modulation", "hebbrun.protocols")

_loaded = False


class Registry(dict):
    """The components of one config group by name (agents, modulations, protocols): a class
    registers itself with its ``name`` and its ``config_class`` schema (register_schema)."""

    def __init__(self, group: str, kind: str, missing: str) -> None:
        super().__init__()
        self.group, self.kind, self.missing = group, kind, missing

    def register(self, cls: type) -> type:
        """Class decorator: make ``cls`` (and its config schema) available as ``cls.name``."""
        if not getattr(cls, "name", None) or getattr(cls, "config_class", None) is None:
            raise TypeError(f"{self.kind} {cls.__name__} needs a name and a config_class")
        register_schema(self.group, cls.name)(cls.config_class)
        self[cls.name] = cls
        return cls

    def lookup(self, name: str, where: str) -> type:
        """The registered class of ``name``.

        Raises:
            ConfigError: ``name`` has a config schema but no registered class.
        """
        if name not in self:
            raise ConfigError(f"{where}.name: {self.kind} '{name}' {self.missing}")
        return self[name]


def load_all() -> None:
    """Import all modules of the component packages (once)."""
    global _loaded
    if _loaded:
        return
    for package_name in PACKAGES:
        package = importlib.import_module(package_name)
        for module in pkgutil.iter_modules(package.__path__):
            importlib.import_module(f"{package_name}.{module.name}")
    for plugin in filter(None, (p.strip() for p in os.environ.get("HEBBRUN_PLUGINS",
                                                                   "").split(","))):
        try:
            importlib.import_module(plugin)
        except ImportError as err:  # a typo in the variable, or the plugin's own import
            raise ConfigError(f"HEBBRUN_PLUGINS: cannot import {plugin!r} "
                              f"({str(err).splitlines()[0] if str(err) else type(err).__name__})"
                              ) from None
    _loaded = True
