"""Are a run's CSVs the ones the run wrote? Checked against its parts and its manifest.

The runner records each CSV's sha256 in the manifest when the run completes (``csvs``). A
CSV whose sha256 is the recorded one is what the run wrote. Any other CSV was edited (a row
removed or repeated, columns swapped, a value changed, an arm renamed): the CSV is rebuilt
from the run's checksummed parts (``.parts/``, as the runner built it) and the first
difference is named. A run folder whose manifest records no sha256 (written before it did)
is checked against what its manifest does record: each (arm, repeat) once in runs.csv and,
when it records the ``seeds``, one row per job with the job's seed and no arm the run does
not have.

:func:`edited_problems` returns the differences as ``(file, problem)``; the caller refuses
the run (the default) or reports it marked ``edited`` (``hebbrun-report --allow-edited``,
``hebbrun.load(..., allow_edited=True)``).
"""

from __future__ import annotations

import csv
import hashlib
import io
from collections import Counter
from pathlib import Path
from typing import Any

from hebbrun.engine import results
from hebbrun.protocols.base import ReportContract

#: ``(file, problem)``: one difference between a CSV and what the run wrote
Problem = tuple[Path, str]


def _rows(text: str) -> list[list[str]]:
    return list(csv.reader(io.StringIO(text)))


def _quote(value: str, limit: int = 40) -> str:
    return repr(value if len(value) <= limit else value[:limit] + "...")


def describe(actual: str, expected: str) -> str:
    """The first difference between a CSV's text and the text the run wrote (one line)."""
    got, want = _rows(actual), _rows(expected)
    if not got:
        return "empty, the run wrote a header and rows"
    head, want_head = got[0], want[0] if want else []
    if head != want_head:
        if sorted(head) == sorted(want_head):
            moved = [want_head[i] for i in range(len(head)) if head[i] != want_head[i]]
            if len(moved) == 2:
                return f"columns {moved[0]} and {moved[1]} swapped in the header"
            return f"the header has the run's columns in another order ({', '.join(moved)})"
        extra = [c for c in head if c not in want_head]
        gone = [c for c in want_head if c not in head]
        bits = ([f"column(s) {', '.join(extra)} not written by the run"] if extra else []) + \
            ([f"column(s) {', '.join(gone)} missing"] if gone else [])
        return "; ".join(bits) or "the header differs from the run's"
    body, want_body = got[1:], want[1:]
    keys = [i for i, name in enumerate(head) if name in ("arm", "repeat", "episode", "stage")]

    def key(row: list[str]) -> tuple[str, ...]:
        return tuple(row[i] if i < len(row) else "" for i in keys)

    arms = list(dict.fromkeys(row[0] for row in want_body if row))
    if head and head[0] == "arm":
        for row in body:
            if row and row[0] not in arms:
                return f"arm {_quote(row[0])} is not an arm of the run ({', '.join(arms)})"
    have, wanted = Counter(map(key, body)), Counter(map(key, want_body))
    for row_key, count in have.items():
        if count > wanted.get(row_key, 0) and wanted.get(row_key, 0):
            return (f"{len(body):,} rows, the run wrote {len(want_body):,} (the row of "
                    f"{_key_text(head, keys, row_key)} appears {count} times)")
    for row_key in wanted:
        if have.get(row_key, 0) < wanted[row_key]:
            return (f"{len(body):,} rows, the run wrote {len(want_body):,} (no row of "
                    f"{_key_text(head, keys, row_key)})")
    for number, (row, want_row) in enumerate(zip(body, want_body), start=1):
        if row != want_row:
            for column, (value, want_value) in enumerate(zip(row, want_row)):
                if value != want_value:
                    return (f"row {number}, column {head[column]}: {_quote(value)}, the run "
                            f"wrote {_quote(want_value)}")
            return f"row {number} has {len(row)} fields, the run wrote {len(want_row)}"
    if len(body) != len(want_body):
        return f"{len(body):,} rows, the run wrote {len(want_body):,}"
    return "the same values in other bytes (spacing, quoting or line ends)"


def _key_text(head: list[str], keys: list[int], row_key: tuple[str, ...]) -> str:
    return " ".join(f"{head[i]} {value!r}" if head[i] == "arm" else f"{head[i]} {value}"
                    for i, value in zip(keys, row_key))


def _parts_texts(run_dir: Path, manifest: dict[str, Any],
                 contract: ReportContract) -> dict[str, str] | None:
    """The CSV texts rebuilt from the run's parts, or None when the parts cannot be read
    (removed, damaged: then only the sha256 says the file is not the run's)."""
    seeds: dict[str, dict[int, str]] = {}
    for job, seed in (manifest.get("seeds") or {}).items():
        arm, _, repeat = str(job).rpartition("/")
        try:
            seeds.setdefault(arm, {})[int(repeat)] = str(seed)
        except ValueError:
            return None
    if not seeds:
        return None
    try:
        parts = results.read_parts(run_dir, seeds)
        return results.csv_texts(parts, tuple(contract.episodes), tuple(contract.runs),
                                 {name: tuple(t) for name, t in contract.tables.items()})
    except (results.StorageError, KeyError, TypeError, ValueError):
        return None


def edited_problems(run_dir: Path, manifest: dict[str, Any], contract: ReportContract,
                    raw: dict[str, bytes]) -> list[Problem]:
    """Every CSV of a complete run that is not the one the run wrote, with its first
    difference (module docstring). ``raw``: the bytes of the run's CSVs by file name."""
    recorded = manifest.get("csvs")
    if isinstance(recorded, dict) and recorded:
        return _against_record(run_dir, manifest, contract, raw, recorded)
    return _against_manifest(run_dir, manifest, raw)


def _against_record(run_dir: Path, manifest: dict[str, Any], contract: ReportContract,
                    raw: dict[str, bytes], recorded: dict[str, Any]) -> list[Problem]:
    problems: list[Problem] = []
    rebuilt: dict[str, str] | None = None
    for name, digest in recorded.items():
        data = raw.get(name)
        if data is None:
            problems.append((run_dir / name, "missing, the run wrote it"))
            continue
        if hashlib.sha256(data).hexdigest() == digest:
            continue
        if rebuilt is None:
            rebuilt = _parts_texts(run_dir, manifest, contract) or {}
        if name in rebuilt:
            problem = describe(data.decode("utf-8", errors="replace"), rebuilt[name])
        else:
            problem = (f"sha256 {hashlib.sha256(data).hexdigest()[:12]}, the run wrote "
                       f"{str(digest)[:12]} (no intact parts to compare with)")
        problems.append((run_dir / name, problem))
    return problems


def _against_manifest(run_dir: Path, manifest: dict[str, Any],
                      raw: dict[str, bytes]) -> list[Problem]:
    """For a run folder whose manifest records no sha256: runs.csv against its jobs."""
    data = raw.get("runs.csv")
    if data is None:
        return []
    rows = _rows(data.decode("utf-8", errors="replace"))
    if not rows or rows[0][:2] != ["arm", "repeat"]:
        return []  # the contract check names what is wrong with the header
    head, body = rows[0], rows[1:]
    file = run_dir / "runs.csv"
    seeds = manifest.get("seeds") if isinstance(manifest.get("seeds"), dict) else None
    have = Counter((row[0], row[1]) for row in body if len(row) >= 2)
    for (arm, repeat), count in have.items():
        if count > 1:
            jobs_text = f"the run has {len(seeds):,} jobs" if seeds is not None else \
                "one row per job"
            return [(file, f"{len(body):,} rows, {jobs_text} (the row of arm {arm!r} repeat "
                           f"{repeat} appears {count} times)")]
    if seeds is not None:
        jobs = {tuple(str(job).rsplit("/", 1)): str(seed) for job, seed in seeds.items()}
        arms = list(dict.fromkeys(arm for arm, _ in jobs))
        where = head.index("seed") if "seed" in head else None
        for row in body:
            key = (row[0], row[1]) if len(row) >= 2 else ("", "")
            if key[0] not in arms:
                return [(file, f"arm {key[0]!r} is not an arm of the run ({', '.join(arms)})")]
            if key not in jobs:
                return [(file, f"arm {key[0]!r} repeat {key[1]} is not a job of the run")]
            if where is not None and where < len(row) and row[where] != jobs[key]:
                return [(file, f"arm {key[0]!r} repeat {key[1]}: seed {row[where]!r}, the "
                               f"run's is {jobs[key]!r}")]
        if len(body) != len(jobs):
            return [(file, f"{len(body):,} rows, the run has {len(jobs):,} jobs")]
    # a manifest without seeds (hand-made, or older than the seeds record) says too little
    # to check more: its jobs_total counted what was asked, not always what ran
    return []
