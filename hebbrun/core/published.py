"""Published reference values, read from the report suites in ``hebbrun/suites/*.yaml``.

The numbers live once, in the suite files, each with the thesis section, table or figure it
comes from. This module only reads them and answers "what did the thesis report for this
experiment, metric and arm?"; the end-of-run summary (:mod:`hebbrun.engine.summary`) and
the report (:mod:`hebbrun.report`) both ask it, and both put a published value beside ours
only at the published scale (:mod:`hebbrun.core.scale`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

#: the suites ship inside the package (``experiments/`` at the top of the checkout links here).
DEFAULT_SUITES_DIR = Path(__file__).resolve().parents[1] / "suites"

class SuiteError(ValueError):
    """A suite file that cannot be read; ``str()`` is ``<path>: <problem>``."""

    def __init__(self, path: Path | str, problem: str):
        super().__init__(f"{path}: {problem}")
        self.path = Path(path)
        self.problem = problem


#: Scale suffixes that suites append to experiment names (``crash_count_smoke``).
SCALE_SUFFIXES = ("_full", "_smoke")


@dataclass(frozen=True)
class PublishedValue:
    """One number printed in a thesis.

    Attributes:
        metric: the CSV column it corresponds to (``laps``, ``final_laps`` ...).
        arms: arms whose pooled per-run values the statistic is taken over.
        statistic: ``mean``, ``min`` or ``max``.
        value: the printed number.
        source: thesis, section and table/figure.
    """

    metric: str
    arms: tuple[str, ...]
    statistic: str
    value: float
    source: str


@dataclass
class ExperimentSpec:
    """One experiment of a suite: preset name, protocol, scale overrides and references."""

    name: str
    protocol: str
    description: str = ""
    scales: dict[str, list[str]] = field(default_factory=dict)
    published: list[PublishedValue] = field(default_factory=list)
    #: the protocol the published numbers were measured with: ``runs`` per arm and the
    #: ``config`` keys (flattened) a run must match to be compared with them
    published_scale: dict[str, Any] | None = None
    extras: dict[str, Any] = field(default_factory=dict)
    #: the suite's ``definitions`` (thresholds written down once for all its experiments)
    definitions: dict[str, Any] = field(default_factory=dict)
    #: root seeds to run per scale (one root seed is one draw; default: [0])
    seeds: dict[str, list[int]] = field(default_factory=dict)

    def root_seeds(self, scale: str) -> list[int]:
        """The root seeds experiment ``scale`` runs (each its own run folder)."""
        return [int(s) for s in self.seeds.get(scale, [0])]

    def overrides(self, scale: str) -> list[str]:
        """Hydra overrides of ``scale`` (``KeyError`` naming the scale if undefined)."""
        if scale not in self.scales:
            known = ", ".join(sorted(self.scales))
            raise KeyError(f"experiment {self.name}: no scale '{scale}' (has {known})")
        return list(self.scales[scale] or [])


@dataclass(frozen=True)
class CombinedSection:
    """A report section that shows several experiments together (a suite's ``sections``):
    the first sample of each listed experiment found, built by the ``combined`` part of the
    named protocol's report (``hebbrun.protocols.base.ProtocolReport``)."""

    heading: str
    experiments: tuple[str, ...]
    protocol: str


@dataclass
class Suite:
    """A report suite: which experiments a thesis's report needs."""

    name: str
    title: str
    source: str
    experiments: list[ExperimentSpec]
    path: Path | None = None
    definitions: dict[str, Any] = field(default_factory=dict)
    sections: list[CombinedSection] = field(default_factory=list)


_SPEC_KEYS = {"name", "protocol", "description", "scales", "published", "published_scale",
              "seeds"}


def references_of(spec: ExperimentSpec | None, metric: str) -> list[PublishedValue]:
    """The published values of ``metric`` in ``spec`` (none without a spec)."""
    return [p for p in (spec.published if spec else []) if p.metric == metric]


def arm_mean(reference: PublishedValue, arm: str) -> bool:
    """The reference is the mean of one arm, ``arm``: it stands on that arm's own row; any
    other reference (a minimum over pooled arms, say) gets a row of its own with our same
    statistic over the same pooled runs."""
    return reference.statistic == "mean" and reference.arms == (arm,)


def load_suite(path: Path) -> Suite:
    """Read one suite file (``hebbrun/suites/msc.yaml``); :class:`SuiteError` naming it when
    it is not a suite."""
    try:
        return _load_suite(path)
    except (OSError, UnicodeDecodeError, yaml.YAMLError, KeyError, TypeError, ValueError,
            AttributeError) as error:
        reason = str(error).strip().splitlines()[0] if str(error).strip() else type(error).__name__
        raise SuiteError(path, f"not a report suite ({reason})") from None


def _load_suite(path: Path) -> Suite:
    data = yaml.safe_load(Path(path).read_text()) or {}
    definitions = dict(data.get("definitions") or {})
    experiments = []
    for entry in data.get("experiments", []):
        published = [
            PublishedValue(
                metric=str(p["metric"]),
                arms=tuple(str(a) for a in p["arms"]),
                statistic=str(p.get("statistic", "mean")),
                value=float(p["value"]),
                source=str(p["source"]),
            )
            for p in entry.get("published", []) or []
        ]
        experiments.append(
            ExperimentSpec(
                name=str(entry["name"]),
                protocol=str(entry.get("protocol", entry["name"])),
                description=str(entry.get("description", "")),
                scales={k: list(v or []) for k, v in (entry.get("scales") or {}).items()},
                published=published,
                published_scale=entry.get("published_scale"),
                seeds={k: list(v) for k, v in (entry.get("seeds") or {}).items()},
                extras={k: v for k, v in entry.items() if k not in _SPEC_KEYS},
                definitions=definitions,
            )
        )
    _share_published(experiments, path)
    sections = [CombinedSection(heading=str(entry["heading"]),
                                experiments=tuple(str(e) for e in entry["experiments"]),
                                protocol=str(entry["protocol"]))
                for entry in data.get("sections") or []]
    return Suite(
        name=str(data.get("suite", Path(path).stem)),
        title=str(data.get("title", "")),
        source=str(data.get("source", "")),
        experiments=experiments,
        path=Path(path),
        definitions=definitions,
        sections=sections,
    )


def _share_published(experiments: list[ExperimentSpec], path: Path) -> None:
    """``published_from: <name>``: reuse another entry's references (values live once)."""
    by_name = {spec.name: spec for spec in experiments}
    for spec in experiments:
        source_name = spec.extras.get("published_from")
        if source_name is None:
            continue
        source = by_name.get(source_name)
        if source is None:
            raise ValueError(f"{path}: {spec.name}.published_from: no experiment {source_name!r}")
        spec.published = list(source.published)
        if spec.published_scale is None:
            spec.published_scale = source.published_scale
        for key, value in source.extras.items():
            spec.extras.setdefault(key, value)


def load_suites(suites_dir: Path = DEFAULT_SUITES_DIR) -> list[Suite]:
    """All suites in ``suites_dir`` (sorted by file name); empty when the folder is absent."""
    if not Path(suites_dir).is_dir():
        return []
    return [load_suite(p) for p in sorted(Path(suites_dir).glob("*.yaml"))]


def preset_name(experiment_name: str) -> str:
    """The preset an experiment folder was run from: ``crash_count_smoke`` -> ``crash_count``."""
    for suffix in SCALE_SUFFIXES:
        if experiment_name.endswith(suffix):
            return experiment_name[: -len(suffix)]
    return experiment_name


class References:
    """Lookup of published values across suites, by experiment (preset) name or protocol."""

    def __init__(self, suites: list[Suite]):
        self.suites = suites
        self._by_name: dict[str, ExperimentSpec] = {}
        self._by_protocol: dict[str, ExperimentSpec] = {}
        #: every suite's ``definitions``, the first suite's value winning
        self.definitions: dict[str, Any] = {}
        for suite in suites:
            for key, value in suite.definitions.items():
                self.definitions.setdefault(key, value)
            for spec in suite.experiments:
                self._by_name.setdefault(spec.name, spec)
                self._by_protocol.setdefault(spec.protocol, spec)

    def spec_for(self, experiment_name: str, protocol: str | None) -> ExperimentSpec | None:
        """The suite entry for a results folder: by preset name first, then by protocol.

        Falling back to the protocol lets a run named freely (``experiment_name=mytest``)
        still get the thesis numbers of its protocol.
        """
        spec = self._by_name.get(preset_name(experiment_name))
        if spec is None and protocol is not None:
            spec = self._by_protocol.get(protocol)
        return spec
