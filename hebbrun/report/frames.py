"""``hebbrun.load``: every run under a folder as one tidy pandas DataFrame.

    >>> import hebbrun
    >>> runs = hebbrun.load("results/laps_original")          # runs.csv of every run
    >>> runs.groupby(["agent.name", "root_seed"])["laps"].mean()

One row per CSV row of every complete run found at or below ``path``, with the run's
identity (``run_id``, ``experiment``, ``root_seed``, ``run_status``), the CSV's own
columns (``arm``, ``repeat``, ``seed``, ``status``, the metrics) and the run's resolved
config of that row's arm flattened into dotted columns (``agent.learning_rate``,
``env.sensor_length``, ``protocol.ticks``, ...), so a sweep is one ``groupby`` away.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # pandas is imported on first use: ``import hebbrun`` stays light
    import pandas as pd

TABLES = ("episodes", "runs", "checkpoints", "timings")
IDENTITY = ["run_id", "experiment", "arm", "repeat", "seed", "status", "root_seed",
            "run_status"]


def load(path: str | Path = "results", table: str = "runs", *,
         allow_edited: bool = False) -> pd.DataFrame:
    """One DataFrame of ``table`` over every complete run folder under ``path``.

    Args:
        path: a run folder, an experiment folder or a results folder.
        table: ``"episodes"``, ``"runs"``, ``"checkpoints"`` (angle_sweep) or ``"timings"``.
        allow_edited: also load complete runs whose CSVs are not the ones the run wrote
            (hebbrun.report.verify); the frame then has an ``edited`` column (True for the
            rows of such runs). By default such a run is refused.

    Returns:
        The rows of every run that has the table, identity columns first (``run_id``,
        ``experiment``, ``arm``, ``repeat``, ``seed``, ``status``, ``root_seed``,
        ``run_status``), then the CSV's metric columns, then the config columns. ``seed``
        and ``status`` are those of runs.csv (joined for the other tables). Empty, with the
        identity columns, when no run has the table. Runs that are not complete have no CSVs
        and give no rows.

    Raises:
        ValueError: an unknown ``table``.
        hebbrun.report.load.ReportInputError: ``path`` is missing or holds no runs, or a
            complete run's files are unreadable, or (without ``allow_edited``) a CSV is not
            the one the run wrote (the message names the file and the difference).
    """
    import pandas as pd

    from hebbrun.report.configs import flat_arm_configs
    from hebbrun.report.load import collect

    if table not in TABLES:
        raise ValueError(f"table {table!r}: expected one of {', '.join(TABLES)}")
    frames = []
    for run in collect([Path(path)], allow_edited=allow_edited).runs:
        frame = run.table(table)
        if frame is None:
            continue
        frame = frame.copy()
        frame["arm"] = frame["arm"].astype(str)
        runs = run.table("runs")
        if table != "runs" and runs is not None:
            keys = runs[["arm", "repeat", "seed", "status"]].assign(arm=runs["arm"].astype(str))
            frame = frame.drop(columns=[c for c in ("seed", "status") if c in frame])
            frame = frame.merge(keys, on=["arm", "repeat"], how="left")
        frame.insert(0, "run_id", run.run_id)
        frame.insert(1, "experiment", run.experiment)
        frame["root_seed"] = run.root_seed
        frame["run_status"] = run.status
        if allow_edited:
            frame["edited"] = bool(run.edited)
        per_arm = flat_arm_configs(run.config)
        config = pd.DataFrame([{"arm": arm, **{k: v for k, v in flat.items()
                                               if k not in frame.columns}}
                               for arm, flat in per_arm.items()])
        if not config.empty:
            frame = frame.merge(config, on="arm", how="left")
        frames.append(frame)
    if not frames:
        return pd.DataFrame(columns=[*IDENTITY, *(["edited"] if allow_edited else [])])
    merged = pd.concat(frames, ignore_index=True, sort=False)
    first = [c for c in IDENTITY if c in merged.columns]
    return merged[first + [c for c in merged.columns if c not in first]]
