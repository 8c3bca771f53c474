"""The contract between the runner and a protocol.

The runner turns an experiment into arms x repeats. For each arm it hands a protocol a
batch of jobs (repeats of that arm, each with its own seed) and writes what the protocol
yields. A protocol never writes files itself; it yields one :class:`RepeatResult` per
repeat as soon as that repeat is finished, so a killed run loses at most the repeats in
progress.

Metric rows must be deterministic functions of (config, seed): wall-clock times go into
``RepeatResult.timing`` only (written to ``timings.csv``), never into metric rows.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from omegaconf import DictConfig

from hebbrun.core.registry import Registry
from hebbrun.core.rng import BatchRNG, keys_from_seeds
from hebbrun.engine.results import RepeatResult  # noqa: F401  (re-exported for plugins)


@dataclass
class Arm:
    """One compared variant: an agent with its modulation on an env (all resolved configs).

    ``inputs`` records every file the arm reads, by content (``{"env.track": {"path": ...,
    "sha256": ...}}``), as returned by the schemas' ``prepare`` hooks when the arm was built;
    the manifest stores it and a resume compares it.
    """

    name: str
    index: int
    env: DictConfig
    agent: DictConfig
    modulation: DictConfig
    inputs: dict[str, dict[str, str]] = field(default_factory=dict)


@dataclass
class Job:
    """One (arm, repeat) pair with its independent seed stream."""

    arm: Arm
    repeat: int
    seed: np.random.SeedSequence

    @property
    def seed_entropy(self) -> str:
        """Printable identity of the seed stream (root entropy and spawn key)."""
        return f"{self.seed.entropy}:{'-'.join(map(str, self.seed.spawn_key))}"


ProgressFactory = Callable[..., Any]  # tqdm-like: progress(iterable=None, total=, desc=, unit=)


class Protocol(ABC):
    """Base class of every protocol (laps, crash_count, angle_sweep, ...).

    Subclasses declare their CSV columns (the schema documented in results/README.md and
    checked by tests) and implement :meth:`run`.
    """

    #: registry name, used as ``protocol.name`` in configs
    name: str = ""
    #: dataclass schema of the protocol's config node (registered with the protocol)
    config_class: type | None = None
    #: metric columns of episodes.csv after the key columns (arm, repeat, episode)
    episode_columns: tuple[str, ...] = ()
    #: metric columns of runs.csv after the key columns (arm, repeat, seed, status)
    run_columns: tuple[str, ...] = ()
    #: extra per-repeat tables: file stem -> metric columns after (arm, repeat)
    extra_tables: dict[str, tuple[str, ...]] = {}
    #: runs.csv columns that summarise a run (the end-of-run table: mean, 95 % CI, n)
    headline: tuple[str, ...] = ()
    #: default objective returned to sweepers (Optuna): ``<runs.csv column>:<aggregate>``
    objective: str = ""

    def __init__(self, cfg: DictConfig) -> None:
        self.cfg = cfg

    @abstractmethod
    def budget(self, arm: Arm) -> int:
        """Upper bound of env ticks (or steps) one repeat of ``arm`` simulates (dry run)."""

    @abstractmethod
    def run(
        self, arm: Arm, jobs: list[Job], progress: ProgressFactory
    ) -> Iterator[RepeatResult]:
        """Run the repeats in ``jobs`` (all of ``arm``) batched; yield each as it finishes."""

    def check_arm(self, arm: Arm) -> None:  # noqa: B027 (optional hook, default accepts)
        """Raise :class:`hebbrun.core.config.ConfigError` if this protocol cannot run ``arm``."""

    def check_arms(self, arms: list[Arm]) -> None:  # noqa: B027 (optional hook)
        """Raise ConfigError for a problem that involves the whole list of arms."""

    @staticmethod
    def batch_rng(jobs: list[Job]) -> BatchRNG:
        """The per-seed random streams of a batch of jobs."""
        return BatchRNG(keys_from_seeds([job.seed for job in jobs]))


PROTOCOLS = Registry("protocol", "protocol", "has no implementation "
                     "(hebbrun.protocols.register_protocol)")


def register_protocol(cls: type[Protocol]) -> type[Protocol]:
    """Class decorator: make a protocol (and its config schema) available under ``cls.name``."""
    return PROTOCOLS.register(cls)
