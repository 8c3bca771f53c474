"""Find run folders, read their CSVs, check them against the protocol's contract.

A report reads nothing but the files a run wrote: ``config.yaml``, ``manifest.json`` and the
CSVs. What the CSVs hold is the protocol's :class:`~hebbrun.protocols.base.ReportContract`,
which the runner records in the manifest (``contract``); for a run folder written before
that, the contract of the registered protocol of that name is used. A run is used only when
its manifest says ``complete``; other runs (running, failed, interrupted, no manifest) are
listed as not used. A complete run whose files cannot be read (binary or truncated CSVs,
missing columns, values that are not of the contract's type, unreadable YAML/JSON) is an
error naming the file: :class:`ReportInputError`, printed by the CLI as one line.
"""

from __future__ import annotations

import io
import json
import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd
import yaml

from hebbrun.engine.lock import run_status
from hebbrun.engine.results import TIMING_COLUMNS
from hebbrun.protocols.base import PROTOCOLS, ReportContract
from hebbrun.report.verify import edited_problems

#: Folders under ``results/`` that hold no runs (reports, Hydra's own output).
NON_EXPERIMENT_DIRS = {"reports", ".hydra", "multirun", "outputs"}
#: How deep below a given folder run folders are looked for (results/<experiment>/<run>).
SEARCH_DEPTH = 3

TIMINGS_COLUMNS = list(TIMING_COLUMNS)


class ReportInputError(ValueError):
    """A results path or file the report cannot use; ``str()`` is ``<path>: <problem>``."""

    def __init__(self, path: Path | str, problem: str):
        super().__init__(f"{path}: {problem}")
        self.path = Path(path)
        self.problem = problem


@dataclass
class RunData:
    """One run folder ``results/<experiment>/<run id>/`` as read from disk.

    ``tables`` is filled for complete runs only (the others have no CSVs yet).
    """

    path: Path
    experiment: str
    run_id: str
    protocol: str | None
    status: str
    config: dict[str, Any]
    manifest: dict[str, Any]
    tables: dict[str, pd.DataFrame] = field(default_factory=dict)
    #: what the CSVs hold (the manifest's, else the registered protocol's; None: unknown)
    contract: ReportContract | None = None
    #: CSVs that are not the ones the run wrote, as ``<file>: <difference>`` lines (read
    #: with ``allow_edited`` only; otherwise such a run is refused; hebbrun.report.verify)
    edited: list[str] = field(default_factory=list)

    def table(self, name: str) -> pd.DataFrame | None:
        """A CSV of the run (``episodes``, ``runs``, ``timings``, ``checkpoints``) or None."""
        return self.tables.get(name)

    @property
    def complete(self) -> bool:
        """The manifest says the run finished (only these are reported)."""
        return self.status == "complete"

    @property
    def root_seed(self) -> int | None:
        """The root seed of the run (manifest, else config.yaml)."""
        seed = self.manifest.get("root_seed", self.config.get("seed"))
        try:
            return int(seed)
        except (TypeError, ValueError):
            return None

    @property
    def arms(self) -> list[str]:
        """Arm names in the order of runs.csv (else episodes.csv), as the runner wrote them."""
        for name in ("runs", "episodes", "checkpoints"):
            frame = self.tables.get(name)
            if frame is not None and "arm" in frame:
                return list(dict.fromkeys(frame["arm"].astype(str)))
        return []

    @property
    def jobs(self) -> str:
        """``done/total`` jobs from the manifest (``?`` when it does not say)."""
        done, total = self.manifest.get("jobs_done"), self.manifest.get("jobs_total")
        return f"{done}/{total}" if total is not None else "?"


@dataclass
class Inventory:
    """Every run folder found: the complete runs to report and the others (listed)."""

    runs: list[RunData] = field(default_factory=list)
    not_used: list[RunData] = field(default_factory=list)

    @property
    def every_run(self) -> list[RunData]:
        """Complete and other runs, by experiment and run id (the order they were started)."""
        return sorted([*self.runs, *self.not_used], key=lambda r: (r.experiment, r.run_id))

    def not_used_lines(self) -> list[str]:
        """One line per run that is not reported, saying why."""
        return [f"{run.path}: status '{run.status}', not used" for run in self.not_used]


def is_run_dir(path: Path) -> bool:
    """A run folder holds a manifest.json (written first by the runner) or a runs.csv; a
    config.yaml alone does not make one (``hebbrun/conf/`` has one)."""
    return path.is_dir() and any(
        (path / name).is_file() for name in ("manifest.json", "runs.csv")
    )


def find_run_dirs(path: Path) -> list[Path]:
    """Run folders at or below ``path`` (a run, an experiment or a results folder).

    Every folder down to :data:`SEARCH_DEPTH` levels is searched, so run folders written
    straight into ``results/`` (an empty ``experiment_name``) do not hide the experiment
    folders beside them. Raises :class:`ReportInputError` for a missing path, a file, or a
    folder without runs.
    """
    path = Path(path)
    if not path.exists():
        raise ReportInputError(path, "does not exist")
    if not path.is_dir():
        raise ReportInputError(path, "is a file, not a run, experiment or results folder")
    if is_run_dir(path):
        return [path]
    found: list[Path] = []

    def walk(folder: Path, depth: int) -> None:
        try:
            children = sorted(p for p in folder.iterdir() if p.is_dir())
        except OSError as error:
            raise ReportInputError(folder, f"cannot be listed ({error.strerror})") from None
        for child in children:
            if child.name in NON_EXPERIMENT_DIRS or child.name.startswith("."):
                continue
            if is_run_dir(child):
                found.append(child)
            elif depth > 1:
                walk(child, depth - 1)

    walk(path, SEARCH_DEPTH)
    if not found:
        raise ReportInputError(path, "no run folders in it (a run folder holds manifest.json, "
                                     "config.yaml and the CSVs)")
    return found


def _read_manifest(path: Path) -> dict[str, Any]:
    file = path / "manifest.json"
    if not file.is_file():
        return {}
    try:
        data = json.loads(file.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise ReportInputError(file, f"unreadable ({_reason(error)})") from None
    if not isinstance(data, dict):
        raise ReportInputError(file, "not a JSON object")
    return data


def _read_config(path: Path) -> dict[str, Any]:
    file = path / "config.yaml"
    if not file.is_file():
        return {}
    try:
        data = yaml.safe_load(file.read_text()) or {}
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as error:
        raise ReportInputError(file, f"unreadable ({_reason(error)})") from None
    if not isinstance(data, dict):
        raise ReportInputError(file, "not a YAML mapping")
    return data


def _reason(error: BaseException) -> str:
    text = str(error).strip().splitlines()
    return text[0] if text else type(error).__name__


def read_csv(file: Path, data: bytes | None = None) -> pd.DataFrame:
    """One CSV (``data``: its bytes, already read); :class:`ReportInputError` naming it when
    it is binary, empty or malformed."""
    try:
        if data is None:
            data = file.read_bytes()
        if b"\x00" in data[:4096]:
            raise ReportInputError(file, "unreadable (binary data, not a CSV)")
        return pd.read_csv(io.BytesIO(data))
    except ReportInputError:
        raise
    except pd.errors.EmptyDataError:
        raise ReportInputError(file, "unreadable (empty file, no header row)") from None
    except (pd.errors.ParserError, UnicodeDecodeError, OSError, ValueError) as error:
        raise ReportInputError(file, f"unreadable ({_reason(error)})") from None


def registered_contract(protocol: str | None) -> ReportContract | None:
    """The contract of the registered protocol ``protocol`` (hebbrun's and HEBBRUN_PLUGINS'),
    for run folders whose manifest records none; None when there is no such protocol."""
    if protocol is None:
        return None
    from hebbrun.core.registry import load_all  # the components, only for such old runs

    load_all()
    cls = PROTOCOLS.get(protocol)
    return cls.contract if cls is not None else None


def _guess_protocol(columns: dict[str, set[str]]) -> str | None:
    """The registered protocol whose contract the CSVs satisfy best (config.yaml absent)."""
    from hebbrun.core.registry import load_all

    load_all()
    best, best_score = None, 0
    for name, cls in PROTOCOLS.items():
        files = {t: set(cls.contract.columns(t)) for t in cls.contract.metric_tables()}
        score = sum(len(cols & columns.get(t, set())) for t, cols in files.items())
        missing = sum(len(cols - columns.get(t, set())) for t, cols in files.items())
        if missing == 0 and score > best_score:
            best, best_score = name, score
    return best


def _contract(path: Path, manifest: dict[str, Any], protocol: str | None) -> ReportContract | None:
    if "contract" not in manifest:
        return registered_contract(protocol)
    try:
        return ReportContract.from_manifest(manifest["contract"])
    except ValueError as error:
        raise ReportInputError(path / "manifest.json", str(error)) from None


def experiment_name(path: Path, manifest: dict[str, Any], config: dict[str, Any]) -> str:
    """The experiment a run belongs to: the manifest's name, else config.yaml's, else the
    folder's parent (``unnamed`` when all are empty)."""
    for name in (manifest.get("experiment"), config.get("experiment_name"), path.parent.name):
        if isinstance(name, str) and name.strip():
            return name
    return "unnamed"


#: what a refused edited CSV's message says to do
ALLOW_EDITED_HINT = ("to report it marked 'edited': hebbrun-report --allow-edited, "
                     "hebbrun.load(..., allow_edited=True)")


def read_run(path: Path, tables: bool = True, allow_edited: bool = False) -> RunData:
    """Read one run folder; the CSVs only when the run is complete (then checked) and
    ``tables`` is true (``--list`` reads only the manifest and the config).

    The CSVs of a complete run are checked against what the run wrote
    (:mod:`hebbrun.report.verify`): a CSV that differs is a :class:`ReportInputError`
    naming it and its first difference, unless ``allow_edited`` (then the run is read with
    its differences in ``edited``)."""
    path = Path(path)
    manifest = _read_manifest(path)
    config = _read_config(path)
    # one place decides the status: a "running" manifest whose process died is "interrupted"
    status = run_status(path, manifest) if manifest else "unknown (no manifest.json)"
    protocol = manifest.get("protocol") or (config.get("protocol") or {}).get("name")
    run = RunData(path=path, experiment=experiment_name(path, manifest, config),
                  run_id=path.name, protocol=protocol, status=status, config=config,
                  manifest=manifest)
    if run.complete and tables:
        raw: dict[str, bytes] = {}
        for csv in sorted(path.glob("*.csv")):
            try:
                raw[csv.name] = csv.read_bytes()
            except OSError as error:
                raise ReportInputError(csv, f"unreadable ({_reason(error)})") from None
            run.tables[csv.stem] = read_csv(csv, raw[csv.name])
        if run.protocol is None and "contract" not in manifest:
            run.protocol = _guess_protocol({k: set(v.columns) for k, v in run.tables.items()})
        run.contract = _contract(path, manifest, run.protocol)
        validate(run)  # what no report can use (a missing column, a value not of its type)
        problems = edited_problems(path, manifest, run.contract, raw) if run.contract else []
        if problems and not allow_edited:
            file, problem = problems[0]
            raise ReportInputError(file, f"not the CSV the run wrote: {problem} "
                                         f"({ALLOW_EDITED_HINT})")
        run.edited = [f"{file.name}: {problem}" for file, problem in problems]
    return run


def validate(run: RunData) -> None:
    """Check the CSVs of a complete run against its contract: every file, every column, and
    every value of a numeric (``int``, ``float``) or ``bool`` column."""
    if run.contract is None:
        raise ReportInputError(run.path / "manifest.json", f"protocol {run.protocol!r} has no "
                               "contract: the manifest records none and no registered protocol "
                               "has that name (a plugin's protocol: set HEBBRUN_PLUGINS)")
    for name, types in run.contract.metric_tables().items():
        frame = run.tables.get(name)
        file = run.path / f"{name}.csv"
        if frame is None:
            raise ReportInputError(file, "missing (the run says it is complete)")
        absent = [c for c in run.contract.columns(name) if c not in frame.columns]
        if absent:
            raise ReportInputError(file, f"missing columns {', '.join(absent)}")
        for column, kind in types.items():
            _check_type(file, frame[column], column, kind)
    timings = run.tables.get("timings")
    if timings is not None:
        absent = [c for c in TIMINGS_COLUMNS if c not in timings.columns]
        if absent:
            raise ReportInputError(run.path / "timings.csv", f"missing columns {', '.join(absent)}")


def _check_type(file: Path, values: pd.Series, column: str, kind: type) -> None:
    """ReportInputError naming the first value of ``column`` that is not of type ``kind``
    (empty fields are allowed: e.g. never solved)."""
    if kind is str:
        return
    numbers = pd.to_numeric(values, errors="coerce")
    wrong = numbers.isna() & values.notna()
    if kind is bool:
        wrong |= numbers.notna() & ~numbers.isin([0, 1])
    # the runner writes no infinity (a value without one is an empty field): 'inf' is an
    # edit, and would break every mean, interval and figure of the report
    infinite = numbers.notna() & ~numbers.map(lambda v: math.isfinite(float(v)))
    if infinite.any() and not wrong.any():
        row = int(infinite.to_numpy().argmax())
        raise ReportInputError(file, f"column {column}, row {row + 1}: '{values.iloc[row]}' "
                                     "is not a finite number")
    if wrong.any():
        row = int(wrong.to_numpy().argmax())
        expected = "0 or 1" if kind is bool else "a number"
        raise ReportInputError(file, f"column {column}, row {row + 1}: '{values.iloc[row]}' is "
                                     f"not {expected} (the contract's type {kind.__name__})")


def collect(paths: Iterable[Path], tables: bool = True, allow_edited: bool = False
            ) -> Inventory:
    """Every run folder at or below ``paths``, read (complete runs with their CSVs).

    Args:
        paths: any mix of run folders (that run), experiment folders (all its runs) and
            results folders (every run below).
        tables: read (and check) the CSVs of the complete runs.
        allow_edited: read complete runs whose CSVs are not the ones the run wrote, with
            their differences in ``RunData.edited`` (by default they are refused).

    Raises:
        ReportInputError: a path is missing or a file, holds no runs, or a complete run's
            files are unreadable. Nothing is written before this check.
    """
    inventory = Inventory()
    seen: set[Path] = set()
    for raw in paths:
        for folder in find_run_dirs(Path(raw)):
            key = folder.resolve()
            if key in seen:
                continue
            seen.add(key)
            run = read_run(folder, tables=tables, allow_edited=allow_edited)
            (inventory.runs if run.complete else inventory.not_used).append(run)
    return inventory
