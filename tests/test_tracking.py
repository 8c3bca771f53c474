"""runner.loggers: every episodes.csv / checkpoints.csv row of every agent streamed to
TensorBoard and MLflow, tagged with run id, arm, repeat, seed and commit; read back with the
trackers' own readers (MLflow's MlflowClient on the SQLite store, TensorBoard's
EventAccumulator); no CSV byte changes; re-runs never merge (hebbrun.engine.tracking)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

import hebbrun
from hebbrun.core.config import ConfigError
from hebbrun.engine.tracking import rows_series

pytest.importorskip("mlflow")
pytest.importorskip("tensorboardX")

LAPS = ["protocol=laps", "agent=raahn", "protocol.ticks=400", "protocol.segment_ticks=100",
        "repeats=2"]


def run(tmp_path: Path, *overrides: str) -> Path:
    return hebbrun.run(None, [*LAPS, "runner.results_dir=results", *overrides], cwd=tmp_path)


def mlflow_runs(db: Path, experiment: str) -> list:
    from mlflow.tracking import MlflowClient

    client = MlflowClient(tracking_uri=f"sqlite:///{db}")
    found = client.get_experiment_by_name(experiment)
    return client, client.search_runs([found.experiment_id], order_by=["tags.`hebbrun.repeat`"])


def test_mlflow_and_tensorboard_hold_every_episodes_row(tmp_path):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    run_dir = run(tmp_path, "runner.loggers=[tensorboard,mlflow]")
    episodes = pd.read_csv(run_dir / "episodes.csv")
    manifest = json.loads((run_dir / "manifest.json").read_text())
    client, runs = mlflow_runs(tmp_path / "results" / "mlflow.db", "laps")
    assert len(runs) == 2  # one MLflow run per (run, arm, repeat)
    for repeat, found in enumerate(runs):
        tags = found.data.tags
        assert tags["hebbrun.run_id"] == run_dir.name
        assert tags["hebbrun.arm"] == "raahn"
        assert tags["hebbrun.repeat"] == str(repeat)
        assert tags["hebbrun.seed"] == manifest["seeds"][f"raahn/{repeat}"]
        assert tags["hebbrun.commit"] == str(manifest["git"]["commit"] or "unknown")
        assert found.info.status == "FINISHED"
        rows = episodes[episodes.repeat == repeat]
        assert len(rows) == 4  # 400 ticks in segments of 100
        for column in ("laps", "crashes", "mean_modulation", "weight_norm_output"):
            history = client.get_metric_history(found.info.run_id, f"episodes/{column}")
            assert [(m.step, m.value) for m in sorted(history, key=lambda m: m.step)] == \
                list(zip(rows.episode, rows[column].astype(float)))
        events = EventAccumulator(str(run_dir / "tensorboard" / "raahn" / f"r{repeat}"))
        events.Reload()
        scalars = events.Scalars("episodes/laps")
        assert [s.step for s in scalars] == list(rows.episode)
        assert [s.value for s in scalars] == pytest.approx(list(rows.laps), rel=1e-6)


def test_logging_changes_no_csv_byte_and_reruns_never_merge(tmp_path):
    plain = run(tmp_path)
    logged = [run(tmp_path, "runner.loggers=[mlflow]") for _ in range(2)]
    for name in ("episodes.csv", "runs.csv"):
        assert {(r / name).read_bytes() for r in [plain, *logged]} == \
            {(plain / name).read_bytes()}
    _, runs = mlflow_runs(tmp_path / "results" / "mlflow.db", "laps")
    assert len(runs) == 4  # two hebbrun runs x two repeats, each its own MLflow run
    assert {r.data.tags["hebbrun.run_id"] for r in runs} == {r.name for r in logged}
    assert len({r.info.run_id for r in runs}) == 4


def test_checkpoint_rows_are_logged_with_their_training_episodes(tmp_path):
    run_dir = hebbrun.run("lqr_angle_sweep", [
        "protocol.eval_episodes=2", "protocol.max_episodes=2", "protocol.checkpoints=[1]",
        "runner.loggers=[mlflow]"], cwd=tmp_path)
    checkpoints = pd.read_csv(run_dir / "checkpoints.csv")
    client, runs = mlflow_runs(tmp_path / "results" / "mlflow.db", "lqr_angle_sweep")
    assert sorted(r.data.tags["hebbrun.arm"] for r in runs) == sorted(checkpoints.arm)
    for found in runs:
        row = checkpoints[checkpoints.arm == found.data.tags["hebbrun.arm"]].iloc[0]
        [metric] = client.get_metric_history(found.info.run_id, "checkpoints/eval_accuracy")
        assert (metric.step, metric.value) == (int(row.episodes), float(row.eval_accuracy))


def test_rows_series_steps_and_skipped_cells():
    rows = [{"arm": "a", "repeat": 0, "episode": 0, "laps": 1.5, "agent": "raahn", "x": None},
            {"arm": "a", "repeat": 0, "episode": 1, "laps": 2.0, "agent": "raahn", "x": True}]
    assert rows_series(rows) == {"episode": [(0, 0.0), (1, 1.0)], "laps": [(0, 1.5), (1, 2.0)],
                                 "x": [(1, 1.0)]}
    assert rows_series([{"steps": 30, "v": 1}, {"v": float("nan")}]) == \
        {"steps": [(30, 30.0)], "v": [(30, 1.0)]}


@pytest.mark.parametrize("value, message", [
    ("[tensorbord]", "runner.loggers: unknown logger 'tensorbord' (did you mean "
                     "'tensorboard'?) (loggers: tensorboard, mlflow)"),
    ("[wandb]", "runner.loggers: W&B is not offered (its offline history cannot be read back "
                "and checked; see the README's Tracking section): log to tensorboard and "
                "import the event files into W&B (loggers: tensorboard, mlflow)"),
])
def test_an_unknown_logger_is_refused_before_anything_exists(tmp_path, value, message):
    with pytest.raises(ConfigError) as err:
        run(tmp_path, f"runner.loggers={value}")
    assert str(err.value) == message
    assert not (tmp_path / "results").exists()
    done = subprocess.run([sys.executable, "-m", "hebbrun.engine.cli", *LAPS,
                           f"runner.loggers={value}"], cwd=tmp_path, capture_output=True,
                          text=True, timeout=300)
    assert (done.returncode, done.stderr) == (2, f"hebbrun: error: {message}\n")
    assert not (tmp_path / "results").exists()


def test_worker_processes_log_and_keep_agents_as_one_process_does(tmp_path):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    small = ["protocol=laps", "agent=hebbian", "protocol.ticks=200", "repeats=2",
             "runner.loggers=[tensorboard]", "runner.save_agents=1"]
    one = hebbrun.run(None, small, cwd=tmp_path)
    two = hebbrun.run(None, [*small, "runner.workers=2"], cwd=tmp_path)
    for run_dir in (one, two):
        episodes = pd.read_csv(run_dir / "episodes.csv")
        for repeat in (0, 1):
            events = EventAccumulator(str(run_dir / "tensorboard" / "hebbian" / f"r{repeat}"))
            events.Reload()
            assert [s.value for s in events.Scalars("episodes/crashes")] == \
                list(episodes[episodes.repeat == repeat].crashes)
        assert sorted(p.name for p in (run_dir / "artifacts").glob("*_agent.npz")) == \
            ["hebbian_r0_agent.npz"]
    assert (one / "episodes.csv").read_bytes() == (two / "episodes.csv").read_bytes()


def test_a_logger_without_its_package_names_the_extra(tmp_path, monkeypatch):
    from hebbrun.engine import tracking

    monkeypatch.setitem(tracking.LOGGER_MODULES, "mlflow", "hebbrun_no_such_module")
    with pytest.raises(ConfigError) as err:
        run(tmp_path, "runner.loggers=[mlflow]")
    assert str(err.value) == ("runner.loggers: logger 'mlflow' needs hebbrun_no_such_module, "
                              "the optional extra: pip install 'hebbrun[track]'")
    assert not (tmp_path / "results").exists()
