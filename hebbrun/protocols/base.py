"""The contract between the runner and a protocol.

The runner turns an experiment into arms x repeats. For each arm it hands a protocol a
batch of jobs (repeats of that arm, each with its own seed) and writes what the protocol
yields. A protocol never writes files itself; it yields one :class:`RepeatResult` per
repeat as soon as that repeat is finished, so a killed run loses at most the repeats in
progress.

Metric rows must be deterministic functions of (config, seed): wall-clock times go into
``RepeatResult.timing`` only (written to ``timings.csv``), never into metric rows.

What a protocol writes is declared once, in its :class:`ReportContract`: the columns and
types of each CSV, the headline metrics, the default objective and the stuck / failed rules.
The runner writes its CSVs from it and records it in the run's manifest (as data), and the
report reads it from there, so any protocol gets a report section without code in
``hebbrun/report``. A protocol that wants its own tables or figures names a
:class:`ProtocolReport` in :attr:`Protocol.report` (``"module:attribute"``, imported only
when a report is built, so a run never loads the plotting code).
"""

from __future__ import annotations

import importlib
from abc import ABC, abstractmethod
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
from omegaconf import DictConfig

from hebbrun.core.registry import Registry
from hebbrun.core.rng import BatchRNG, keys_from_seeds
from hebbrun.engine.results import (  # RepeatResult: re-exported for plugins
    EPISODE_KEYS,
    RUN_KEYS,
    TABLE_KEYS,
    RepeatResult,  # noqa: F401
)

#: the column types a contract may declare, by the name the manifest records
COLUMN_TYPES: dict[str, type] = {"int": int, "float": float, "bool": bool, "str": str}
_TYPE_NAMES = {kind: name for name, kind in COLUMN_TYPES.items()}
#: what a share rule tests: a runs.csv value is false, below or at least a threshold
RULE_TESTS = ("false", "below", "at_least")
RULE_KINDS = ("stuck", "failed")


def columns(*names: str, **types: type) -> dict[str, type]:
    """Columns in order, ``float`` unless given: ``columns("ticks", "laps", ticks=int)``."""
    unknown = sorted(set(types) - set(names))
    if unknown:
        raise TypeError(f"columns: types given for columns not listed: {', '.join(unknown)}")
    return {name: types.get(name, float) for name in names}


#: the range a metric's values lie in: (lowest, highest), None for no bound
Range = tuple[float | None, float | None]
#: a count or another quantity that cannot be negative (laps, crashes, ticks)
NONNEGATIVE: Range = (0.0, None)
#: a fraction (an accuracy, a share)
FRACTION: Range = (0.0, 1.0)
#: a percentage (the BSc thesis's accuracies)
PERCENT: Range = (0.0, 100.0)


def nonnegative(*names: str) -> dict[str, Range]:
    """``ranges`` entries: each column cannot be negative (``nonnegative("laps")``)."""
    return {name: NONNEGATIVE for name in names}


@dataclass(frozen=True)
class ShareRule:
    """A per-run flag the report counts beside a metric: k of n runs stuck (or failed),
    with the Clopper-Pearson interval of the share.

    The flag of a run is ``column`` of its runs.csv row tested by ``test`` (``false``:
    the value is 0 or empty; ``below`` / ``at_least``: compared with ``threshold``); with
    ``over`` it is instead ``column / over`` of the run's last episode in episodes.csv (e.g.
    the share of blocked ticks). ``threshold`` is a number or the name of a suite definition
    (``definitions.stuck_laps`` of ``hebbrun/suites/msc.yaml``); a rule whose definition no
    suite gives does not apply.

    Attributes:
        kind: ``stuck`` or ``failed``: the column of the summary table it fills.
        metric: the runs.csv metric whose rows show the share.
        column: the runs.csv column tested (with ``over``: the episodes.csv numerator).
        test: one of :data:`RULE_TESTS`.
        threshold: the number, or the suite definition holding it.
        over: the episodes.csv denominator of a last-episode ratio.
        what: what the flag means, printed under the table (``{threshold}`` is filled in,
            format specs allowed: ``{threshold:.0%}``).
    """

    kind: str
    metric: str
    column: str
    test: str
    threshold: str | float | None = None
    over: str | None = None
    what: str = ""

    @classmethod
    def failed_unless(cls, column: str, metric: str, what: str) -> ShareRule:
        """Failed when the runs.csv ``column`` is false (e.g. ``success``)."""
        return cls("failed", metric, column, "false", what=what)

    @classmethod
    def stuck_below(cls, metric: str, threshold: str | float, what: str) -> ShareRule:
        """Stuck when ``metric`` is below ``threshold`` (e.g. ``stuck_laps``)."""
        return cls("stuck", metric, metric, "below", threshold, what=what)

    @classmethod
    def stuck_last_episode(cls, metric: str, column: str, over: str,
                           threshold: str | float, what: str) -> ShareRule:
        """Stuck when ``column / over`` of the last episode is at least ``threshold``."""
        return cls("stuck", metric, column, "at_least", threshold, over, what)


@dataclass(frozen=True)
class ReportContract:
    """What a protocol writes: the CSVs' columns and types, and how to summarise them.

    Columns are the metric columns after the key columns the runner adds (episodes.csv:
    arm, repeat, episode; runs.csv: arm, repeat, seed, status; extra tables: arm, repeat),
    each with its type: ``int``, ``float``, ``bool`` (written 0/1; a runs.csv bool column
    is summarised as a share) or ``str``. The contract is data only: the runner records it
    in the manifest (:meth:`to_manifest`) and the report reads it back (:meth:`from_manifest`).

    Attributes:
        episodes: episodes.csv metric columns -> type.
        runs: runs.csv metric columns -> type.
        tables: extra per-repeat tables: file stem -> metric columns -> type.
        headline: runs.csv columns that summarise a run (the end-of-run table, the report's
            generic summary table: mean with the t interval, or a share).
        objective: default objective returned to sweepers: ``<runs.csv column>:<aggregate>``.
        rules: the stuck / failed flags the summary tables count.
        ranges: metric column -> (lowest, highest) its values can take (None: no bound); the
            report clips a mean's interval to it (a count's band never goes below 0).
            ``int`` columns are counts: (0, None) unless given here.
        censored: runs.csv time-to-event column -> (its event column, the config key of the
            budget): a run whose event column is false never got there and is censored at the
            budget (e.g. crash_count's ``episodes_to_success`` -> (``success``,
            ``protocol.max_episodes``)); the end-of-run table gives such a column's
            Kaplan-Meier median beside the mean over the runs that got there.
    """

    episodes: Mapping[str, type] = field(default_factory=dict)
    runs: Mapping[str, type] = field(default_factory=dict)
    tables: Mapping[str, Mapping[str, type]] = field(default_factory=dict)
    headline: tuple[str, ...] = ()
    objective: str = ""
    rules: tuple[ShareRule, ...] = ()
    ranges: Mapping[str, Range] = field(default_factory=dict)
    censored: Mapping[str, tuple[str, str]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for where, table in self.metric_tables().items():
            for column, kind in table.items():
                if kind not in _TYPE_NAMES:
                    raise TypeError(f"contract {where}.{column}: type {kind!r} is not one of "
                                    f"{', '.join(COLUMN_TYPES)}")
        missing = [m for m in self.headline if m not in self.runs]
        missing += [r.metric for r in self.rules if r.metric not in self.runs]
        if missing:
            raise TypeError(f"contract: {', '.join(missing)} not runs.csv columns")
        declared = {c for table in self.metric_tables().values() for c in table}
        unknown = sorted(set(self.ranges) - declared)
        if unknown:
            raise TypeError(f"contract ranges: {', '.join(unknown)} not metric columns")
        for column, (low, high) in self.ranges.items():
            if low is not None and high is not None and low > high:
                raise TypeError(f"contract ranges.{column}: lowest {low} above highest {high}")
        for column, (event, _budget) in self.censored.items():
            if column not in self.runs or self.runs.get(event) is not bool:
                raise TypeError(f"contract censored.{column}: needs a runs.csv column and a "
                                f"bool runs.csv event column, got {event!r}")
        for rule in self.rules:
            if rule.kind not in RULE_KINDS or rule.test not in RULE_TESTS:
                raise TypeError(f"contract rule {rule}: kind one of {RULE_KINDS}, test one "
                                f"of {RULE_TESTS}")

    def metric_tables(self) -> dict[str, Mapping[str, type]]:
        """Every CSV's metric columns by file stem (episodes, runs, extra tables)."""
        return {"episodes": self.episodes, "runs": self.runs, **self.tables}

    def columns(self, table: str) -> tuple[str, ...]:
        """Header of ``<table>.csv``: the key columns, then the metric columns."""
        keys = {"episodes": EPISODE_KEYS, "runs": RUN_KEYS}.get(table, TABLE_KEYS)
        return (*keys, *self.metric_tables()[table])

    @property
    def binary(self) -> tuple[str, ...]:
        """runs.csv columns of type ``bool`` (summarised as k of n)."""
        return tuple(c for c, kind in self.runs.items() if kind is bool)

    def numeric(self, table: str) -> tuple[str, ...]:
        """Metric columns of ``table`` of type ``int`` or ``float``."""
        return tuple(c for c, kind in self.metric_tables()[table].items()
                     if kind in (int, float))

    def range_of(self, column: str) -> Range:
        """The values ``column`` can take: its ``ranges`` entry, (0, None) for an ``int``
        column (a count), else unbounded."""
        if column in self.ranges:
            return tuple(self.ranges[column])
        kinds = {table[column] for table in self.metric_tables().values() if column in table}
        return NONNEGATIVE if kinds == {int} else (None, None)

    def to_manifest(self) -> dict[str, Any]:
        """The contract as JSON data (the manifest's ``contract``)."""
        def typed(table: Mapping[str, type]) -> dict[str, str]:
            return {column: _TYPE_NAMES[kind] for column, kind in table.items()}

        return {"episodes": typed(self.episodes), "runs": typed(self.runs),
                "tables": {name: typed(t) for name, t in self.tables.items()},
                "headline": list(self.headline), "binary": list(self.binary),
                "objective": self.objective,
                "rules": [{k: v for k, v in vars(rule).items() if v is not None}
                          for rule in self.rules],
                "ranges": {column: list(bounds) for column, bounds in self.ranges.items()},
                "censored": {column: {"event": event, "budget": budget}
                             for column, (event, budget) in self.censored.items()}}

    @classmethod
    def from_manifest(cls, data: Any) -> ReportContract:
        """Read back :meth:`to_manifest`; ValueError naming the field that is wrong."""
        if not isinstance(data, Mapping):
            raise ValueError("contract: not a mapping")

        def typed(value: Any, where: str) -> dict[str, type]:
            if not isinstance(value, Mapping):
                raise ValueError(f"contract.{where}: not a mapping of column -> type")
            out = {}
            for column, name in value.items():
                if name not in COLUMN_TYPES:
                    raise ValueError(f"contract.{where}.{column}: type {name!r} is not one of "
                                     f"{', '.join(COLUMN_TYPES)}")
                out[str(column)] = COLUMN_TYPES[name]
            return out

        try:
            rules = tuple(ShareRule(**rule) for rule in data.get("rules") or [])
            return cls(episodes=typed(data.get("episodes") or {}, "episodes"),
                       runs=typed(data.get("runs") or {}, "runs"),
                       tables={str(k): typed(v, f"tables.{k}")
                               for k, v in (data.get("tables") or {}).items()},
                       headline=tuple(str(h) for h in data.get("headline") or ()),
                       objective=str(data.get("objective") or ""), rules=rules,
                       ranges=_ranges(data.get("ranges") or {}),
                       censored=_censored(data.get("censored") or {}))
        except TypeError as error:
            raise ValueError(str(error).splitlines()[0]) from None


def _censored(data: Any) -> dict[str, tuple[str, str]]:
    """``censored`` of a manifest's contract: column -> {event: column, budget: config key}."""
    if not isinstance(data, Mapping):
        raise ValueError("contract.censored: not a mapping of column -> {event, budget}")
    out: dict[str, tuple[str, str]] = {}
    for column, entry in data.items():
        if not (isinstance(entry, Mapping) and isinstance(entry.get("event"), str)
                and isinstance(entry.get("budget"), str)):
            raise ValueError(f"contract.censored.{column}: not {{event: column, budget: key}}")
        out[str(column)] = (entry["event"], entry["budget"])
    return out


def _ranges(data: Any) -> dict[str, Range]:
    """``ranges`` of a manifest's contract: column -> [lowest or null, highest or null]."""
    if not isinstance(data, Mapping):
        raise ValueError("contract.ranges: not a mapping of column -> [lowest, highest]")
    out: dict[str, Range] = {}
    for column, bounds in data.items():
        if (not isinstance(bounds, list | tuple) or len(bounds) != 2
                or not all(b is None or isinstance(b, int | float) and not isinstance(b, bool)
                           for b in bounds)):
            raise ValueError(f"contract.ranges.{column}: not [lowest, highest] (numbers or "
                             "null)")
        out[str(column)] = tuple(None if b is None else float(b) for b in bounds)
    return out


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


@dataclass(frozen=True)
class ProtocolReport:
    """A protocol's own report code; each part left None is the report's generic one.

    The callables receive the report's objects (:mod:`hebbrun.report`): a pooled
    ``Sample`` and the ``Context`` (suite entry, scale check, definitions).

    Attributes:
        tables: ``(sample, ctx) -> list[Table]``, the tables of a sample's section (generic:
            the summary table of the contract's headline columns).
        figures: ``(sample, ctx) -> list[FigureEntry]`` (generic: per-episode curves of the
            numeric episodes.csv columns).
        combined: ``(samples) -> (tables, figures)`` of a section that shows several
            experiments together; a suite's ``sections`` names it by this protocol.
    """

    tables: Callable[[Any, Any], list[Any]] | None = None
    figures: Callable[[Any, Any], list[Any]] | None = None
    combined: Callable[[list[Any]], tuple[list[Any], list[Any]]] | None = None


#: shorthands derived from :attr:`Protocol.contract` (declared there, never on a class)
_DERIVED = ("episode_columns", "run_columns", "extra_tables", "headline", "objective")


class Protocol(ABC):
    """Base class of every protocol (laps, crash_count, angle_sweep, ...).

    Subclasses declare what they write in :attr:`contract` (the schemas documented in
    results/README.md and checked by tests) and implement :meth:`run`. The class attributes
    ``episode_columns``, ``run_columns``, ``extra_tables``, ``headline`` and ``objective``
    are derived from the contract.
    """

    #: registry name, used as ``protocol.name`` in configs
    name: str = ""
    #: dataclass schema of the protocol's config node (registered with the protocol)
    config_class: type | None = None
    #: the CSVs it writes and how they are summarised (recorded in every run's manifest)
    contract: ClassVar[ReportContract] = ReportContract()
    #: ``"module:attribute"`` of its :class:`ProtocolReport` (own tables / figures), or None:
    #: the report's generic section (imported only by a report: :func:`report_of`)
    report: ClassVar[str | None] = None
    #: derived from the contract: episodes.csv metric columns (after arm, repeat, episode)
    episode_columns: ClassVar[tuple[str, ...]] = ()
    #: derived: runs.csv metric columns (after arm, repeat, seed, status)
    run_columns: ClassVar[tuple[str, ...]] = ()
    #: derived: extra per-repeat tables, file stem -> metric columns (after arm, repeat)
    extra_tables: ClassVar[dict[str, tuple[str, ...]]] = {}
    #: derived: the runs.csv columns of the end-of-run table
    headline: ClassVar[tuple[str, ...]] = ()
    #: derived: the default objective ``<runs.csv column>:<aggregate>``
    objective: ClassVar[str] = ""

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        twice = [key for key in _DERIVED if key in cls.__dict__]
        if twice:  # one declaration only: the contract
            raise TypeError(f"{cls.__name__}: {', '.join(twice)} come from the protocol's "
                            "contract (contract = ReportContract(...)); do not set them")
        contract = cls.contract
        cls.episode_columns = tuple(contract.episodes)
        cls.run_columns = tuple(contract.runs)
        cls.extra_tables = {name: tuple(table) for name, table in contract.tables.items()}
        cls.headline = contract.headline
        cls.objective = contract.objective

    def __init__(self, cfg: DictConfig) -> None:
        self.cfg = cfg

    @abstractmethod
    def budget(self, arm: Arm) -> int:
        """Upper bound of env ticks (or steps) one repeat of ``arm`` simulates (dry run)."""

    def planned_bytes(self, arm: Arm, batch_size: int) -> int:
        """Memory the protocol itself holds for a batch of ``batch_size`` seeds of ``arm``
        (recorded trajectories), in bytes, added to the learner's plan; 0 by default."""
        return 0

    @abstractmethod
    def run(
        self, arm: Arm, jobs: list[Job], progress: ProgressFactory
    ) -> Iterator[RepeatResult]:
        """Run the repeats in ``jobs`` (all of ``arm``) batched; yield each as it finishes."""

    def check_arm(self, arm: Arm) -> None:  # noqa: B027 (optional hook, default accepts)
        """Raise :class:`hebbrun.core.config.ConfigError` if this protocol cannot run ``arm``."""

    def check_arms(self, arms: list[Arm]) -> None:  # noqa: B027 (optional hook)
        """Raise ConfigError for a problem that involves the whole list of arms."""

    def plan(self, arms: list[Arm], repeats: int) -> tuple[list[Arm], int]:
        """The arms and the repeats per arm the runner runs, after :meth:`check_arms`: the
        experiment's own by default. A protocol whose compared variants come from its inputs
        returns others (evaluate: one arm per trained arm and place it drives on)."""
        return arms, repeats

    @staticmethod
    def batch_rng(jobs: list[Job]) -> BatchRNG:
        """The per-seed random streams of a batch of jobs."""
        return BatchRNG(keys_from_seeds([job.seed for job in jobs]))


def report_of(protocol: type[Protocol]) -> ProtocolReport:
    """The :class:`ProtocolReport` that ``protocol.report`` names (empty when it names none);
    TypeError naming the attribute when it cannot be imported."""
    if not protocol.report:
        return ProtocolReport()
    module, _, attribute = str(protocol.report).partition(":")
    try:
        found = getattr(importlib.import_module(module), attribute or "REPORT")
    except (ImportError, AttributeError) as error:
        raise TypeError(f"protocol {protocol.name}: report {protocol.report!r} cannot be "
                        f"loaded ({error})") from None
    if not isinstance(found, ProtocolReport):
        raise TypeError(f"protocol {protocol.name}: report {protocol.report!r} is not a "
                        "ProtocolReport")
    return found


PROTOCOLS = Registry("protocol", "protocol", "has no implementation "
                     "(hebbrun.protocols.register_protocol)")


def register_protocol(cls: type[Protocol]) -> type[Protocol]:
    """Class decorator: make a protocol (and its config schema) available under ``cls.name``."""
    return PROTOCOLS.register(cls)
