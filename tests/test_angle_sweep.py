"""angle_sweep protocol: rows, schema, determinism, LQR evaluation, a slow accuracy check."""

from __future__ import annotations

import contextlib

import numpy as np
import pytest
from omegaconf import OmegaConf

import hebbrun.agents.lqr  # noqa: F401  (registers the schemas used below)
import hebbrun.agents.ppo_sb3  # noqa: F401
import hebbrun.envs.double_pendulum  # noqa: F401
import hebbrun.modulation.none  # noqa: F401
from hebbrun.core.config import ConfigError, validate_node
from hebbrun.engine.cli import compose_group
from hebbrun.protocols.angle_sweep import AngleSweepProtocol
from hebbrun.protocols.base import Arm, Job


class _Bar:
    def update(self, n=1):
        pass

    def close(self):
        pass


def progress(**kwargs):
    return _Bar()


def make_arm(agent: dict, theta0=0.05, phi0=0.05, name="theta0.05_phi0.05") -> Arm:
    env = validate_node("env", OmegaConf.create({"name": "double_pendulum", "theta0": theta0,
                                                 "phi0": phi0}))
    return Arm(name=name, index=0, env=env, agent=validate_node("agent", OmegaConf.create(agent)),
               modulation=validate_node("modulation", OmegaConf.create({"name": "none"})))


def make_protocol(**overrides) -> AngleSweepProtocol:
    cfg = validate_node("protocol", OmegaConf.create({"name": "angle_sweep", **overrides}))
    return AngleSweepProtocol(cfg)


TINY_PPO = {"name": "ppo", "n_envs": 2, "n_steps": 16, "batch_size": 32, "n_epochs": 1,
            "net_arch_pi": [8], "net_arch_vf": [8]}


def run_tiny(seed: int = 0):
    protocol = make_protocol(checkpoints=[3, 5], max_episodes=6, eval_episodes=4)
    arm = make_arm(TINY_PPO)
    jobs = [Job(arm=arm, repeat=0, seed=np.random.SeedSequence(seed, spawn_key=(1, 0)))]
    return list(protocol.run(arm, jobs, progress))


def test_tiny_ppo_run_writes_rows_in_schema():
    (result,) = run_tiny()
    protocol = AngleSweepProtocol
    assert len(result.episodes) == 6
    for row in result.episodes:
        assert tuple(row) == protocol.episode_columns
        assert row["balanced"] in (0, 1)
    assert result.run["status"] == "complete"
    assert set(result.run) - {"status"} == set(protocol.run_columns)
    rows = result.tables["checkpoints"]
    assert [r["episodes"] for r in rows] == [3, 5, 6]
    for row in rows:
        assert tuple(row) == protocol.extra_tables["checkpoints"]
        assert 0.0 <= row["eval_accuracy"] <= 100.0
    assert rows[0]["cumulative_reward"] == sum(r["return"] for r in result.episodes[:3])
    stages = [t["stage"] for t in result.timing]
    assert stages == ["ep3", "ep5", "ep6", "total"]


def test_tiny_ppo_run_is_deterministic():
    a, b = run_tiny(0)[0], run_tiny(0)[0]
    assert a.episodes == b.episodes and a.tables == b.tables and a.run == b.run


def test_lqr_is_evaluated_only():
    protocol = make_protocol(eval_episodes=10)
    arm = make_arm({"name": "lqr"}, 0.10, 0.10, "theta0.10_phi0.10")
    (result,) = protocol.run(arm, [Job(arm, 0, np.random.SeedSequence(0))], progress)
    assert len(result.episodes) == 10
    (row,) = result.tables["checkpoints"]
    assert row["episodes"] == 0 and row["train_accuracy"] is None and row["eval_accuracy"] == 100.0


def test_check_arm_rejects_other_agents_and_envs():
    protocol = make_protocol()
    arm = make_arm({"name": "lqr"})
    protocol.check_arm(arm)
    with contextlib.suppress(Exception):
        import hebbrun.envs.car_track  # noqa: F401
        car = Arm("car", 0, validate_node("env", OmegaConf.create({"name": "car_track"})),
                  arm.agent, arm.modulation)
        with pytest.raises(ConfigError, match=r"^arms.car.env.name: protocol 'angle_sweep' "
                           r"needs an env with a start state that can be set \(settable_start\)"):
            protocol.check_arm(car)


def test_experiment_presets_compose():
    from hydra import compose, initialize_config_dir

    from hebbrun.engine.cli import CONFIG_DIR as conf
    from hebbrun.engine.experiment import build_experiment

    for preset, agent in (("ppo_angle_sweep", "ppo"), ("ppo_angle_sweep_thesis", "ppo_sb3"),
                          ("lqr_angle_sweep", "lqr")):
        with initialize_config_dir(config_dir=conf, version_base=None):
            cfg = compose("config", overrides=[f"experiment={preset}"])
        experiment = build_experiment(cfg)
        assert len(experiment.arms) == 7
        assert {arm.agent.name for arm in experiment.arms} == {agent}
        pairs = {(float(a.env.theta0), float(a.env.phi0)) for a in experiment.arms}
        assert (0.0, 0.15) in pairs and (0.15, 0.0) in pairs


@pytest.mark.slow
def test_ppo_reaches_high_accuracy_on_one_pair():
    agent = OmegaConf.to_container(compose_group("agent", "ppo"))
    protocol = make_protocol(max_steps=500_000, stop_at_train_accuracy=100)
    arm = make_arm(agent, 0.10, 0.10, "theta0.10_phi0.10")
    (result,) = protocol.run(arm, [Job(arm, 0, np.random.SeedSequence(0, spawn_key=(1, 0)))],
                             progress)
    assert result.run["final_eval_accuracy"] >= 95.0


def test_arm_max_steps_overrides_the_budget_of_named_arms():
    protocol = make_protocol(max_steps=64, arm_max_steps={"short": 32}, max_episodes=10_000,
                             checkpoints=[], eval_episodes=2)
    short, other = make_arm(TINY_PPO, name="short"), make_arm(TINY_PPO, name="other")
    assert protocol.max_steps_of(short) == 32 and protocol.max_steps_of(other) == 64
    assert protocol.budget(short) == 32 + 2 * 500
    results = {}
    for arm in (short, other):
        (results[arm.name],) = protocol.run(
            arm, [Job(arm=arm, repeat=0, seed=np.random.SeedSequence(0, spawn_key=(1, 0)))],
            progress)
    assert results["short"].run["steps"] == 32
    assert results["other"].run["steps"] == 64
    with pytest.raises(ConfigError, match="arm_max_steps"):
        make_protocol(arm_max_steps={"short": 0}).check_arm(short)
