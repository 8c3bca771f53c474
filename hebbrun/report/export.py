"""``hebbrun-report <runs> --export parquet``: the complete runs' CSVs as typed Parquet files.

Layout of the export folder (default ``<results>/exports/<name>/``)::

    index.md                      what each file holds (rows, runs, columns)
    <experiment>/<table>.parquet  episodes, runs, timings and each extra table

One file per experiment and CSV, the complete runs of the experiment stacked: each row keeps
the run's own ``repeat`` and gains ``experiment``, ``run_id``, ``root_seed`` and
``protocol`` in front. Column types come from the run's contract (:class:`ReportContract`):
``int`` as a nullable 64-bit integer, ``float`` as double, ``bool`` as boolean, ``str`` as
string (an empty CSV field is null); keys as the runner writes them. Each file's Parquet
metadata ``hebbrun`` holds, per run, its id, root seed, protocol, git commit and contract
(JSON), so the file says where its rows come from.

The folder is written beside its target and swapped in whole, as a report is
(:func:`hebbrun.report.output.report_folder`). Needs ``pyarrow`` (the ``parquet`` extra):
without it the export ends with one line naming the extra, before anything is written.
"""

from __future__ import annotations

import importlib.util
import json
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import pandas as pd

from hebbrun.engine.results import EPISODE_KEYS, RUN_KEYS, TABLE_KEYS
from hebbrun.report.load import Inventory, RunData
from hebbrun.report.output import INDEX, check_target, report_folder

#: the export formats of ``--export``
FORMATS = ("parquet",)
#: pandas dtypes of the contract's column types (nullable: empty CSV fields stay missing)
DTYPES = {int: "Int64", float: "float64", bool: "boolean", str: "string"}
#: the key columns of each CSV (the runner's), their types
KEY_TYPES = {"arm": str, "repeat": int, "episode": int, "seed": str, "status": str}
#: columns each exported row gains, first
RUN_COLUMNS = ("experiment", "run_id", "root_seed", "protocol")
INSTALL_HINT = "pip install 'hebbrun[parquet]' (pyarrow)"


def parquet_available() -> bool:
    """pyarrow can be imported (pandas writes Parquet through it)."""
    return importlib.util.find_spec("pyarrow") is not None


def _keys(table: str) -> tuple[str, ...]:
    return {"episodes": EPISODE_KEYS, "runs": RUN_KEYS}.get(table, TABLE_KEYS)


def column_types(run: RunData, table: str) -> dict[str, type]:
    """Every column of ``table`` with its type: the keys, then the contract's metric columns
    (a table the contract does not describe, e.g. timings, keeps what pandas read)."""
    types = {k: KEY_TYPES[k] for k in _keys(table) if k in KEY_TYPES}
    if run.contract is not None:
        types.update(run.contract.metric_tables().get(table, {}))
    return types


def typed_frame(run: RunData, table: str) -> pd.DataFrame:
    """One run's CSV with the run columns in front and the contract's column types."""
    frame = run.table(table).copy()
    for column, kind in column_types(run, table).items():
        if column not in frame:
            continue
        if kind is bool:
            values = pd.to_numeric(frame[column], errors="coerce")
            frame[column] = values.map(lambda v: pd.NA if pd.isna(v) else bool(v)).astype(
                "boolean")
        elif kind is str:
            frame[column] = frame[column].map(lambda v: pd.NA if pd.isna(v) else str(v)).astype(
                "string")
        else:
            frame[column] = pd.to_numeric(frame[column], errors="coerce").astype(DTYPES[kind])
    front = {"experiment": run.experiment, "run_id": run.run_id,
             "root_seed": run.root_seed, "protocol": run.protocol}
    for position, (column, value) in enumerate(front.items()):
        frame.insert(position, column, value)
    frame["experiment"] = frame["experiment"].astype("string")
    frame["run_id"] = frame["run_id"].astype("string")
    frame["root_seed"] = frame["root_seed"].astype("Int64")
    frame["protocol"] = frame["protocol"].astype("string")
    return frame


def run_metadata(run: RunData) -> dict[str, Any]:
    """What a file's metadata says about one of its runs."""
    git = run.manifest.get("git") if isinstance(run.manifest.get("git"), Mapping) else {}
    return {"run_id": run.run_id, "root_seed": run.root_seed, "protocol": run.protocol,
            "git_commit": str(git.get("commit") or run.manifest.get("git_commit") or ""),
            "contract": run.contract.to_manifest() if run.contract is not None else None}


def _stem(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", text) or "unnamed"


def export_parquet(inventory: Inventory, out: Path) -> list[Path]:
    """Write the Parquet files of the complete runs of ``inventory`` into ``out`` (module
    docstring); returns the files in the order written. ReportInputError: pyarrow is
    missing, or ``out`` may not be written (nothing is written then)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    out = check_target(Path(out))
    by_experiment: dict[str, list[RunData]] = {}
    for run in sorted(inventory.runs, key=lambda r: (r.experiment, r.run_id)):
        by_experiment.setdefault(run.experiment, []).append(run)
    written: list[tuple[Path, int, int, list[str]]] = []
    with report_folder(out) as staging:
        for experiment, runs in by_experiment.items():
            names = list(dict.fromkeys(name for run in runs for name in run.tables))
            for name in names:
                members = [run for run in runs if run.table(name) is not None]
                frame = pd.concat([typed_frame(run, name) for run in members],
                                  ignore_index=True)
                table = pa.Table.from_pandas(frame, preserve_index=False)
                meta = {**(table.schema.metadata or {}), b"hebbrun": json.dumps(
                    {"experiment": experiment, "table": name,
                     "runs": [run_metadata(run) for run in members]}).encode()}
                relative = Path(_stem(experiment)) / f"{_stem(name)}.parquet"
                (staging / relative).parent.mkdir(parents=True, exist_ok=True)
                pq.write_table(table.replace_schema_metadata(meta), staging / relative)
                written.append((relative, len(frame), len(members), list(frame.columns)))
        (staging / INDEX).write_text(_index(written))
    return [out / relative for relative, *_ in written]


def _index(written: list[tuple[Path, int, int, list[str]]]) -> str:
    lines = ["# hebbrun Parquet export", "",
             "One file per experiment and CSV of its complete runs (read with "
             "`pandas.read_parquet`); the columns `experiment`, `run_id`, `root_seed`, "
             "`protocol` come first, then the CSV's own. Each file's metadata `hebbrun` names "
             "its runs with their contracts.", "",
             "| file | rows | runs | columns |", "|---|---:|---:|---|"]
    for relative, rows, runs, columns in written:
        lines.append(f"| [{relative.as_posix()}]({relative.as_posix()}) | {rows} | {runs} | "
                     f"{', '.join(columns)} |")
    return "\n".join(lines) + "\n"
