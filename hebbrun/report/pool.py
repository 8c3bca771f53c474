"""Pool runs into samples: every complete run with the same config except the seed.

A ``-m seed=0,1,2`` sweep writes three run folders of 5 repeats each; they are one sample
of 15 runs per arm. Runs whose configs differ in anything but
:data:`~hebbrun.report.configs.POOLING_IGNORED` are separate samples of the experiment,
each labelled with the keys that differ. Two runs with the same config *and* the same root
seed repeat the same random streams: only the newest is pooled, the other is listed.

Pooled tables keep every CSV column and add ``run_id`` and ``root_seed``; ``repeat`` is
renumbered 0, 1, ... per arm across the pooled runs (``source_repeat`` keeps the run's own),
so every (arm, repeat) is one independent run of the sample.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from hebbrun.protocols.base import ReportContract
from hebbrun.report import configs
from hebbrun.report.load import RunData

#: differing config keys named in a section heading (the rest in the section's text)
HEADING_KEYS = 3


@dataclass
class Sample:
    """Complete runs of one experiment with one config (up to the seed), pooled."""

    experiment: str
    protocol: str | None
    members: list[RunData]
    #: config keys (flattened) in which this sample differs from the others of its experiment
    label_keys: list[str] = field(default_factory=list)
    #: 1-based position among the experiment's samples (0: the only one)
    index: int = 0
    #: significant digits of the floats in the label (:func:`configs.label_digits`)
    label_digits: int | None = configs.LABEL_DIGITS
    #: runs with the config and root seed of a pooled run (same streams; not pooled)
    superseded: list[RunData] = field(default_factory=list)
    tables: dict[str, pd.DataFrame] = field(default_factory=dict)

    @property
    def config(self) -> dict[str, Any]:
        """The config of the newest member (all members agree up to the ignored keys)."""
        return self.members[-1].config

    @property
    def contract(self) -> ReportContract:
        """What the pooled CSVs hold: the newest member's contract."""
        return self.members[-1].contract or ReportContract()

    @property
    def flat_config(self) -> dict[str, Any]:
        """The flattened config of the sample."""
        return configs.flatten(self.config)

    @property
    def name(self) -> str:
        """File-name stem of the sample's tables and figures (``laps_original``, ``x-2``)."""
        stem = re.sub(r"[^A-Za-z0-9_.-]+", "_", self.experiment)
        return stem if self.index == 0 else f"{stem}-{self.index}"

    @property
    def label(self) -> str:
        """``env.sensor_length=450`` (empty for the only sample of an experiment); floats
        rounded (:attr:`label_digits`)."""
        return configs.label(self.flat_config, self.label_keys, self.label_digits)

    @property
    def heading(self) -> str:
        """Section heading: the experiment, and the differing keys for one of several (the
        first :data:`HEADING_KEYS` of them; :attr:`label` has all)."""
        if not self.label_keys:
            return self.experiment
        shown = self.label_keys[:HEADING_KEYS]
        more = len(self.label_keys) - len(shown)
        text = configs.label(self.flat_config, shown, self.label_digits)
        if more:
            text += f", and {more} more differing key{'s' if more > 1 else ''}"
        return f"{self.experiment} ({text})"

    @property
    def path(self) -> Path:
        """The experiment folder (the parent of the runs)."""
        return self.members[0].path.parent

    @property
    def root_seeds(self) -> list[int]:
        """Root seeds of the pooled runs, sorted."""
        return sorted({run.root_seed for run in self.members if run.root_seed is not None})

    @property
    def commits(self) -> list[str]:
        """Distinct code commits of the pooled runs (from the manifests)."""
        values = []
        for run in self.members:
            git = run.manifest.get("git") if isinstance(run.manifest.get("git"), dict) else {}
            commit = str(git.get("commit") or run.manifest.get("git_commit") or "")
            if commit and commit not in values:
                values.append(commit)
        return values

    def table(self, name: str) -> pd.DataFrame | None:
        """A pooled CSV or None when no member has it."""
        return self.tables.get(name)

    @property
    def arms(self) -> list[str]:
        """Arm names in the order the runs list them."""
        names: list[str] = []
        for run in self.members:
            names.extend(a for a in run.arms if a not in names)
        return names

    def arm_nodes(self) -> dict[str, dict[str, Any]]:
        """Per arm, its resolved ``agent``, ``modulation`` and ``env`` nodes (nested)."""
        return configs.arm_configs(self.config)

    def arm_configs(self) -> dict[str, dict[str, Any]]:
        """Per arm, the resolved flat config (see :func:`configs.flat_arm_configs`)."""
        return configs.flat_arm_configs(self.config)

    def runs_per_arm(self) -> dict[str, int]:
        """Rows of the pooled runs.csv per arm (every status; the scale that was run)."""
        runs = self.table("runs")
        if runs is None or "arm" not in runs:
            return {}
        counts = runs.groupby(runs["arm"].astype(str), sort=False).size()
        return {arm: int(counts.get(arm, 0)) for arm in self.arms}


def completed_runs(sample: Sample) -> pd.DataFrame:
    """runs.csv rows whose status is ``complete`` (diverged seeds have no final metrics)."""
    runs = sample.table("runs")
    if runs is None:
        return pd.DataFrame(columns=["arm", "repeat", "root_seed"])
    if "status" in runs:
        return runs[runs["status"].astype(str) == "complete"]
    return runs


def completed_episodes(sample: Sample, table: str = "episodes") -> pd.DataFrame:
    """episodes.csv (or another per-repeat table) rows of completed (arm, repeat) pairs (all
    rows if runs.csv is absent)."""
    episodes = sample.table(table)
    if episodes is None:
        return pd.DataFrame(columns=["arm", "repeat", "episode"])
    runs = sample.table("runs")
    if runs is None or "status" not in runs:
        return episodes
    done = runs.loc[runs["status"].astype(str) == "complete", ["arm", "repeat"]]
    return episodes.merge(done.drop_duplicates(), on=["arm", "repeat"], how="inner")


def incomplete_runs(sample: Sample) -> list[tuple[str, str, int]]:
    """(arm, status, count) of the runs of ``sample`` that did not complete, in run order."""
    runs = sample.table("runs")
    if runs is None or "status" not in runs:
        return []
    other = runs[runs["status"].astype(str) != "complete"]
    counts = other.groupby([other["arm"].astype(str), other["status"].astype(str)],
                           sort=False).size()
    return [(arm, status, int(count)) for (arm, status), count in counts.items()]


def _renumber(members: list[RunData]) -> dict[tuple[str, str, int], int]:
    """(run id, arm, repeat) -> pooled repeat, numbered per arm in run order."""
    mapping: dict[tuple[str, str, int], int] = {}
    counters: dict[str, int] = {}
    for run in members:
        frame = next((run.table(n) for n in ("runs", "episodes", "checkpoints")
                      if run.table(n) is not None), None)
        if frame is None:
            continue
        pairs = frame[["arm", "repeat"]].drop_duplicates()
        for arm, repeat in pairs.itertuples(index=False):
            arm = str(arm)
            mapping[(run.run_id, arm, int(repeat))] = counters.get(arm, 0)
            counters[arm] = counters.get(arm, 0) + 1
    return mapping


def pool_tables(members: list[RunData]) -> dict[str, pd.DataFrame]:
    """Concatenate the members' CSVs with ``run_id``, ``root_seed`` and renumbered repeats."""
    mapping = _renumber(members)
    names = list(dict.fromkeys(name for run in members for name in run.tables))
    pooled = {}
    for name in names:
        frames = []
        for run in members:
            frame = run.table(name)
            if frame is None:
                continue
            frame = frame.copy()
            frame["arm"] = frame["arm"].astype(str)
            frame.insert(0, "run_id", run.run_id)
            frame["root_seed"] = run.root_seed
            if "repeat" in frame:
                frame["source_repeat"] = frame["repeat"]
                keys = zip(frame["arm"], frame["repeat"].astype(int))
                frame["repeat"] = [mapping.get((run.run_id, a, r), -1) for a, r in keys]
            frames.append(frame)
        pooled[name] = pd.concat(frames, ignore_index=True) if len(frames) > 1 else frames[0]
    return pooled


def group_runs(runs: list[RunData]) -> list[Sample]:
    """Pool complete runs into samples (per experiment, per config up to the seed).

    Samples are ordered by experiment name, then by their oldest run id (run ids start with
    the UTC time, so this is the order in which they were started).
    """
    by_experiment: dict[str, list[RunData]] = {}
    for run in sorted(runs, key=lambda r: (r.experiment, r.run_id)):
        by_experiment.setdefault(run.experiment, []).append(run)
    samples: list[Sample] = []
    for experiment, members in by_experiment.items():
        groups: dict[tuple, list[RunData]] = {}
        for run in members:
            key = (run.protocol, configs.pooling_key(run.config))
            groups.setdefault(key, []).append(run)
        made = []
        for (protocol, _), group in groups.items():
            newest: dict[Any, RunData] = {}
            superseded = []
            for run in group:  # oldest first: a later run with the same seed replaces it
                seed = run.root_seed
                if seed in newest:
                    superseded.append(newest[seed])
                newest[seed] = run
            chosen = sorted(newest.values(), key=lambda r: r.run_id)
            made.append(Sample(experiment=experiment, protocol=protocol, members=chosen,
                               superseded=superseded, tables=pool_tables(chosen)))
        if len(made) > 1:
            flats = [s.flat_config for s in made]
            keys = [k for k in configs.differing_keys(flats)
                    if not configs.ignored_key(k, configs.POOLING_IGNORED)]
            digits = configs.label_digits(flats, keys)
            for index, sample in enumerate(made, start=1):
                sample.label_keys = keys or ["protocol.name"]
                sample.index = index
                sample.label_digits = digits
        samples.extend(made)
    return samples


def pooled_line(sample: Sample) -> str:
    """What a sample pools: runs, root seeds, runs per arm."""
    seeds = sample.root_seeds
    per_arm = sample.runs_per_arm()
    counts = sorted(set(per_arm.values()))
    if len(counts) == 1:
        arms = f"{counts[0]} runs per arm ({len(per_arm)} arm{'s' if len(per_arm) > 1 else ''})"
    else:
        arms = "runs per arm: " + ", ".join(f"{a} {n}" for a, n in per_arm.items())
    runs = "run" if len(sample.members) == 1 else "runs"
    seed_text = ("root seed " if len(seeds) == 1 else "root seeds ") + ", ".join(map(str, seeds))
    line = f"Pooled {len(sample.members)} complete {runs} ({seed_text}): {arms}."
    if len(sample.commits) > 1:
        line += f" The pooled runs span {len(sample.commits)} code commits."
    return line


def arm_wall_time(sample: Sample, arm: str) -> float | None:
    """The wall time (s) of an arm in ``timings.csv``: the longest ``total`` stage of its
    repeats (the repeats of an arm run batched, so a repeat's total is the time from the
    batch's start to its end); None without timings."""
    timings = sample.table("timings")
    if timings is None or timings.empty:
        return None
    total = timings[(timings["stage"].astype(str) == "total")
                    & (timings["arm"].astype(str) == arm)]["wall_time_s"]
    return float(total.max()) if len(total) else None

