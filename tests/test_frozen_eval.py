"""Frozen-policy evaluation of the car protocols (protocol.eval_every / eval_ticks): the
checkpoint schedule, the frozen copy never learning, the CSV schema, ticks_to_frozen_success,
the one-line refusals, batch-size and resume identity."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from hebbrun.engine.cli import CONFIG_DIR, run_config
from hebbrun.protocols.frozen_eval import (
    checkpoint_due,
    checkpoints_in,
    frozen_keys,
    ticks_to_frozen_success,
)

ROOT = Path(__file__).resolve().parent.parent
PLUGIN_CONF = ROOT / "tests" / "plugins" / "conf"

TINY_CRASH_COUNT = ["experiment=crash_count", "repeats=3", "protocol.min_ticks=40",
                    "protocol.success_ticks=120", "protocol.max_episodes=3"]
FROZEN = ["protocol.eval_every=50", "protocol.eval_ticks=30"]
CSVS = ("episodes.csv", "runs.csv", "frozen_eval.csv")


def compose_cfg(overrides: list[str]):
    with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
        return compose(config_name="config", overrides=overrides)


def run(tmp_path: Path, overrides: list[str]) -> Path:
    cfg = compose_cfg([*overrides, f"runner.results_dir={tmp_path}", "runner.progress=false"])
    return run_config(cfg)


def csv_bytes(run_dir: Path, names=CSVS) -> dict[str, bytes]:
    return {name: (run_dir / name).read_bytes() for name in names if (run_dir / name).exists()}


# --------------------------------------------------------------------------- pure rules

def test_checkpoints_are_the_multiples_of_eval_every_of_running_seeds():
    run_ticks = np.array([0, 2500, 2501, 5000, 7500])
    running = np.array([True, True, True, False, True])
    assert checkpoint_due(run_ticks, running, 2500).tolist() == [True, True, False, False, True]
    # a run of 10,000 ticks: 0, 2,500, 5,000, 7,500, 10,000
    assert checkpoints_in(10_000, 2500) == 5 and checkpoints_in(9_999, 2500) == 4
    assert checkpoints_in(10_000, 0) == 0


def test_ticks_to_frozen_success_is_the_first_crash_free_checkpoint():
    rows = [{"learn_tick": 0, "crashes": 3}, {"learn_tick": 2500, "crashes": 1},
            {"learn_tick": 5000, "crashes": 0}, {"learn_tick": 7500, "crashes": 2},
            {"learn_tick": 10000, "crashes": 0}]
    assert ticks_to_frozen_success(rows) == 5000
    assert ticks_to_frozen_success([{"learn_tick": 0, "crashes": 0}]) == 0
    # censored: never crash-free within the run
    assert ticks_to_frozen_success(rows[:2]) is None
    assert ticks_to_frozen_success([]) is None


def test_frozen_keys_depend_only_on_the_seeds_own_key():
    keys = np.array([1, 2, 3], dtype=np.uint64)
    assert frozen_keys(keys)[1] == frozen_keys(keys[1:2])[0]
    assert not np.isin(frozen_keys(keys), keys).any()


# --------------------------------------------------------------------------- runs

def test_the_schedule_of_a_convergence_run(tmp_path):
    run_dir = run(tmp_path, ["experiment=convergence", "repeats=2", "protocol.episodes=2",
                             "protocol.ticks_per_episode=5", "protocol.eval_every=3",
                             "protocol.eval_ticks=4"])
    frozen = pd.read_csv(run_dir / "frozen_eval.csv")
    for _, rows in frozen.groupby(["arm", "repeat"]):
        assert rows.learn_tick.tolist() == [0, 3, 6, 9]  # run of 10 ticks
    # each drive lasts eval_ticks: blocked_share is a multiple of 1/4
    assert np.allclose(frozen.blocked_share * 4, np.round(frozen.blocked_share * 4))


def test_crash_count_csvs_schema_and_first_crash_free_drive(tmp_path):
    run_dir = run(tmp_path, [*TINY_CRASH_COUNT, *FROZEN])
    frozen = pd.read_csv(run_dir / "frozen_eval.csv")
    assert list(frozen.columns) == ["arm", "repeat", "learn_tick", "laps", "crashes",
                                    "blocked_share"]
    assert frozen.learn_tick.dtype.kind == "i" and frozen.crashes.dtype.kind == "i"
    assert (frozen.laps >= 0).all() and frozen.blocked_share.between(0, 1).all()
    runs = pd.read_csv(run_dir / "runs.csv")
    assert list(runs.columns)[-1] == "ticks_to_frozen_success"
    episodes = pd.read_csv(run_dir / "episodes.csv")
    for _, run_row in runs.iterrows():
        arm, repeat = run_row["arm"], run_row["repeat"]
        mine = frozen[(frozen.arm == arm) & (frozen.repeat == repeat)]
        ticks = int(episodes[(episodes.arm == arm) & (episodes.repeat == repeat)].ticks.sum())
        # every multiple of 50 up to the run's ticks, from 0
        assert mine.learn_tick.tolist() == list(range(0, ticks + 1, 50))
        clean = mine[mine.crashes == 0]
        expected = clean.learn_tick.iloc[0] if len(clean) else None
        got = run_row["ticks_to_frozen_success"]
        assert (pd.isna(got) and expected is None) or got == expected
    manifest = json.loads((run_dir / "manifest.json").read_text())
    assert manifest["contract"]["tables"]["frozen_eval"] == {
        "learn_tick": "int", "laps": "float", "crashes": "int", "blocked_share": "float"}
    assert manifest["contract"]["runs"]["ticks_to_frozen_success"] == "int"
    timings = pd.read_csv(run_dir / "timings.csv")
    frozen_rows = timings[timings.stage == "frozen_eval"].set_index(["arm", "repeat"])
    assert len(frozen_rows) == len(runs)
    drives = frozen.groupby(["arm", "repeat"]).size()
    assert (frozen_rows.steps == drives.reindex(frozen_rows.index) * 30).all()
    # the report reads the run: the CSVs checked against the contract and the parts
    from hebbrun.report.load import read_run

    data = read_run(run_dir)
    assert not data.edited and "frozen_eval" in data.contract.tables


@pytest.mark.parametrize("env", [[], ["env.sensor_noise=0.05"]], ids=["clean", "sensor_noise"])
def test_the_learning_run_is_byte_identical_with_evaluation_on_or_off(tmp_path, env):
    off = run(tmp_path, [*TINY_CRASH_COUNT, *env])
    on = run(tmp_path, [*TINY_CRASH_COUNT, *env, *FROZEN])
    assert (off / "episodes.csv").read_bytes() == (on / "episodes.csv").read_bytes()
    runs_on = pd.read_csv(on / "runs.csv").drop(columns="ticks_to_frozen_success")
    pd.testing.assert_frame_equal(pd.read_csv(off / "runs.csv"), runs_on)
    assert not (off / "frozen_eval.csv").exists()
    for name in ("hebbian_r0_agent.npz", "raahn_r1_agent.npz"):  # the final learned states
        assert (off / "artifacts" / name).read_bytes() == (on / "artifacts" / name).read_bytes()


TINY_PPO = ["agent=ppo_car", "modulation=none", "protocol=crash_count", "env.track=raahn",
            "repeats=3", "protocol.min_ticks=40", "protocol.success_ticks=120",
            "protocol.max_episodes=3", "protocol.crash_penalty=100"]


@pytest.mark.parametrize("overrides", [TINY_CRASH_COUNT, TINY_PPO], ids=["hebbian", "ppo"])
def test_batch_size_leaves_the_frozen_drives_unchanged(tmp_path, overrides):
    together = csv_bytes(run(tmp_path, [*overrides, *FROZEN]))
    assert csv_bytes(run(tmp_path, [*overrides, *FROZEN, "runner.batch_size=1"])) == together
    assert len(together) == 3


def test_a_killed_run_resumes_to_the_same_csvs(tmp_path):
    reference = csv_bytes(run(tmp_path, [*TINY_CRASH_COUNT, *FROZEN]))
    run_dir = run(tmp_path, [*TINY_CRASH_COUNT, *FROZEN])
    # a run killed after some repeats: their parts and the CSVs gone, the manifest running
    for part in ("raahn/r00001.json", "global_reward/r00002.json"):
        (run_dir / ".parts" / part).unlink()
    for name in CSVS:
        (run_dir / name).unlink()
    manifest = json.loads((run_dir / "manifest.json").read_text())
    manifest["status"] = "running"
    (run_dir / "manifest.json").write_text(json.dumps(manifest))
    run_config(OmegaConf.create({"runner": {"resume": str(run_dir), "progress": False}}))
    assert csv_bytes(run_dir) == reference


def test_laps_with_segments_and_evaluation(tmp_path):
    run_dir = run(tmp_path, ["experiment=laps_original", "repeats=2", "protocol.ticks=120",
                             "protocol.segment_ticks=60", "protocol.eval_every=60",
                             "protocol.eval_ticks=20"])
    frozen = pd.read_csv(run_dir / "frozen_eval.csv")
    assert frozen.groupby(["arm", "repeat"]).learn_tick.apply(list).map(tuple).unique().tolist() \
        == [(0, 60, 120)]


# --------------------------------------------------------------------------- the learners

def _session(agent: str, modulation: str, controls: int = 1, batch: int = 2):
    from hebbrun.core.config import validate_node
    from hebbrun.core.rng import BatchRNG
    from hebbrun.protocols.base import Arm, Job
    from hebbrun.protocols.car_session import CarSession

    cfg = compose_cfg([f"agent={agent}", f"modulation={modulation}", "env.track=cross",
                       f"env.controls={controls}", "protocol=crash_count",
                       "protocol.eval_every=5", "protocol.eval_ticks=7"])
    env = validate_node("env", cfg.env)
    arm = Arm(agent, 0, env, validate_node("agent", cfg.agent),
              validate_node("modulation", cfg.modulation))
    protocol = validate_node("protocol", cfg.protocol)
    seeds = np.random.SeedSequence(3).spawn(batch)
    jobs = [Job(arm, i, seed) for i, seed in enumerate(seeds)]
    rng = BatchRNG(np.array([s.generate_state(1, np.uint64)[0] for s in seeds]))
    return CarSession(arm, jobs, rng, protocol)


@pytest.mark.parametrize("agent,modulation,controls", [
    ("hebbian", "wall_avoidance", 1), ("raahn", "wall_avoidance", 1),
    ("global_reward", "global_reward", 2), ("ppo_car", "none", 1), ("sac_car", "none", 1),
    ("ppo_car_sb3", "none", 1), ("sac_car_sb3", "none", 1),
])
def test_a_frozen_drive_changes_nothing_of_the_learner(agent, modulation, controls):
    session = _session(agent, modulation, controls)
    learning = np.ones(2, dtype=bool)
    for _ in range(3):
        session.tick(learning)
    state = {k: np.array(v, copy=True) for k, v in session.learner.state_dict().items()}
    counter = session.learner.rng.counter if hasattr(session.learner, "rng") else None
    observations = np.array(session.sim.activations, copy=True)
    snapshot = session.learner.frozen_policy()
    before = np.array(snapshot(observations), copy=True)
    session.frozen.drive(np.ones(2, dtype=bool), session.run_ticks)
    after = session.learner.state_dict()
    assert set(after) == set(state)
    for key, value in state.items():
        np.testing.assert_array_equal(after[key], value, err_msg=key)
    if counter is not None:
        assert session.learner.rng.counter == counter
    # the snapshot is frozen: learning on does not move it
    for _ in range(6):
        session.tick(learning)
    np.testing.assert_array_equal(snapshot(observations), before)
    assert before.shape == (2, controls)
    # a seed's actions depend only on its own row
    other = observations.copy()
    other[1] = 0.5
    np.testing.assert_array_equal(snapshot(other)[0], before[0])
    # checkpoints at run ticks 0 and 5, then the drive called by hand above (at 3)
    assert [row["learn_tick"] for row in session.frozen.rows[0]] == [0, 3, 5]


def test_the_hebbian_frozen_policy_is_the_noise_free_network():
    from hebbrun.agents.networks import LOGISTIC, propagate_frozen

    session = _session("raahn", "wall_avoidance")
    learner = session.learner
    observations = np.random.default_rng(0).uniform(0, 1, (2, 11))
    actions = learner.frozen_policy()(observations)
    for b in range(2):
        layers = [learner.encoder[b], learner.output[b]]
        expected = propagate_frozen(layers, [LOGISTIC, LOGISTIC], observations[b:b + 1])
        np.testing.assert_array_equal(actions[b], expected[0])


# --------------------------------------------------------------------------- refusals

REFUSALS = [
    ("negative", ["protocol.eval_every=-1"], "protocol.eval_every: must be >= 0, got -1"),
    ("float", ["protocol.eval_every=2.5"], "protocol.eval_every: must be an integer, got 2.5"),
    ("zero-ticks", ["protocol.eval_every=10", "protocol.eval_ticks=0"],
     "protocol.eval_ticks: must be >= 1, got 0"),
    ("no-frozen-policy", ["-cd", str(PLUGIN_CONF), "agent=wall_follower", "env.track=cross",
                          "protocol.eval_every=10"],
     "arms.wall_follower.agent: agent 'wall_follower' has no frozen policy "
     "(Learner.frozen_policy) to evaluate; set protocol.eval_every=0"),
]


def run_cases(folder: Path, cases: list[dict]) -> list[dict]:
    """Run CLI cases (args, cwd) one after the other in one process (tests/cli_harness.py,
    with the wall_follower plugin registered); their exit codes and stderr in order."""
    (folder / "cases.json").write_text(json.dumps(cases))
    env = {**os.environ, "HEBBRUN_PLUGINS": "plugins.wall_follower",
           "PYTHONPATH": os.pathsep.join([str(ROOT / "tests"), os.environ.get("PYTHONPATH", "")])}
    done = subprocess.run([sys.executable, str(ROOT / "tests" / "cli_harness.py"),
                           str(folder / "cases.json")], capture_output=True, text=True,
                          timeout=600, cwd=folder, env=env)
    assert done.returncode == 0, done.stderr[-3000:]
    return json.loads(done.stdout)


@pytest.fixture(scope="module")
def refusals(tmp_path_factory) -> dict[str, dict]:
    root = tmp_path_factory.mktemp("frozen_refusals")
    cases = []
    for case_id, args, _ in REFUSALS:
        (root / case_id).mkdir()
        base = [] if args[0] == "-cd" else ["experiment=crash_count"]
        cases.append({"args": [*base, *args, "runner.progress=false"],
                      "cwd": str(root / case_id)})
    return {case_id: {**outcome, "cwd": root / case_id}
            for (case_id, _, _), outcome in zip(REFUSALS, run_cases(root, cases))}


@pytest.mark.parametrize("case_id,expected", [(c[0], c[2]) for c in REFUSALS],
                         ids=[c[0] for c in REFUSALS])
def test_bad_frozen_options_are_one_line_exit_2_and_create_nothing(refusals, case_id,
                                                                   expected):
    outcome = refusals[case_id]
    assert outcome["code"] == 2, outcome
    lines = outcome["stderr"].strip().splitlines()
    assert len(lines) == 1, outcome["stderr"]
    assert lines[0] == "hebbrun: error: " + expected
    assert list(outcome["cwd"].iterdir()) == []


def test_evaluate_frozen_refuses_a_saved_agent_without_a_frozen_policy(tmp_path):
    """protocol.frozen on a track drives each saved agent's frozen policy: a saved plugin
    agent without one is refused before anything is created, with the setting to change."""
    trained, evaluate = tmp_path / "trained", tmp_path / "evaluate"
    trained.mkdir()
    evaluate.mkdir()
    plugin = ["-cd", str(PLUGIN_CONF), "runner.progress=false", "repeats=1"]
    cases = [{"args": [*plugin, "agent=wall_follower", "env.track=cross", "protocol=laps",
                       "protocol.ticks=50"], "cwd": str(trained)},
             {"args": [*plugin, "protocol=evaluate", "protocol.frozen=true",
                       f"protocol.agents={trained / 'results' / 'laps'}"], "cwd": str(evaluate)}]
    train, refused = run_cases(tmp_path, cases)
    assert train["code"] == 0, train["stderr"][-2000:]
    assert refused["code"] == 2, refused
    assert refused["stderr"].strip().splitlines() == [
        "hebbrun: error: protocol.frozen: agent 'wall_follower' of the trained arm "
        "'wall_follower' has no frozen policy (Learner.frozen_policy); set protocol.frozen=false"]
    assert list(evaluate.iterdir()) == []


# --------------------------------------------------------------------------- progress

def _bars(overrides: list[str]):
    from hebbrun.engine.experiment import build_experiment
    from hebbrun.engine.progress import CountingBar
    from hebbrun.protocols.base import Job

    experiment = build_experiment(compose_cfg(overrides))
    arm = experiment.arms[0]
    jobs = [Job(arm, r, np.random.SeedSequence([5, r])) for r in range(2)]
    bars = []

    def progress(iterable=None, **kwargs):
        bars.append(CountingBar(iterable, **kwargs))
        return bars[-1]

    results = list(experiment.protocol.run(arm, jobs, progress))
    return bars, results


def test_frozen_drives_count_in_the_progress_bar():
    # convergence: 10 run ticks + 4 checkpoints (0, 3, 6, 9) x 4 frozen ticks (batch ticks)
    [bar], _ = _bars(["experiment=convergence", "protocol.episodes=2",
                      "protocol.ticks_per_episode=5", "protocol.eval_every=3",
                      "protocol.eval_ticks=4"])
    assert (bar.total, bar.n) == (10 + 4 * 4, 10 + 4 * 4)
    # laps: 12 run ticks + checkpoints 0, 5, 10 of 3 ticks
    [bar], _ = _bars(["experiment=laps_original", "protocol.ticks=12", "protocol.eval_every=5",
                      "protocol.eval_ticks=3"])
    assert (bar.total, bar.n) == (12 + 3 * 3, 12 + 3 * 3)
    # crash_count: per seed, episodes and frozen drives (at most 3 x 120 / 50 + 1 = 8)
    [bar], results = _bars([*TINY_CRASH_COUNT, *FROZEN])
    assert bar.total == 2 * (3 + 8) and bar.n == bar.total
    assert "frozen drives" in bar.desc
    assert sum(len(r.tables["frozen_eval"]) for r in results) <= bar.total


# --------------------------------------------------------------------------- report

def test_the_report_draws_the_frozen_learning_curves(tmp_path):
    from hebbrun.core.published import DEFAULT_SUITES_DIR, References, load_suites
    from hebbrun.report.build import protocol_report
    from hebbrun.report.context import context_for
    from hebbrun.report.load import collect
    from hebbrun.report.pool import group_runs

    run_dir = run(tmp_path, [*TINY_CRASH_COUNT, *FROZEN])
    (sample,) = group_runs(collect([run_dir.parent]).runs)
    ctx = context_for(sample, References(load_suites(DEFAULT_SUITES_DIR)))
    figures = {e.name: e for e in protocol_report(sample.protocol).figures(sample, ctx)}
    assert "fig5-2_crashes" in figures  # the protocol's own figures stay
    entry = figures["frozen_eval_curves"]
    assert "wall time is not on this axis" in entry.caption
    laps_ax, crashes_ax, runs_ax = entry.figure.axes
    assert "run ticks" in runs_ax.get_xlabel()
    frozen = pd.read_csv(run_dir / "frozen_eval.csv")
    hebbian = frozen[frozen.arm == "hebbian"]
    median = hebbian.groupby("learn_tick").crashes.median()
    [line] = [line for line in crashes_ax.get_lines() if line.get_label().startswith("hebbian")]
    np.testing.assert_array_equal(line.get_xdata(), median.index.to_numpy(float))
    np.testing.assert_array_equal(line.get_ydata(), median.to_numpy(float))
    for collection in crashes_ax.collections:  # the bands: never below 0 crashes
        for path in collection.get_paths():
            assert (path.vertices[:, 1] >= 0).all()
    # a run without evaluation has no such figure
    off = run(tmp_path / "off", TINY_CRASH_COUNT)
    (plain,) = group_runs(collect([off.parent]).runs)
    names = [e.name for e in protocol_report(plain.protocol).figures(plain, ctx)]
    assert "frozen_eval_curves" not in names
