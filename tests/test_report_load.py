"""Finding, pooling and loading runs: hebbrun.load, the seed-sweep pooling, the groups of
differing configs and the per-arm resolved configs."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pandas as pd
import pytest
import yaml

import hebbrun
from hebbrun.report import configs
from hebbrun.report.load import ReportInputError, collect
from hebbrun.report.pool import group_runs

FIXTURES = Path(__file__).parent / "fixtures" / "report"
RESULTS = FIXTURES / "results"
SWEEPS = FIXTURES / "sweeps"


def test_a_seed_sweep_is_one_sample():
    inventory = collect([RESULTS / "crash_count"])
    assert [r.run_id for r in inventory.not_used] == ["20250102-000000-0000000c"]  # interrupted
    (sample,) = group_runs(inventory.runs)
    assert [r.run_id for r in sample.members] == ["20250101-000000-0000000b",
                                                  "20250101-100000-0000001b"]
    assert sample.root_seeds == [0, 1] and sample.label_keys == []
    assert sample.runs_per_arm() == {"hebbian": 5, "raahn": 6, "global_reward": 5}
    runs = sample.table("runs")
    # repeats renumbered per arm across the runs; the run's own kept
    hebbian = runs[runs["arm"] == "hebbian"]
    assert hebbian["repeat"].tolist() == [0, 1, 2, 3, 4]
    assert hebbian["source_repeat"].tolist() == [0, 1, 2, 0, 1]
    assert hebbian["root_seed"].tolist() == [0, 0, 0, 1, 1]
    episodes = sample.table("episodes")
    # episode rows follow their run's renumbering: seed 1, repeat 1 is pooled repeat 4
    last = episodes[(episodes["arm"] == "hebbian") & (episodes["repeat"] == 4)]
    assert last["run_id"].unique().tolist() == ["20250101-100000-0000001b"]
    assert last["crashes"].tolist() == [3, 1, 0]


def test_configs_that_differ_are_separate_labelled_samples():
    samples = group_runs(collect([SWEEPS / "tune_global_reward"]).runs)
    assert len(samples) == 3
    assert [s.index for s in samples] == [1, 2, 3]
    assert samples[0].label_keys == ["arms.global_reward.agent.learning_rate",
                                     "arms.global_reward.modulation.horizon"]
    assert samples[0].label == ("arms.global_reward.agent.learning_rate=0.1, "
                                "arms.global_reward.modulation.horizon=5")
    assert samples[0].root_seeds == [0, 1] and len(samples[0].members) == 2
    assert samples[2].name == "tune_global_reward-3"


def test_a_rerun_with_the_same_seed_is_not_pooled_twice(tmp_path):
    source = RESULTS / "laps_original" / "20250101-000000-0000000a"
    shutil.copytree(source, tmp_path / "laps_original" / source.name)
    shutil.copytree(source, tmp_path / "laps_original" / "20250301-000000-0000000a")
    (sample,) = group_runs(collect([tmp_path]).runs)
    assert [r.run_id for r in sample.members] == ["20250301-000000-0000000a"]
    assert [r.run_id for r in sample.superseded] == [source.name]
    assert sample.runs_per_arm() == {"hebbian": 4, "raahn": 4}


def test_pooling_ignores_the_seed_repeats_and_runner_only(tmp_path):
    source = RESULTS / "laps_original" / "20250101-000000-0000000a"
    for run_id, change in (("20250101-000000-00000001", {"seed": 7, "repeats": 9}),
                           ("20250101-000000-00000002", {"runner": {"workers": 4}, "seed": 8}),
                           ("20250101-000000-00000003", {"seed": 9})):
        run = tmp_path / "laps_original" / run_id
        shutil.copytree(source, run)
        config = yaml.safe_load((run / "config.yaml").read_text())
        config.update(change)
        if run_id.endswith("3"):
            config["env"]["sensor_length"] = 400.0
        (run / "config.yaml").write_text(yaml.safe_dump(config))
        manifest = json.loads((run / "manifest.json").read_text())
        (run / "manifest.json").write_text(json.dumps({**manifest,
                                                       "root_seed": config["seed"]}))
    samples = group_runs(collect([tmp_path]).runs)
    assert [len(s.members) for s in samples] == [2, 1]
    assert [s.label for s in samples] == ["env.sensor_length=350", "env.sensor_length=400"]


def test_arm_configs_are_resolved_like_the_runner():
    config = {"agent": {"name": "raahn", "learning_rate": 1.0, "features": 5},
              "modulation": {"name": "wall_avoidance"},
              "env": {"name": "car_track", "controls": 1, "sensor_length": 350.0},
              "arms": {"a": {"agent": {"learning_rate": 0.5}},          # merged: same agent
                       "b": {"agent": {"name": "hebbian", "learning_rate": 2.0}},  # replaced
                       "c": {"env": {"dead_sensors": [4, 6]}}}}
    arms = configs.arm_configs(config)
    assert arms["a"]["agent"] == {"name": "raahn", "learning_rate": 0.5, "features": 5}
    assert arms["b"]["agent"] == {"name": "hebbian", "learning_rate": 2.0}
    assert arms["c"]["env"]["dead_sensors"] == [4, 6] and arms["c"]["env"]["controls"] == 1
    flat = configs.flat_arm_configs(config)
    assert flat["c"]["env.dead_sensors"] == (4, 6) and "arms.c.env.dead_sensors" not in flat["c"]
    only = configs.arm_configs({"agent": {"name": "hebbian"}})
    assert list(only) == ["hebbian"]


def test_load_runs_is_one_tidy_frame():
    frame = hebbrun.load(RESULTS / "crash_count")
    assert list(frame.columns[:8]) == ["run_id", "experiment", "arm", "repeat", "seed",
                                       "status", "root_seed", "run_status"]
    assert len(frame) == 10 + 6  # two complete runs; the running one has no CSVs
    assert set(frame["run_id"]) == {"20250101-000000-0000000b", "20250101-100000-0000001b"}
    assert (frame["run_status"] == "complete").all()
    assert frame["status"].value_counts().to_dict() == {"complete": 15, "diverged": 1}
    # the arm's resolved config: global_reward drives with controls 2, the others with 1
    controls = frame.groupby("arm")["env.controls"].first().to_dict()
    assert controls == {"global_reward": 2, "hebbian": 1, "raahn": 1}
    assert frame.groupby("arm")["agent.name"].first()["raahn"] == "raahn"
    assert (frame["protocol.max_episodes"] == 50).all()
    # a sweep is one groupby away
    per_seed = frame.groupby(["agent.name", "root_seed"])["final_laps"].mean()
    assert per_seed[("global_reward", 0)] == pytest.approx(9.76)


def test_load_episodes_joins_seed_and_status_and_spans_experiments():
    episodes = hebbrun.load(FIXTURES, table="episodes")
    assert set(episodes["experiment"]) >= {"crash_count", "laps_original", "sensor_degradation",
                                           "tune_global_reward", "ppo_angle_sweep"}
    crash = episodes[episodes["experiment"] == "crash_count"]
    diverged = crash[crash["status"] == "diverged"]
    assert diverged["arm"].unique().tolist() == ["raahn"] and len(diverged) == 1
    assert crash["seed"].notna().all()
    degraded = episodes[episodes["arm"] == "raahn_dead5"]
    assert degraded["env.dead_sensors"].iloc[0] == (5,)
    assert degraded["env.sensor_length"].iloc[0] == 350.0
    rates = episodes[episodes["experiment"] == "tune_global_reward"].groupby(
        "agent.learning_rate")["run_id"].nunique()
    assert rates.to_dict() == {0.1: 2, 0.5: 1, 1.0: 1}


def test_load_checkpoints_and_bad_arguments(tmp_path):
    checkpoints = hebbrun.load(RESULTS, table="checkpoints")
    assert set(checkpoints["experiment"]) == {"ppo_angle_sweep"}
    assert {"eval_accuracy", "env.theta0", "protocol.checkpoints"} <= set(checkpoints.columns)
    assert checkpoints["env.theta0"].tolist()[:2] == [0.05, 0.05]
    with pytest.raises(ValueError, match="table 'laps'"):
        hebbrun.load(RESULTS, table="laps")
    with pytest.raises(ReportInputError, match="does not exist"):
        hebbrun.load(tmp_path / "missing")
    empty = hebbrun.load(FIXTURES / "partial")  # runs, but none complete
    assert isinstance(empty, pd.DataFrame) and empty.empty
    assert list(empty.columns) == ["run_id", "experiment", "arm", "repeat", "seed", "status",
                                   "root_seed", "run_status"]


def test_the_report_shows_the_status_hebbrun_lock_decides(tmp_path):
    """A manifest that says running is shown running only while a process holds the run;
    once that process is gone (killed) the report says interrupted
    (hebbrun.engine.lock.run_status)."""
    import fcntl
    import os

    from hebbrun.report.load import read_run

    run = tmp_path / "crash_count" / "20250102-000000-0000000c"
    shutil.copytree(RESULTS / "crash_count" / "20250102-000000-0000000c", run)
    assert read_run(run).status == "interrupted"  # no process holds it
    fd = os.open(run / ".lock", os.O_RDWR | os.O_CREAT, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)  # as the running process does
        assert read_run(run).status == "running"
        assert [r.status for r in collect([tmp_path]).not_used] == ["running"]
    finally:
        os.close(fd)
    assert read_run(run).status == "interrupted"
