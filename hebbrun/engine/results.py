"""Run folders: creation, manifest, crash-safe per-repeat parts, and the final CSVs.

Layout and CSV schemas: results/README.md. Safety rules:

- run ids are ``<UTC time>-<8 random hex>`` and the folder is created exclusively, so two
  runs started in the same second never share a folder and nothing is ever overwritten;
- each finished (arm, repeat) is written as one part file by an atomic rename, with a
  checksum of its content, so a killed run loses at most the repeats in progress, and a
  resume skips exactly the repeats with an intact part (a truncated, empty or altered part
  is reported by path and its repeat re-run);
- every write goes through a temporary file that is removed again if the write fails (disk
  full, I/O error): such a failure is a :class:`StorageError` naming the file;
- the manifest records every input by content (track files: resolved path and sha256; the
  code: git commit, dirty flag and a sha256 of the package source; package versions), so
  a resume can refuse to mix inputs;
- the CSVs are rebuilt from the parts, sorted by (arm order, repeat, episode), with a fixed
  float format, so the same config and seed give byte-identical metric CSVs whatever the
  order in which repeats finished.
"""

from __future__ import annotations

import csv
import datetime as dt
import hashlib
import io
import json
import math
import os
import platform
import secrets
import socket
import subprocess
import sys
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import IO, Any

import numpy as np

EPISODE_KEYS = ("arm", "repeat", "episode")
RUN_KEYS = ("arm", "repeat", "seed", "status")
TIMING_COLUMNS = ("arm", "repeat", "stage", "wall_time_s", "steps")
TABLE_KEYS = ("arm", "repeat")
#: the installed (or checked-out) hebbrun package
PACKAGE_DIR = Path(__file__).resolve().parents[1]
PACKAGES = ("hebbrun", "numpy", "numba", "gymnasium", "hydra-core", "omegaconf", "pandas",
            "matplotlib", "stable-baselines3", "torch")


@dataclass
class RepeatResult:
    """What one finished repeat contributes to the CSVs (a protocol yields one per repeat).

    Attributes:
        repeat: the repeat index (as in the job).
        episodes: ordered per-episode metric rows (the runner prepends arm/repeat).
        run: the per-run metric row; must contain ``status`` ("complete", "diverged", ...).
        timing: wall-clock rows for ``timings.csv``, each with ``stage`` ("total" for the
            whole repeat, or a checkpoint name), ``wall_time_s`` and ``steps``; kept out of
            the metric CSVs so those stay byte-identical across runs.
        tables: rows of the protocol's extra tables (``extra_tables``), e.g. checkpoints.
        message: optional human-readable note for the log (e.g. why a seed diverged).
        artifacts: optional named numpy arrays saved to ``artifacts/<arm>_r<repeat>.npz``
            (trajectories for replays, weight traces).
        agent_state: the repeat's final learner state, the bytes of a file the learner's
            ``load`` reads (``Learner.dump``), saved to
            ``artifacts/<arm>_r<repeat>_agent<agent_suffix>`` and recorded in the manifest.
        agent_suffix: that file's suffix (``.npz``; SB3's ``.zip`` for PPO).
    """

    repeat: int
    episodes: list[dict[str, Any]]
    run: dict[str, Any]
    timing: list[dict[str, Any]]
    tables: dict[str, list[dict[str, Any]]] = field(default_factory=dict)
    message: str = ""
    artifacts: dict[str, np.ndarray] = field(default_factory=dict)
    agent_state: bytes | None = None
    agent_suffix: str = ".npz"


class StorageError(RuntimeError):
    """A file of a run could not be written or read back (disk full, I/O error, a corrupt
    part at merge time); the message names the file. The run ends as ``failed``."""


def utc_now() -> str:
    """Current UTC time, ISO 8601 with seconds."""
    return dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds")


def create_run_dir(root: Path, experiment_name: str) -> Path:
    """Create a fresh, collision-proof run folder ``root/<experiment>/<run id>``."""
    parent = root / experiment_name
    parent.mkdir(parents=True, exist_ok=True)
    while True:
        stamp = dt.datetime.now(dt.timezone.utc).strftime("%Y%m%d-%H%M%S")
        run_dir = parent / f"{stamp}-{secrets.token_hex(4)}"
        try:
            run_dir.mkdir()
            return run_dir
        except FileExistsError:
            continue


def git_state(cwd: Path) -> dict[str, Any]:
    """Commit and dirty flag of the checkout hebbrun runs from (None outside git)."""
    package_dir = PACKAGE_DIR

    def git(*args: str) -> str | None:
        try:
            out = subprocess.run(["git", *args], cwd=package_dir, capture_output=True, text=True,
                                 timeout=10)
        except (OSError, subprocess.TimeoutExpired):
            return None
        return out.stdout.strip() if out.returncode == 0 else None

    commit = git("rev-parse", "HEAD")
    status = git("status", "--porcelain", "--untracked-files=no")
    return {"commit": commit, "dirty": bool(status) if status is not None else None}


def package_versions() -> dict[str, str | None]:
    """Installed versions of the packages results depend on."""
    versions: dict[str, str | None] = {"python": platform.python_version()}
    for name in PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    return versions


def source_files() -> list[Path]:
    """The code a run may execute: every module of hebbrun (the report's statistics compute
    the objective a run stores and returns to a sweeper, so nothing is left out), hebbrun's
    Hydra sweeper plugin, and the modules named in ``HEBBRUN_PLUGINS``."""
    files = list(PACKAGE_DIR.rglob("*.py"))
    files.extend((PACKAGE_DIR.parent / "hydra_plugins" / "hebbrun_sweeper").glob("*.py"))
    for plugin in filter(None, os.environ.get("HEBBRUN_PLUGINS", "").split(",")):
        module = sys.modules.get(plugin.strip())
        origin = getattr(module, "__file__", None)
        if origin is None:
            continue
        origin = Path(origin).resolve()
        if origin.name == "__init__.py":
            files.extend(origin.parent.rglob("*.py"))
        else:
            files.append(origin)
    return sorted(set(files))


def code_sha256() -> str:
    """sha256 over the source files (:func:`source_files`): changes whenever code that runs
    changes, committed or not, installed from git or not."""
    digest = hashlib.sha256()
    for path in source_files():
        name = (path.relative_to(PACKAGE_DIR.parent) if path.is_relative_to(PACKAGE_DIR.parent)
                else path.name)
        digest.update(str(name).encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()


def code_state(cwd: Path) -> dict[str, Any]:
    """The code a run uses: git commit and dirty flag, source sha256, package versions."""
    return {"git": git_state(cwd), "code_sha256": code_sha256(), "packages": package_versions()}


def _sync(handle: IO) -> None:
    """Flush a file to the disk before it is renamed into place."""
    handle.flush()
    os.fsync(handle.fileno())


def write_atomic(path: Path, write: Callable[[IO], None], binary: bool = False) -> None:
    """Write ``path`` through a temporary file and an atomic rename: never a torn file, and
    no temporary file left behind when the write fails.

    Raises:
        StorageError: the write failed (disk full, I/O error), naming ``path``.
    """
    tmp = path.with_name(f".{path.name}.{secrets.token_hex(4)}.tmp")
    try:
        with (open(tmp, "wb") if binary else open(tmp, "w", encoding="utf-8")) as handle:
            write(handle)
            _sync(handle)
        os.replace(tmp, path)
    except BaseException as err:
        try:
            tmp.unlink()
        except OSError:
            pass
        if isinstance(err, OSError):
            reason = err.strerror or str(err) or type(err).__name__
            raise StorageError(f"{path}: cannot write ({reason})") from err
        raise


def write_json_atomic(path: Path, payload: Any) -> None:
    """Write JSON atomically (:func:`write_atomic`)."""
    text = json.dumps(payload, indent=2, default=_json_default)
    write_atomic(path, lambda handle: handle.write(text))


def _json_default(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def read_manifest(run_dir: Path) -> dict[str, Any]:
    """The manifest of a run folder."""
    with open(run_dir / "manifest.json") as handle:
        return json.load(handle)


def new_manifest(experiment: str, root_seed: int, seeds: dict[str, str], cwd: Path,
                 inputs: dict[str, dict[str, dict[str, str]]], code: dict[str, Any],
                 protocol: dict[str, Any] | None = None) -> dict:
    """Initial manifest of a run (status ``running``).

    Args:
        experiment: the experiment name.
        root_seed: the root seed.
        seeds: per-job seed identities (``"<arm>/<repeat>"`` -> entropy).
        cwd: the directory hebbrun was started in (relative inputs resolve there).
        inputs: per arm, the input files by content (``Arm.inputs``).
        code: :func:`code_state`.
        protocol: ``{"protocol": <name>, "contract": <ReportContract.to_manifest()>}``: what
            the CSVs hold, for the report.
    """
    return {
        "experiment": experiment,
        "status": "running",
        "started": utc_now(),
        "finished": None,
        "cwd": str(cwd),
        "git": code["git"],
        "code_sha256": code["code_sha256"],
        "packages": code["packages"],
        "host": {"hostname": socket.gethostname(), "platform": platform.platform(),
                 "cpus": os.cpu_count()},
        "inputs": inputs,
        "root_seed": root_seed,
        "seeds": seeds,
        "jobs_total": len(seeds),
        "jobs_done": 0,
        "resumed": [],
        **(protocol or {}),
    }


# --- parts ---------------------------------------------------------------------------------


def part_path(run_dir: Path, arm: str, repeat: int) -> Path:
    """Where the finished (arm, repeat) pair is stored until the CSVs are rebuilt."""
    return run_dir / ".parts" / arm / f"r{repeat:05d}.json"


def _canonical(payload: Any) -> str:
    """The text a part's checksum is computed over (sorted keys, no spaces)."""
    return json.dumps(payload, sort_keys=True, separators=(",", ":"), default=_json_default)


def write_part(run_dir: Path, arm: str, seed: str, result: RepeatResult) -> None:
    """Store one finished repeat atomically (artifacts first, then the part file).

    The part is ``{"sha256": <hex>, "part": {...}}``; the sha256 is over the canonical JSON
    text of ``part`` (:func:`_canonical`), so a truncated or altered file is detected.
    """
    if result.artifacts:
        art_dir = run_dir / "artifacts"
        art_dir.mkdir(exist_ok=True)
        write_atomic(art_dir / f"{arm}_r{result.repeat}.npz",
                     lambda handle: np.savez_compressed(handle, **result.artifacts), binary=True)
    agent = None
    if result.agent_state is not None:
        (run_dir / "artifacts").mkdir(exist_ok=True)
        name = f"artifacts/{arm}_r{result.repeat}_agent{result.agent_suffix}"
        write_atomic(run_dir / name, lambda handle: handle.write(result.agent_state), binary=True)
        agent = {"file": name, "sha256": hashlib.sha256(result.agent_state).hexdigest()}
    path = part_path(run_dir, arm, result.repeat)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise StorageError(f"{path.parent}: cannot create ({err.strerror or err})") from err
    payload = {
        "arm": arm, "repeat": result.repeat, "seed": seed, "episodes": result.episodes,
        "run": result.run, "timing": result.timing, "tables": result.tables,
        "message": result.message,
    }
    if agent is not None:
        payload["agent"] = agent
    # through JSON once, so that the text is exactly what reading the file gives back (numpy
    # scalars, integer keys)
    text = _canonical(json.loads(_canonical(payload)))
    digest = hashlib.sha256(text.encode()).hexdigest()
    write_atomic(path, lambda handle: handle.write(f'{{"sha256":"{digest}","part":{text}}}\n'))


def read_part(path: Path, arm: str, repeat: int, seed: str | None) -> tuple[dict | None, str]:
    """The part stored at ``path`` and ``""``, or ``None`` and what is wrong with it.

    A part is intact when it parses, its checksum matches, and it belongs to (``arm``,
    ``repeat``) with the run's ``seed`` for that job (``None``: not checked).
    """
    try:
        raw = path.read_bytes()
    except OSError as err:
        return None, f"unreadable ({err.strerror or err})"
    if not raw.strip():
        return None, "empty"
    try:
        data = json.loads(raw)
    except (ValueError, UnicodeDecodeError) as err:
        return None, f"truncated or unparsable ({str(err).splitlines()[0]})"
    if not isinstance(data, dict) or "sha256" not in data or not isinstance(data.get("part"),
                                                                            dict):
        return None, "no checksum (not written by this hebbrun version)"
    part = data["part"]
    if hashlib.sha256(_canonical(part).encode()).hexdigest() != data["sha256"]:
        return None, "checksum mismatch (the file was altered or damaged)"
    if part.get("arm") != arm or part.get("repeat") != repeat:
        return None, f"holds arm '{part.get('arm')}' repeat {part.get('repeat')}"
    if seed is not None and part.get("seed") != seed:
        return None, f"seed {part.get('seed')} is not the run's seed {seed} for this job"
    return part, ""


def scan_parts(run_dir: Path, arm: str,
               seeds: dict[int, str]) -> tuple[set[int], list[tuple[Path, str]]]:
    """Repeats of ``arm`` with an intact part (what a resume skips), and the damaged parts
    as (path, problem). ``seeds`` maps each repeat of the run to its seed identity; parts of
    other repeats are ignored."""
    folder = run_dir / ".parts" / arm
    done: set[int] = set()
    bad: list[tuple[Path, str]] = []
    if not folder.is_dir():
        return done, bad
    for path in sorted(folder.glob("r*.json")):
        try:
            repeat = int(path.stem[1:])
        except ValueError:
            continue
        if repeat not in seeds:
            continue
        part, problem = read_part(path, arm, repeat, seeds[repeat])
        if part is None:
            bad.append((path, problem))
        else:
            done.add(repeat)
    return done, bad


def set_aside(path: Path) -> Path:
    """Rename a damaged part to ``<name>.corrupt`` (kept for inspection, no longer counted)."""
    target = path.with_name(f"{path.name}.corrupt")
    os.replace(path, target)
    return target


def remove_temporary_files(run_dir: Path) -> list[Path]:
    """Delete leftovers of writes interrupted by a kill (``.<name>.<hex>.tmp``); only call
    while holding the run's lock."""
    removed = []
    for tmp in run_dir.rglob(".*.tmp"):
        try:
            tmp.unlink()
            removed.append(tmp)
        except OSError:
            pass
    return removed


def read_parts(run_dir: Path, arm_seeds: dict[str, dict[int, str]]) -> list[dict[str, Any]]:
    """All parts of the run, ordered by arm (in experiment order) then repeat.

    Args:
        run_dir: the run folder.
        arm_seeds: per arm (in experiment order), each repeat's seed identity.

    Raises:
        StorageError: a part is missing or damaged (named by path).
    """
    parts = []
    for arm, seeds in arm_seeds.items():
        for repeat in sorted(seeds):
            path = part_path(run_dir, arm, repeat)
            part, problem = read_part(path, arm, repeat, seeds[repeat]) if path.exists() \
                else (None, "missing")
            if part is None:
                raise StorageError(f"{path}: {problem}")
            parts.append(part)
    return parts


def saved_agents(parts: list[dict[str, Any]]) -> dict[str, dict]:
    """The saved final learner states of a run's parts (:func:`read_parts`), for the
    manifest's ``agents``: ``{arm: {"<repeat>": {"file": "artifacts/...", "sha256": ...}}}``
    (arms without any omitted)."""
    agents: dict[str, dict] = {}
    for part in parts:
        if part.get("agent"):
            agents.setdefault(part["arm"], {})[str(part["repeat"])] = part["agent"]
    return agents


# --- CSV -----------------------------------------------------------------------------------


def format_value(value: Any) -> str:
    """Deterministic CSV text of one value: shortest round-trip floats, 0/1 booleans, an
    empty field for a non-finite float (the report refuses 'inf' as an edit)."""
    if value is None:
        return ""
    if isinstance(value, (bool, np.bool_)):
        return "1" if value else "0"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        value = float(value)
        if not math.isfinite(value):  # no value (NaN), or none a reader can use (inf)
            return ""
        return repr(value)
    return str(value)


def csv_text(columns: Sequence[str], rows: Iterable[dict[str, Any]]) -> str:
    """CSV text with a header, values in ``columns`` order; unknown keys are an error."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(columns)
    for row in rows:
        extra = set(row) - set(columns)
        if extra:
            raise KeyError(f"row has columns not in the schema: {sorted(extra)}")
        writer.writerow([format_value(row.get(col)) for col in columns])
    return buffer.getvalue()


def sha256_text(text: str) -> str:
    """sha256 of ``text`` as the UTF-8 bytes :func:`write_text_atomic` writes."""
    return hashlib.sha256(text.encode()).hexdigest()


def write_text_atomic(path: Path, text: str) -> None:
    """Write text atomically (:func:`write_atomic`)."""
    write_atomic(path, lambda handle: handle.write(text))


def csv_texts(parts: list[dict[str, Any]], episode_columns: Sequence[str],
              run_columns: Sequence[str], extra_tables: dict[str, Sequence[str]]
              ) -> dict[str, str]:
    """The text of every CSV of a run from its parts (:func:`read_parts`), by file name:
    episodes.csv, runs.csv, timings.csv and the extra tables. What the runner writes, and
    what the report rebuilds to check a CSV that is not the one the run wrote."""
    episodes, runs, timings = [], [], []
    tables: dict[str, list[dict[str, Any]]] = {name: [] for name in extra_tables}
    for part in parts:
        keys = {"arm": part["arm"], "repeat": part["repeat"]}
        for index, row in enumerate(part["episodes"]):
            episodes.append({**keys, "episode": index, **row})
        runs.append({**keys, "seed": part["seed"], **part["run"]})
        for row in part["timing"]:
            timings.append({**keys, **row})
        for name in extra_tables:
            for row in part["tables"].get(name, []):
                tables[name].append({**keys, **row})
    texts = {"episodes.csv": csv_text((*EPISODE_KEYS, *episode_columns), episodes),
             "runs.csv": csv_text((*RUN_KEYS, *run_columns), runs),
             "timings.csv": csv_text(TIMING_COLUMNS, timings)}
    for name, columns in extra_tables.items():
        texts[f"{name}.csv"] = csv_text((*TABLE_KEYS, *columns), tables[name])
    return texts


def write_csvs(run_dir: Path, parts: list[dict[str, Any]], episode_columns: Sequence[str],
               run_columns: Sequence[str], extra_tables: dict[str, Sequence[str]]
               ) -> dict[str, str]:
    """Rebuild episodes.csv, runs.csv, timings.csv and extra tables from the parts; returns
    each file's sha256 by name, which the manifest records (``csvs``) so that a reader can
    tell the CSVs the run wrote from edited ones."""
    digests = {}
    for name, text in csv_texts(parts, episode_columns, run_columns, extra_tables).items():
        write_text_atomic(run_dir / name, text)
        digests[name] = sha256_text(text)
    return digests
