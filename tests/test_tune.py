"""Hyperparameter search: the app returns the run's objective to the sweeper, so
``hydra/sweeper=optuna`` works; the tune_global_reward preset runs through the real command;
a failed point is a failed Optuna trial and the sweep goes on (hebbrun.engine.objective, cli,
sweep).

The sweeps keep their Optuna study in an SQLite file, so the tests read what Optuna itself
recorded for each trial (state and value)."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import optuna
import pytest
import yaml

from hebbrun.core.config import ConfigError
from hebbrun.core.stats import STATISTICS
from hebbrun.engine.objective import AGGREGATES, Objective, parse_objective

ROOT = Path(__file__).resolve().parent.parent
PLUGIN_CONF = ROOT / "tests" / "plugins" / "conf"
COUNTING = ["-cd", str(PLUGIN_CONF), "protocol=counting", "env=counting_env",
            "agent=counting_agent", "modulation=counting_modulation", "runner.progress=false"]
TINY = ["repeats=1", "protocol.episodes=1", "protocol.ticks_per_episode=60",
        "runner.progress=false"]


def hebbrun(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "hebbrun.engine.cli", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=600)


def study_trials(db: Path, name: str) -> list:
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    return optuna.load_study(study_name=name, storage=f"sqlite:///{db}").trials


def run_dirs(folder: Path) -> list[Path]:
    return sorted(p for p in folder.iterdir() if p.is_dir())


def test_the_preset_runs_a_three_trial_optuna_sweep(tmp_path):
    db = tmp_path / "study.db"
    done = hebbrun("-m", "experiment=tune_global_reward", *TINY, "hydra.sweeper.n_trials=3",
                   f"hydra.sweeper.storage=sqlite:///{db}", cwd=tmp_path)
    assert done.returncode == 0, done.stderr[-3000:]
    runs = run_dirs(tmp_path / "results" / "tune_global_reward")
    assert len(runs) == 3
    manifests = [json.loads((run / "manifest.json").read_text()) for run in runs]
    assert [m["status"] for m in manifests] == ["complete"] * 3
    # what the sweeper got back: three finite objectives, the runs' own
    trials = study_trials(db, "tune_global_reward")
    assert [t.state.name for t in trials] == ["COMPLETE"] * 3
    returned = sorted(t.value for t in trials)
    assert all(math.isfinite(v) for v in returned)
    assert sorted(m["objective"]["value"] for m in manifests) == pytest.approx(returned)
    # the searched keys are the preset's, inside its ranges
    for trial, run in zip(sorted(trials, key=lambda t: t.value),
                          sorted(runs, key=lambda r: json.loads(
                              (r / "manifest.json").read_text())["objective"]["value"])):
        config = yaml.safe_load((run / "config.yaml").read_text())
        assert config["agent"]["learning_rate"] == pytest.approx(
            trial.params["agent.learning_rate"])
        assert 0.1 <= config["agent"]["learning_rate"] <= 10.0
        assert 0.2 <= config["modulation"]["gain"] <= 20.0
        assert 1 <= config["modulation"]["horizon"] <= 20
    # what the report reads: the objective spec (config.yaml) and the direction (manifest)
    for run, manifest in zip(runs, manifests):
        assert yaml.safe_load((run / "config.yaml").read_text())["objective"] == \
            "final_mean_reward:mean"
        assert manifest["objective"]["spec"] == "final_mean_reward:mean"
        assert manifest["sweep"]["sweeper"] == "optuna"
        assert manifest["sweep"]["direction"] == "maximize"
    [sweep_dir] = (tmp_path / "results" / ".hydra").iterdir()
    assert {m["sweep"]["dir"] for m in manifests} == {str(sweep_dir)}
    best = yaml.safe_load((sweep_dir / "optimization_results.yaml").read_text())
    assert best["best_value"] == pytest.approx(max(returned))
    # every run ended with its summary table, the sweep with the report of all its runs
    assert done.stdout.count("next: hebbrun-report ") == 4
    assert done.stdout.rstrip().endswith(
        f"next: hebbrun-report {tmp_path / 'results' / 'tune_global_reward'}")
    assert (tmp_path / "results" / "tune_global_reward" / "tune_global_reward_best.yaml").is_file()
    # the report draws the tune figure from the sweep's run folders
    from hebbrun.report.cli import main as report

    out = tmp_path / "report"
    assert report([str(tmp_path / "results" / "tune_global_reward"), "--out", str(out)]) == 0
    table = (out / "tables" / "tune_global_reward_tune.csv").read_text().splitlines()
    assert table[0].split(",")[:4] == ["trial", "agent.learning_rate", "modulation.gain",
                                       "modulation.horizon"]
    assert len(table) == 1 + 3
    assert (out / "figures" / "tune_global_reward_tune.png").stat().st_size > 10_000
    assert "Circled: the best configuration (maximize, as the sweeper recorded" in \
        (out / "index.md").read_text()


OPTUNA_COUNTING = [*COUNTING, "repeats=2", "hydra/sweeper=optuna", "hydra/sweeper/sampler=random",
                   "hydra.sweeper.sampler.seed=0", "hydra.sweeper.n_jobs=1",
                   "hydra.sweeper.n_trials=2"]


def test_a_failed_point_is_a_failed_trial_and_the_sweep_goes_on(tmp_path):
    db = tmp_path / "study.db"
    # the sampler's seed 0 draws fail_repeat 1 (the job fails at repeat 1), then -1 (no failure)
    done = hebbrun("-m", *OPTUNA_COUNTING, "hydra.sweeper.study_name=fails",
                   "hydra.sweeper.max_failure_rate=1.0", f"hydra.sweeper.storage=sqlite:///{db}",
                   "protocol.fail_repeat=choice(-1,1)", cwd=tmp_path)
    assert done.returncode == 1, done.stderr[-3000:]
    trials = study_trials(db, "fails")
    assert [(t.params["protocol.fail_repeat"], t.state.name) for t in trials] == [
        (1, "FAIL"), (-1, "COMPLETE")]
    assert trials[0].value is None and math.isfinite(trials[1].value)
    lines = done.stderr.strip().splitlines()
    assert lines[-2] == "hebbrun: 1 of 2 sweep point(s) failed:"
    assert lines[-1].startswith("  #0 protocol.fail_repeat=1: arm 'counting_agent' repeats 0-1 "
                                "(seeds ")
    assert lines[-1].endswith(") failed: ValueError: scripted failure")


def test_optunas_default_stops_at_the_first_failed_trial_and_says_so(tmp_path):
    done = hebbrun("-m", *OPTUNA_COUNTING, "protocol.fail_repeat=choice(-1,1)", cwd=tmp_path)
    assert done.returncode == 1
    lines = done.stderr.strip().splitlines()
    assert lines[-3:-1] == ["hebbrun: 1 sweep point(s) failed:",
                            f"  #0 protocol.fail_repeat=1: {lines[-2].split(': ', 1)[1]}"]
    assert lines[-1] == ("hebbrun: error: the sweeper stopped at a failed trial (Optuna goes on "
                         "past failed trials with hydra.sweeper.max_failure_rate=1.0)")
    assert "Traceback" not in done.stderr
    assert len(run_dirs(tmp_path / "results" / "counting")) == 1  # the second never ran


def test_a_sweep_whose_every_point_fails_still_lists_them(tmp_path):
    done = hebbrun("-m", *OPTUNA_COUNTING, "hydra.sweeper.max_failure_rate=1.0",
                   "protocol.fail_repeat=choice(0,1)", cwd=tmp_path)
    assert done.returncode == 1
    lines = done.stderr.strip().splitlines()
    # Optuna stops at the end (no trial completed); the failed points are listed first
    assert lines[-4] == "hebbrun: 2 sweep point(s) failed:"
    assert lines[-1] == ("hebbrun: error: the sweeper stopped: ValueError: No trials are "
                         "completed yet.")


def test_the_objective_is_the_aggregate_over_the_complete_runs():
    rows = [{"status": "complete", "laps": 9.0}, {"status": "complete", "laps": 7.0},
            {"status": "diverged", "laps": 100.0}, {"status": "complete", "laps": None}]
    assert Objective("laps", "mean").value(rows) == 8.0
    assert Objective("laps", "min").value(rows) == 7.0
    assert math.isnan(Objective("laps", "max").value(rows[2:]))
    assert parse_objective("laps", ["laps"], "laps") == Objective("laps", "mean")
    # the aggregates are the report's statistics (the sweep optimises what the report shows)
    assert set(AGGREGATES) == set(STATISTICS)
    with pytest.raises(ConfigError, match="^objective: 'lap' is not a runs.csv column of "
                                          "protocol laps \\(did you mean 'laps'\\?\\)"):
        parse_objective("lap:mean", ["laps", "crashes"], "laps")


def test_without_the_tune_extra_the_message_says_how_to_get_it():
    from hydra.errors import MissingConfigException

    from hebbrun.engine.cli import composition_error

    err = MissingConfigException("missing", missing_cfg_file="hydra/sweeper/optuna",
                                 options=["basic"])
    assert composition_error(err) == (
        "hydra/sweeper: no option 'optuna' (options: basic) (the Optuna sweeper is the "
        "optional extra: pip install 'hebbrun[tune]')")


def test_a_resumed_study_continues_without_repeating_a_trial(tmp_path):
    """Two invocations of a 2-trial study on one storage: 4 trials, 4 distinct parameter
    sets (the sampler is reseeded from the seed and the 2 trials stored); the best trial is
    printed and written next to the run folders (hebbrun.engine.tuning)."""
    from hebbrun.engine.tuning import resumed_seed

    db = tmp_path / "study.db"
    args = ["-m", "experiment=tune_global_reward", *TINY, "hydra.sweeper.n_trials=2",
            f"hydra.sweeper.storage=sqlite:///{db}"]
    first = hebbrun(*args, cwd=tmp_path)
    assert first.returncode == 0, first.stderr[-3000:]
    second = hebbrun(*args, cwd=tmp_path)
    assert second.returncode == 0, second.stderr[-3000:]
    assert (f"hebbrun: resuming Optuna study 'tune_global_reward' (2 trial(s) stored); "
            f"sampler seed 0 -> {resumed_seed(0, 2)} so that no trial repeats") in second.stdout
    trials = study_trials(db, "tune_global_reward")
    assert [t.state.name for t in trials] == ["COMPLETE"] * 4
    params = {tuple(sorted(t.params.items())) for t in trials}
    assert len(params) == 4
    folder = tmp_path / "results" / "tune_global_reward"
    assert len(run_dirs(folder)) == 4
    best = max(trials, key=lambda t: t.value)
    record = yaml.safe_load((folder / "tune_global_reward_best.yaml").read_text())
    assert record["best_value"] == pytest.approx(best.value)
    assert record["best_params"] == pytest.approx(best.params)
    assert record["storage"] == f"sqlite:///{db}"
    config = yaml.safe_load((Path(record["run_dir"]) / "config.yaml").read_text())
    assert config["agent"]["learning_rate"] == pytest.approx(best.params["agent.learning_rate"])
    assert record["command"].startswith("hebbrun experiment=tune_global_reward repeats=1 ")
    assert f"best trial: {best.value:.6g} at " in second.stdout
    assert second.stdout.rstrip().endswith(f"next: hebbrun-report {folder}")


def test_resumed_seed_keeps_a_new_study_as_it_was():
    from hebbrun.engine.tuning import resumed_seed

    assert resumed_seed(7, 0) == 7
    seeds = {resumed_seed(7, n) for n in (1, 2, 3)} | {resumed_seed(8, 2)}
    assert len(seeds) == 4 and all(0 <= s < 2**31 for s in seeds)
