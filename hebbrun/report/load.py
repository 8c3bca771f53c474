"""Find run folders, read their CSVs, check the columns against results/README.md.

A report reads nothing but the files a run wrote: ``config.yaml``, ``manifest.json`` and the
CSVs. A run is used only when its manifest says ``complete``; other runs (running, failed,
interrupted, no manifest) are listed as not used. A complete run whose files cannot be read
(binary or truncated CSVs, missing columns, unreadable YAML/JSON) is an error naming the file:
:class:`ReportInputError`, printed by the CLI as one line.
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd
import yaml

from hebbrun.engine.lock import run_status

#: Folders under ``results/`` that hold no runs (reports, Hydra's own output).
NON_EXPERIMENT_DIRS = {"reports", ".hydra", "multirun", "outputs"}
#: How deep below a given folder run folders are looked for (results/<experiment>/<run>).
SEARCH_DEPTH = 3

DIAGNOSTICS = [
    "mean_modulation",
    "sd_modulation",
    "weight_norm_output",
    "weight_norm_encoder",
    "reconstruction_error",
    "buffer_fill",
]
_CAR = ["ticks", "laps", "crashes", "blocked_ticks"]

#: Required columns per protocol and CSV (results/README.md, "Protocol columns").
SCHEMA: dict[str, dict[str, list[str]]] = {
    "laps": {
        "episodes": ["arm", "repeat", "episode", *_CAR, "mean_reward", *DIAGNOSTICS],
        "runs": ["arm", "repeat", "seed", "status", *_CAR],
    },
    "train_eval": {
        "episodes": ["arm", "repeat", "episode", "phase", *_CAR, "mean_reward", *DIAGNOSTICS],
        "runs": ["arm", "repeat", "seed", "status", "train_laps", "train_crashes", "eval_laps",
                 "eval_crashes"],
    },
    "convergence": {
        "episodes": ["arm", "repeat", "episode", *_CAR, "mean_reward", "mean_speed",
                     *DIAGNOSTICS],
        "runs": ["arm", "repeat", "seed", "status", "episodes", "final_mean_reward",
                 "optimum_reward"],
    },
    "crash_count": {
        "episodes": ["arm", "repeat", "episode", *_CAR, "success", "mean_reward", *DIAGNOSTICS],
        "runs": ["arm", "repeat", "seed", "status", "episodes_to_success", "success",
                 "final_laps", "total_crashes"],
    },
    "cartpole_solve": {
        "episodes": ["arm", "repeat", "episode", "return", "steps"],
        "runs": ["arm", "repeat", "seed", "status", "solved", "episodes_to_solve",
                 "best_mean_return_100", "episodes"],
    },
    "angle_sweep": {
        "episodes": ["arm", "repeat", "episode", "start_theta", "start_phi", "return", "length",
                     "balanced"],
        "runs": ["arm", "repeat", "seed", "status", "start_theta", "start_phi", "episodes",
                 "steps", "final_eval_accuracy"],
        "checkpoints": ["arm", "repeat", "start_theta", "start_phi", "episodes", "steps",
                        "cumulative_reward", "mean_episode_length", "train_accuracy",
                        "eval_accuracy"],
        "timings": ["arm", "repeat", "stage", "wall_time_s", "steps"],
    },
}
TIMINGS_COLUMNS = ["arm", "repeat", "stage", "wall_time_s", "steps"]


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


def read_csv(file: Path) -> pd.DataFrame:
    """One CSV; :class:`ReportInputError` naming it when it is binary, empty or malformed."""
    try:
        with open(file, "rb") as handle:
            head = handle.read(4096)
        if b"\x00" in head:
            raise ReportInputError(file, "unreadable (binary data, not a CSV)")
        return pd.read_csv(file)
    except ReportInputError:
        raise
    except pd.errors.EmptyDataError:
        raise ReportInputError(file, "unreadable (empty file, no header row)") from None
    except (pd.errors.ParserError, UnicodeDecodeError, OSError, ValueError) as error:
        raise ReportInputError(file, f"unreadable ({_reason(error)})") from None


def _guess_protocol(columns: dict[str, set[str]]) -> str | None:
    """The protocol whose required columns the CSVs satisfy best (config.yaml absent)."""
    best, best_score = None, 0
    for protocol, files in SCHEMA.items():
        score = sum(len(set(cols) & columns.get(name, set())) for name, cols in files.items())
        missing = sum(len(set(cols) - columns.get(name, set())) for name, cols in files.items())
        if missing == 0 and score > best_score:
            best, best_score = protocol, score
    return best


def experiment_name(path: Path, manifest: dict[str, Any], config: dict[str, Any]) -> str:
    """The experiment a run belongs to: the manifest's name, else config.yaml's, else the
    folder's parent (``unnamed`` when all are empty)."""
    for name in (manifest.get("experiment"), config.get("experiment_name"), path.parent.name):
        if isinstance(name, str) and name.strip():
            return name
    return "unnamed"


def read_run(path: Path, tables: bool = True) -> RunData:
    """Read one run folder; the CSVs only when the run is complete (then checked) and
    ``tables`` is true (``--list`` reads only the manifest and the config)."""
    path = Path(path)
    manifest = _read_manifest(path)
    config = _read_config(path)
    # one place decides the status: a "running" manifest whose process died is "interrupted"
    status = run_status(path, manifest) if manifest else "unknown (no manifest.json)"
    run = RunData(path=path, experiment=experiment_name(path, manifest, config),
                  run_id=path.name, protocol=(config.get("protocol") or {}).get("name"),
                  status=status, config=config, manifest=manifest)
    if run.complete and tables:
        for csv in sorted(path.glob("*.csv")):
            run.tables[csv.stem] = read_csv(csv)
        if run.protocol is None:
            run.protocol = _guess_protocol({k: set(v.columns) for k, v in run.tables.items()})
        validate(run)
    return run


def validate(run: RunData) -> None:
    """Check the CSVs of a complete run against the schema of its protocol."""
    if run.protocol not in SCHEMA:
        where = run.path / "config.yaml"
        raise ReportInputError(where, f"protocol {run.protocol!r} has no report (known: "
                                      f"{', '.join(SCHEMA)})")
    for name, columns in SCHEMA[run.protocol].items():
        frame = run.tables.get(name)
        file = run.path / f"{name}.csv"
        if frame is None:
            raise ReportInputError(file, "missing (the run says it is complete)")
        absent = [c for c in columns if c not in frame.columns]
        if absent:
            raise ReportInputError(file, f"missing columns {', '.join(absent)}")
    timings = run.tables.get("timings")
    if timings is not None:
        absent = [c for c in TIMINGS_COLUMNS if c not in timings.columns]
        if absent:
            raise ReportInputError(run.path / "timings.csv", f"missing columns {', '.join(absent)}")


def collect(paths: Iterable[Path], tables: bool = True) -> Inventory:
    """Every run folder at or below ``paths``, read (complete runs with their CSVs).

    Args:
        paths: any mix of run folders (that run), experiment folders (all its runs) and
            results folders (every run below).
        tables: read (and check) the CSVs of the complete runs.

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
            run = read_run(folder, tables=tables)
            (inventory.runs if run.complete else inventory.not_used).append(run)
    return inventory
