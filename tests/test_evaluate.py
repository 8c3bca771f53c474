"""Saved agents and the evaluate protocol: every run saves each repeat's final learner state
(recorded in the manifest); evaluate drives them with learning off on another track or start
pair, records the files as inputs, and refuses agents that do not fit with one line."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hydra import compose, initialize_config_dir

from hebbrun.core.config import ConfigError
from hebbrun.engine.cli import CONFIG_DIR, run_config

TINY_CAR = ["experiment=versus_car", "env.track=cross", "repeats=2", "protocol.min_ticks=20",
            "protocol.success_ticks=60", "protocol.max_episodes=2", "arms.ppo.agent.n_steps=32",
            "arms.ppo.agent.batch_size=16", "arms.ppo.agent.n_epochs=1",
            "arms.ppo.agent.net_arch_pi=[8]", "arms.ppo.agent.net_arch_vf=[8]",
            "arms.ppo_linear.agent.n_steps=32", "arms.ppo_linear.agent.batch_size=16",
            "arms.ppo_linear.agent.n_epochs=1", "arms.ppo_linear.agent.net_arch_vf=[8]",
            "arms.sac.agent.learning_starts=20", "arms.sac.agent.net_arch=[8]",
            "arms.raahn_feeler.agent.buffer_capacity=20",
            "arms.global_reward.agent.buffer_capacity=20",
            "arms.global_reward_steering.agent.buffer_capacity=20"]
#: versus_car's arms, in its order
ARMS = ["hebbian_feeler", "raahn_feeler", "global_reward", "global_reward_steering", "ppo",
        "ppo_linear", "sac"]


def compose_cfg(overrides: list[str]):
    with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
        return compose(config_name="config", overrides=overrides)


def run(results: Path, overrides: list[str]) -> Path:
    run_dir = run_config(compose_cfg([*overrides, f"runner.results_dir={results}",
                                      "runner.progress=false"]))
    assert run_dir is not None
    return run_dir


@pytest.fixture(scope="module")
def trained(tmp_path_factory) -> Path:
    """A tiny versus_car run of every arm (ARMS) on cross."""
    return run(tmp_path_factory.mktemp("trained") / "results", TINY_CAR)


def test_every_repeat_saves_its_final_learner_state_in_the_manifest(trained):
    manifest = json.loads((trained / "manifest.json").read_text())
    assert list(manifest["agents"]) == ARMS
    for arm, saved in manifest["agents"].items():
        assert sorted(saved) == ["0", "1"]
        for repeat, entry in saved.items():
            assert entry["file"] == f"artifacts/{arm}_r{repeat}_agent.npz"  # arrays, PPO too
            assert hashlib.sha256((trained / entry["file"]).read_bytes()).hexdigest() == \
                entry["sha256"]
    with np.load(trained / "artifacts" / "raahn_feeler_r1_agent.npz") as state:
        assert {"output", "encoder", "buffer_experiences", "diverged"} <= set(state.files)
        assert state["output"].shape == (1, 5)


TRAINED_ARMS = ARMS
PLACES = ["raahn", "cross", "oval", "clover"]


def test_evaluate_drives_every_saved_agent_on_other_tracks(trained, tmp_path):
    """One arm per (trained arm, place), ``<trained arm>@<place>``; its repeats are the
    saved agents (repeat r drives the agent repeat r saved, once): one runs.csv row each,
    never pooling trained arms; a car run has no pendulum column."""
    results = trained.parent.parent  # results/versus_car/<run>: the default is the newest
    overrides = ["experiment=versus_generalise", "protocol.ticks=80",
                 f"runner.results_dir={results}"]
    run_dir = run_config(compose_cfg([*overrides, "runner.progress=false"]))
    runs = pd.read_csv(run_dir / "runs.csv")
    arms = [f"{arm}@{place}" for place in PLACES for arm in TRAINED_ARMS]
    assert runs.arm.unique().tolist() == arms
    # the default repeats=10: all 2 saved agents
    assert runs.repeat.tolist() == [0, 1] * len(PLACES) * len(ARMS)
    assert (runs.trained_repeat == runs.repeat).all()
    assert runs.trained_arm.tolist() == [arm for _ in PLACES for arm in TRAINED_ARMS
                                         for _ in range(2)]
    assert runs.place.tolist() == [place for place in PLACES for _ in range(2 * len(ARMS))]
    assert (runs.trained_env == "cross").all() and (runs.env == runs.place).all()
    assert (runs.trained_root_seed == 0).all()
    assert (runs.steps == 80).all() and runs.laps.ge(0).all()
    assert runs.columns.tolist() == [
        "arm", "repeat", "seed", "status", "place", "trained_arm", "trained_repeat",
        "trained_root_seed", "agent", "trained_env", "env", "steps", "laps", "crashes",
        "blocked_ticks"]  # no balanced share or return on the car
    episodes = pd.read_csv(run_dir / "episodes.csv")
    assert episodes.columns.tolist() == ["arm", "repeat", "episode", "steps", "laps",
                                         "crashes", "blocked_ticks"]
    np.testing.assert_allclose(episodes.laps, runs.laps)
    manifest = json.loads((run_dir / "manifest.json").read_text())
    contract = manifest["contract"]
    assert contract["headline"] == ["laps", "crashes"]
    assert contract["ranges"] == {"laps": [0.0, None]}
    # the trained run's config and every agent file are inputs (path and sha256)
    inputs = manifest["inputs"]["raahn_feeler@oval"]
    assert inputs["protocol.agents.config"]["path"] == str(trained / "config.yaml")
    assert inputs["protocol.agents.ppo.r1"]["path"] == str(trained / "artifacts" /
                                                           "ppo_r1_agent.npz")
    assert len([key for key in inputs if key.startswith("protocol.agents.")]) == 1 + 2 * len(ARMS)
    # the end-of-run summary: per trained arm and place, n = its saved agents
    from hebbrun.engine.summary import run_summary

    summary = run_summary(run_dir, contract["headline"], contract["binary"]).splitlines()
    assert summary[0].startswith(
        f"versus_generalise {run_dir.name}: {4 * len(ARMS)} arm(s) x 2 repeat(s)")
    rows = [line.split() for line in summary if line.startswith("ppo@oval ")]
    mean = runs[runs.arm == "ppo@oval"].laps.mean()
    assert [row[:3] for row in rows] == [["ppo@oval", "laps", f"{mean:.3f}"],
                                         ["ppo@oval", "crashes", rows[1][2]]]
    assert all(row[-1] == "2" for row in rows)
    assert not any("balanced_share" in line for line in summary)
    # same seed, same numbers
    again = run_config(compose_cfg([*overrides, "runner.progress=false"]))
    for name in ("episodes.csv", "runs.csv"):
        assert (again / name).read_text() == (run_dir / name).read_text()
    # repeats=1: the first saved agent of each trained arm only
    first = run_config(compose_cfg([*overrides, "runner.progress=false", "repeats=1",
                                    "protocol.arms=[raahn_feeler]"]))
    first_runs = pd.read_csv(first / "runs.csv")
    assert first_runs.arm.tolist() == [f"raahn_feeler@{place}" for place in PLACES]
    assert (first_runs.trained_repeat == 0).all()
    np.testing.assert_allclose(first_runs.laps, runs[(runs.trained_arm == "raahn_feeler")
                                                     & (runs.repeat == 0)].laps)


def refused(tmp_path: Path, overrides: list[str]) -> str:
    results = tmp_path / "eval"
    with pytest.raises(ConfigError) as caught:
        run_config(compose_cfg([*overrides, f"runner.results_dir={results}",
                                "runner.progress=false"]))
    assert not results.exists()
    message = str(caught.value)
    assert "\n" not in message
    return message


def test_an_agent_that_does_not_fit_the_env_is_refused_in_one_line(trained, tmp_path):
    base = ["protocol=evaluate", f"protocol.agents={trained}", "repeats=1"]
    assert refused(tmp_path, [*base, "protocol.env_keys=[track,controls]", "env.controls=1"]) == (
        "protocol.agents: saved arm 'global_reward' cannot drive arms.raahn.env: agent.name: "
        "agent 'global_reward' steers and accelerates (2 outputs) and needs env.controls=2; "
        "env 'car_track' has controls=1")
    assert refused(tmp_path, [*base, "protocol.env_keys=[track,controls]", "env.controls=2",
                              "protocol.arms=[ppo]"]) == (
        "protocol.agents: saved arm 'ppo' was trained on env 'car_track' with 1 continuous "
        "control(s) (env.controls=1); arms.raahn.env 'car_track' takes 2 continuous "
        "control(s) (env.controls=2)")
    assert refused(tmp_path, [*base, "env=double_pendulum"]) == (
        "protocol.agents: saved arm 'hebbian_feeler' was trained on env 'car_track' with 1 "
        "continuous "
        "control(s) (env.controls=1); arms.raahn.env 'double_pendulum' takes one discrete "
        "action of 2")


def test_missing_incomplete_or_altered_runs_are_refused(trained, tmp_path):
    assert refused(tmp_path, ["protocol=evaluate"]).startswith(
        "protocol.agents: missing: the run whose saved agents to evaluate")
    assert refused(tmp_path, ["protocol=evaluate", f"protocol.agents={tmp_path / 'none'}"]) == (
        f"protocol.agents: {tmp_path / 'none'} is not a folder")
    assert "holds no complete run with saved agents" in refused(
        tmp_path, ["protocol=evaluate", f"protocol.agents={tmp_path}"])
    assert refused(tmp_path, ["protocol=evaluate", f"protocol.agents={trained}",
                              "protocol.arms=[sarsa]"]) == (
        f"protocol.arms: no saved agents of arm sarsa in {trained} (saved: {', '.join(ARMS)})")
    copy = tmp_path / "copy"
    copy.mkdir()
    for name in ("manifest.json", "config.yaml"):
        (copy / name).write_bytes((trained / name).read_bytes())
    (copy / "artifacts").mkdir()
    for path in (trained / "artifacts").glob("*_agent.*"):
        (copy / "artifacts" / path.name).write_bytes(path.read_bytes())
    (copy / "artifacts" / "raahn_feeler_r0_agent.npz").write_bytes(b"not an agent")
    assert refused(tmp_path, ["protocol=evaluate", f"protocol.agents={copy}"]).startswith(
        f"protocol.agents: {copy / 'artifacts' / 'raahn_feeler_r0_agent.npz'} changed since the "
        "run saved it (sha256 ")
    manifest = json.loads((copy / "manifest.json").read_text())
    (copy / "manifest.json").write_text(json.dumps({**manifest, "status": "failed"}))
    assert refused(tmp_path, ["protocol=evaluate", f"protocol.agents={copy}"]) == (
        f"protocol.agents: {copy} is not complete (status 'failed'); evaluate a finished run")


def test_pendulum_agents_are_evaluated_on_another_start_pair(tmp_path):
    trained = run(tmp_path / "results", [
        "env=double_pendulum", "protocol=angle_sweep", "agent=hebbian", "modulation=episodic",
        "modulation.perfect_steps=500", "protocol.max_episodes=10", "protocol.checkpoints=[5]",
        "protocol.eval_episodes=3", "repeats=2", "env.theta0=0.05", "env.phi0=0.05"])
    run_dir = run(tmp_path / "results", ["protocol=evaluate", f"protocol.agents={trained}",
                                         "env=double_pendulum", "env.theta0=0.1", "env.phi0=0.0",
                                         "protocol.episodes=4"])
    runs = pd.read_csv(run_dir / "runs.csv")
    # the one place arm is named after the top-level agent (raahn, unused: only its env counts)
    assert runs.arm.tolist() == ["hebbian@raahn"] * 2 and (runs.place == "raahn").all()
    assert runs.trained_env.tolist() == ["theta0=0.05 phi0=0.05"] * 2
    assert runs.env.tolist() == ["theta0=0.10 phi0=0.00"] * 2
    assert (runs.episodes == 4).all() and runs.balanced_share.between(0, 1).all()
    assert "laps" not in runs.columns
    # a return is at most the horizon x 1 (reward 1 per balanced step): the declared range
    contract = json.loads((run_dir / "manifest.json").read_text())["contract"]
    horizon = int(compose_cfg(["env=double_pendulum"]).env.horizon)
    assert contract["ranges"]["mean_return"] == [0.0, float(horizon)]
    assert runs.mean_return.between(0, horizon).all()


def test_a_resume_cannot_mix_saved_agents(trained, tmp_path):
    """protocol.agents=<experiment folder> names its newest complete run; if a newer one
    appears before a resume, the resume is refused (the recorded inputs differ)."""
    import shutil

    experiment = tmp_path / "results" / "versus_car"
    shutil.copytree(trained, experiment / trained.name)
    results = tmp_path / "eval"
    run_dir = run(results, ["protocol=evaluate", f"protocol.agents={experiment}", "repeats=1",
                            "protocol.ticks=30", "protocol.arms=[hebbian_feeler]"])
    manifest = json.loads((run_dir / "manifest.json").read_text())
    (run_dir / "manifest.json").write_text(json.dumps({**manifest, "status": "interrupted"}))
    shutil.copytree(trained, experiment / "29991231-000000-00000000")
    with pytest.raises(ConfigError, match=r"^protocol\.agents\.config: .* resolves to "
                                          r".*29991231-000000-00000000/config\.yaml from .*, "
                                          r"the run used .*" + trained.name):
        run_config(compose_cfg([f"runner.resume={run_dir}", "runner.progress=false"]))


def test_frozen_drives_are_noise_free_for_every_learner(trained, tmp_path):
    """protocol.frozen (versus_generalise's setting): every saved agent drives its frozen
    policy, so a drive no longer depends on the evaluate run's seed stream (the Hebbian
    output noise is off, as PPO's and SAC's exploration); as trained, the Hebbian drives do."""
    def drive(seed: int, frozen: bool) -> pd.DataFrame:
        run_dir = run_config(compose_cfg([
            "experiment=versus_generalise", "protocol.ticks=300", f"seed={seed}",
            f"protocol.frozen={str(frozen).lower()}",
            f"runner.results_dir={tmp_path / f'{seed}{frozen}'}",
            f"protocol.agents={trained}", "runner.progress=false"]))
        return pd.read_csv(run_dir / "runs.csv")

    first, second = drive(0, True), drive(7, True)
    assert set(first.trained_arm) == set(ARMS) and len(first) == 2 * len(ARMS) * len(PLACES)
    pd.testing.assert_frame_equal(first[["laps", "crashes", "blocked_ticks"]],
                                  second[["laps", "crashes", "blocked_ticks"]])
    noisy = [drive(seed, False).set_index("arm").loc["hebbian_feeler@cross", "laps"].tolist()
             for seed in (0, 7)]
    assert noisy[0] != noisy[1]
