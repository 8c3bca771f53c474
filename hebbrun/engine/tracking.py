"""Experiment tracking: every CSV row of every agent streamed to TensorBoard and MLflow.

``runner.loggers=[tensorboard,mlflow]`` (either or both; the optional extra
``pip install 'hebbrun[track]'``). As each repeat is stored, its ``episodes.csv`` rows and
the rows of the protocol's extra tables (``checkpoints.csv``: frozen evaluations) are
logged, one series per numeric column (``episodes/laps``, ``checkpoints/eval_laps``), the
step being the row's ``episode`` (or ``checkpoint``, ``steps``, ``tick`` column; else its
position). Every series is tagged with the run id, the arm, the repeat, the seed and the
commit, so runs are compared by what they are:

- ``tensorboard``: event files in ``<run folder>/tensorboard/<arm>/r<repeat>/``, written by
  tensorboardX (a pure-Python writer on numpy and protobuf: no TensorFlow and no torch,
  which ``torch.utils.tensorboard`` would need, nor TensorBoard's server packages). A run
  folder is unique, so a re-run never adds a curve to another run's; a repeat re-run on a
  resume replaces its own events file. ``tensorboard --logdir results/`` shows them all.
- ``mlflow``: one MLflow run per (run, arm, repeat) in the MLflow experiment named after
  the hebbrun experiment, into ``runner.mlflow_uri``; by default a local SQLite database
  ``sqlite:///<runner.results_dir>/mlflow.db`` (``mlflow ui --backend-store-uri ...``).
  MLflow's own run ids are unique, so re-runs never merge either.

The loggers only read what the run stores: no CSV byte changes with or without them. A
logger that fails (a locked database) warns in run.log; the run and its CSVs go on.

W&B is not offered (``runner.loggers=[wandb]`` is refused in one line, saying why): its
offline mode keeps the history in a binary ``.wandb`` file that wandb 0.31 no longer has a
Python reader for, so no test could read every row back as the TensorBoard and MLflow tests
do, and its install (about 100 MB, a Go service binary, OpenTelemetry, pydantic) would add
minutes to every CI run. The TensorBoard event files under the run folder are what W&B's
TensorBoard import reads.
"""

from __future__ import annotations

import importlib.util
import logging
import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hebbrun.core.config import ConfigError, did_you_mean

log = logging.getLogger("hebbrun")

#: the loggers of ``runner.loggers`` and the module each needs (the ``[track]`` extra)
LOGGER_MODULES = {"tensorboard": "tensorboardX", "mlflow": "mlflow"}
#: trackers hebbrun does not offer, and why (the one-line refusal names it)
NOT_OFFERED = {"wandb": "W&B is not offered (its offline history cannot be read back and "
                        "checked; see the README's Tracking section): log to tensorboard and "
                        "import the event files into W&B"}
#: columns whose value is a row's step, in order of preference
STEP_COLUMNS = ("episode", "checkpoint", "episodes", "steps", "tick")
#: columns that identify a row, never logged as a series
KEY_COLUMNS = ("arm", "repeat", "seed", "status")
#: MLflow's largest batch of metrics per call
MLFLOW_BATCH = 1000


def check_loggers(names: Sequence[str], where: str = "runner.loggers") -> tuple[str, ...]:
    """The validated ``runner.loggers``: known names, each importable (else ConfigError,
    one line, naming the extra to install)."""
    chosen = []
    for name in names:
        name = str(name)
        if name in NOT_OFFERED:
            raise ConfigError(f"{where}: {NOT_OFFERED[name]} (loggers: "
                              f"{', '.join(LOGGER_MODULES)})")
        if name not in LOGGER_MODULES:
            raise ConfigError(f"{where}: unknown logger '{name}'"
                              f"{did_you_mean(name, list(LOGGER_MODULES))} "
                              f"(loggers: {', '.join(LOGGER_MODULES)})")
        if importlib.util.find_spec(LOGGER_MODULES[name]) is None:
            raise ConfigError(f"{where}: logger '{name}' needs {LOGGER_MODULES[name]}, the "
                              "optional extra: pip install 'hebbrun[track]'")
        if name not in chosen:
            chosen.append(name)
    return tuple(chosen)


def default_mlflow_uri(results_root: Path) -> str:
    """The default MLflow store: a SQLite database in the results folder."""
    return f"sqlite:///{Path(results_root).resolve() / 'mlflow.db'}"


@dataclass(frozen=True)
class Tracking:
    """What the loggers of one run need (picklable: it travels to the worker processes)."""

    loggers: tuple[str, ...]
    run_dir: str
    experiment: str
    commit: str
    mlflow_uri: str = ""
    extra_tags: Mapping[str, str] = field(default_factory=dict)

    def tags(self, arm: str, repeat: int, seed: str) -> dict[str, str]:
        """The tags of every series of one (arm, repeat)."""
        return {"hebbrun.run_id": Path(self.run_dir).name, "hebbrun.experiment": self.experiment,
                "hebbrun.arm": arm, "hebbrun.repeat": str(repeat), "hebbrun.seed": seed,
                "hebbrun.commit": self.commit, "hebbrun.run_dir": self.run_dir,
                **self.extra_tags}

    def log_repeat(self, arm: str, repeat: int, seed: str, episodes: Sequence[Mapping],
                   tables: Mapping[str, Sequence[Mapping]]) -> None:
        """Log one stored repeat to every logger; a failing logger warns and is skipped."""
        series = {"episodes": rows_series(episodes)}
        series.update({name: rows_series(rows) for name, rows in tables.items()})
        tags = self.tags(arm, repeat, seed)
        for name in self.loggers:
            try:
                WRITERS[name](self, arm, repeat, tags, series)
            except Exception as err:  # the CSVs are the record; a tracker is a view of them
                log.warning("runner.loggers: %s could not log arm '%s' repeat %d: %s: %s",
                            name, arm, repeat, type(err).__name__,
                            (str(err).splitlines() or [""])[0])


def _number(value: Any) -> float | None:
    if isinstance(value, bool):
        return float(value)
    if isinstance(value, (int, float)) and math.isfinite(float(value)):
        return float(value)
    try:  # numpy scalars
        number = float(value)
    except (TypeError, ValueError):
        return None
    return number if math.isfinite(number) and not isinstance(value, str) else None


def rows_series(rows: Sequence[Mapping]) -> dict[str, list[tuple[int, float]]]:
    """``{column: [(step, value), ...]}`` of the numeric cells of ``rows`` (CSV rows of one
    repeat); the step is the row's first :data:`STEP_COLUMNS` column, else its position."""
    series: dict[str, list[tuple[int, float]]] = {}
    for position, row in enumerate(rows):
        step = next((row[c] for c in STEP_COLUMNS if _number(row.get(c)) is not None),
                    position)
        for column, value in row.items():
            number = None if column in KEY_COLUMNS else _number(value)
            if number is not None:
                series.setdefault(str(column), []).append((int(step), number))
    return series


# --------------------------------------------------------------------------- writers


def tensorboard_dir(run_dir: str | Path, arm: str, repeat: int) -> Path:
    """Where the event files of one (arm, repeat) go."""
    return Path(run_dir) / "tensorboard" / arm / f"r{repeat}"


def _write_tensorboard(tracking: Tracking, arm: str, repeat: int, tags: dict[str, str],
                       series: dict[str, dict[str, list[tuple[int, float]]]]) -> None:
    from tensorboardX import SummaryWriter

    folder = tensorboard_dir(tracking.run_dir, arm, repeat)
    if folder.is_dir():  # a repeat re-run on a resume: its curve replaces the lost attempt's
        for old in folder.glob("events.out.tfevents.*"):
            old.unlink()
    writer = SummaryWriter(logdir=str(folder), flush_secs=3600)
    try:
        writer.add_text("hebbrun/tags", "  \n".join(f"{k}: {v}" for k, v in tags.items()), 0)
        for table, columns in series.items():
            for column, points in columns.items():
                for step, value in points:
                    writer.add_scalar(f"{table}/{column}", value, step)
    finally:
        writer.close()


def _write_mlflow(tracking: Tracking, arm: str, repeat: int, tags: dict[str, str],
                  series: dict[str, dict[str, list[tuple[int, float]]]]) -> None:
    from mlflow.entities import Metric, RunStatus
    from mlflow.exceptions import MlflowException
    from mlflow.tracking import MlflowClient

    # MLflow logs INFO lines on creating its database tables (its import sets the level)
    logging.getLogger("mlflow").setLevel(logging.WARNING)
    client = MlflowClient(tracking_uri=tracking.mlflow_uri)
    experiment = client.get_experiment_by_name(tracking.experiment)
    if experiment is not None:
        experiment_id = experiment.experiment_id
    else:  # artifacts (none logged today) would stay in the results folder too
        artifacts = Path(tracking.run_dir).parent.parent / "mlflow-artifacts"
        try:
            experiment_id = client.create_experiment(tracking.experiment,
                                                     artifact_location=artifacts.as_uri())
        except MlflowException:  # another worker process created it meanwhile
            experiment_id = client.get_experiment_by_name(tracking.experiment).experiment_id
    run = client.create_run(experiment_id, tags=tags,
                            run_name=f"{Path(tracking.run_dir).name}/{arm}/r{repeat}")
    now = int(time.time() * 1000)
    metrics = [Metric(f"{table}/{column}", value, now, step)
               for table, columns in series.items()
               for column, points in columns.items() for step, value in points]
    for start in range(0, len(metrics), MLFLOW_BATCH):
        client.log_batch(run.info.run_id, metrics=metrics[start:start + MLFLOW_BATCH])
    client.set_terminated(run.info.run_id, RunStatus.to_string(RunStatus.FINISHED))


WRITERS = {"tensorboard": _write_tensorboard, "mlflow": _write_mlflow}
