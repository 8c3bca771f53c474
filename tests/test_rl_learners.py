"""The batched RL learners (ppo, ppo_car, sac_car) and the SB3 SAC reference (sac_car_sb3)
behind the learner interface: byte-identical CSVs across runner.batch_size, saved agents as
plain arrays loaded through Learner.load, seeds whose learning stopped or paused keep their
state, no modulation to name."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

import hebbrun  # noqa: F401
from hebbrun.agents import BatchedPPOLearner, BatchedSACLearner, SB3SACLearner
from hebbrun.core.config import validate_node
from hebbrun.core.declarations import Feedback, Signals, env_declaration
from hebbrun.core.rng import BatchRNG
from hebbrun.engine.assembly import build_learner
from hebbrun.engine.cli import CONFIG_DIR, run_config

CRASH_COUNT = ["protocol=crash_count", "env.track=cross", "protocol.min_ticks=100",
               "protocol.success_ticks=300", "protocol.max_episodes=3"]


def run(tmp_path: Path, name: str, overrides: list[str]) -> Path:
    with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
        cfg = compose(config_name="config",
                      overrides=[*overrides, f"runner.results_dir={tmp_path / name}",
                                 "runner.progress=false"])
    return run_config(cfg)


def csv_bytes(run_dir: Path) -> dict[str, bytes]:
    return {path.name: path.read_bytes() for path in sorted(run_dir.glob("*.csv"))
            if path.name != "timings.csv"}


@pytest.mark.parametrize("overrides", [
    pytest.param(["experiment=ppo_cartpole_solve", "protocol.max_episodes=25",
                  "protocol.window=5", "repeats=3", "agent.n_steps=32", "agent.batch_size=32"],
                 id="ppo-cartpole_solve"),
    pytest.param(["experiment=ppo_angle_sweep", "protocol.max_steps=1024",
                  "protocol.checkpoints=[3,6]", "protocol.max_episodes=20",
                  "protocol.eval_episodes=2", "protocol.accuracy_window=3", "repeats=3",
                  "protocol.stop_at_train_accuracy=null", "agent.n_steps=64",
                  "agent.batch_size=128"], id="ppo-angle_sweep"),
    pytest.param(["agent=ppo_car", "repeats=3", "agent.n_steps=64", *CRASH_COUNT],
                 id="ppo_car-crash_count"),
    pytest.param(["agent=sac_car", "repeats=3", "agent.learning_starts=50", *CRASH_COUNT],
                 id="sac_car-crash_count"),
])
def test_same_csvs_at_batch_size_1_and_3(tmp_path, overrides):
    """A seed's numbers do not depend on its batch-mates (one torch thread)."""
    together = run(tmp_path, "together", [*overrides, "runner.batch_size=0"])
    alone = run(tmp_path, "alone", [*overrides, "runner.batch_size=1"])
    assert csv_bytes(together) == csv_bytes(alone)
    runs = csv_bytes(together)["runs.csv"].decode().splitlines()[1:]
    assert runs and {row.split(",")[1] for row in runs} == {"0", "1", "2"}
    agents = sorted(path.name for path in (together / "artifacts").iterdir())
    assert agents and all(name.endswith(".npz") for name in agents)


def test_an_agent_that_takes_no_modulation_need_not_name_it(tmp_path):
    run_dir = run(tmp_path, "r", ["agent=ppo_car", "repeats=1", *CRASH_COUNT])
    config = OmegaConf.load(run_dir / "config.yaml")
    assert config.modulation.name == "wall_avoidance"  # composed, not used by ppo
    assert (run_dir / "runs.csv").read_text().splitlines()[1].startswith("ppo,0,")


def _pendulum_learner(agent_overrides: dict, batch_size: int = 2):
    env = env_declaration(OmegaConf.create({"name": "double_pendulum", "theta0": 0.05,
                                            "phi0": 0.05}))
    agent = validate_node("agent", OmegaConf.create({"name": "ppo", "n_envs": 2, "n_steps": 32,
                                                     "batch_size": 32, "n_epochs": 2,
                                                     "net_arch_pi": [8], "net_arch_vf": [8],
                                                     **agent_overrides}))
    none = validate_node("modulation", OmegaConf.create({"name": "none"}))
    rng = BatchRNG(np.arange(batch_size, dtype=np.uint64) + np.uint64(11))
    return env, agent, none, build_learner(agent, none, env, batch_size, rng)


def test_ppo_trains_every_seed_at_once_and_a_stopped_seed_is_frozen(tmp_path):
    env, agent, none, learner = _pendulum_learner({})
    assert isinstance(learner, BatchedPPOLearner)
    episodes = {0: 0, 1: 0}
    at_stop = {}

    def on_episode(index, episode_return, length):
        episodes[index] += 1
        if index == 0 and episodes[0] == 3:  # seed 0 stops after its third episode
            at_stop["steps"] = learner.trained_steps(0)
            at_stop["params"] = {k: v[0].copy() for k, v in learner.state_dict().items()}
            return True
        return False

    learner.train_batch(env.make_vector_env, [5, 6], 256, on_episode)
    assert episodes[0] == 3 and episodes[1] > 3
    assert learner.trained_steps(0) == at_stop["steps"] < learner.trained_steps(1) == 256
    state = learner.state_dict()
    for key, value in at_stop["params"].items():
        np.testing.assert_array_equal(state[key][0], value)
    # the saved agent: the policy's arrays, loaded into a learner rebuilt from the config
    path = learner.save(1, tmp_path / "seed1")
    assert path.suffix == ".npz"
    with np.load(path, allow_pickle=False) as saved:
        assert sorted(saved.files) == sorted(state)
        assert all(key.startswith("params.") for key in saved.files)
    other = build_learner(agent, none, env, 2, BatchRNG(np.arange(2, dtype=np.uint64)))
    other.load(0, path)
    obs = np.random.default_rng(0).normal(size=(5, 6)) * 0.05
    np.testing.assert_array_equal(other.policy(0)(obs), learner.policy(1)(obs))


def _car_feedback(env, batch_size: int, rng: np.random.Generator) -> Feedback:
    after = Signals(observation=rng.random((batch_size, env.observation_dim)))
    return Feedback(Signals(observation=after.observation), after,
                    reward=rng.normal(size=batch_size))


def _car(agent_node: dict, batch_size: int = 2):
    env = env_declaration(OmegaConf.create({"name": "car_track"}))
    agent = validate_node("agent", OmegaConf.create(agent_node))
    none = validate_node("modulation", OmegaConf.create({"name": "none"}))
    rng = BatchRNG(np.arange(batch_size, dtype=np.uint64) + np.uint64(3))
    return env, build_learner(agent, none, env, batch_size, rng)


@pytest.mark.parametrize("agent_node", [
    {"name": "ppo", "n_envs": 1, "n_steps": 16, "batch_size": 8, "n_epochs": 2},
    {"name": "sac", "learning_starts": 4, "batch_size": 8, "net_arch": [8]},
    {"name": "sac_sb3", "learning_starts": 4, "batch_size": 8, "net_arch": [8]},
], ids=["ppo_car", "sac_car", "sac_car_sb3"])
def test_a_seed_whose_learning_is_off_keeps_its_parameters(agent_node):
    env, learner = _car(agent_node)
    assert isinstance(learner, (BatchedPPOLearner, BatchedSACLearner, SB3SACLearner))
    before = learner.state_dict()
    data = np.random.default_rng(1)
    learning = np.array([True, False])
    obs = data.random((2, env.observation_dim))
    for _ in range(40):
        actions = learner.act(obs, learning)
        low, high = env.action_bounds
        assert actions.shape == (2, 1) and np.all((actions >= low) & (actions <= high))
        feedback = _car_feedback(env, 2, data)
        learner.observe(feedback, learning)
        obs = feedback.after.observation
    after = learner.state_dict()
    changed = [key for key in before if not np.array_equal(before[key][0], after[key][0])]
    assert changed  # seed 0 learned
    for key in before:
        np.testing.assert_array_equal(after[key][1], before[key][1])


def test_sac_saves_its_networks_not_its_replay(tmp_path):
    env, learner = _car({"name": "sac", "learning_starts": 4, "batch_size": 8,
                         "net_arch": [8]})
    data = np.random.default_rng(2)
    obs = data.random((2, env.observation_dim))
    for _ in range(12):
        learner.act(obs, np.ones(2, bool))
        learner.observe(_car_feedback(env, 2, data), np.ones(2, bool))
    path = learner.save(1, tmp_path / "sac")
    with np.load(path, allow_pickle=False) as saved:
        assert not any(key.startswith("replay") for key in saved.files)
        assert {"actor.head.0.weight", "critic.q.0.weight", "critic_target.q.0.weight",
                "log_ent_coef"} <= set(saved.files)
    _, other = _car({"name": "sac", "learning_starts": 4, "batch_size": 8, "net_arch": [8]})
    other.load(0, path)
    np.testing.assert_array_equal(other.policy(0)(obs), learner.policy(1)(obs))
