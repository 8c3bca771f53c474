"""Every "new" cell of the agent x env table (docs/versus.md) runs end to end through the same
protocols and CSVs:
PPO learning online on the four car protocols, LQR on cart-pole, the car structure and the
sign network on the double pendulum; and the pieces they rest on (the online rollout buffer,
the protocol's reward, the pendulum preprocessing, the cart-pole linear model)."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
import pandas as pd
import pytest
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from hebbrun.core.config import validate_node
from hebbrun.core.declarations import Feedback, Signals, env_declaration
from hebbrun.core.rng import BatchRNG
from hebbrun.engine.assembly import build_learner
from hebbrun.engine.cli import CONFIG_DIR, run_config
from hebbrun.envs.cartpole import cartpole_linear_model
from hebbrun.envs.double_pendulum import pendulum_preprocessing

#: a PPO small enough for tests: 4 updates of 1 epoch in 130 ticks
TINY_PPO = ["agent=ppo_car", "modulation=none", "agent.n_steps=32", "agent.batch_size=16",
            "agent.n_epochs=1", "agent.net_arch_pi=[8]", "agent.net_arch_vf=[8]"]
CAR_PROTOCOLS = {
    "laps": ["protocol=laps", "protocol.ticks=130"],
    "train_eval": ["protocol=train_eval", "protocol.train_ticks=100", "protocol.eval_ticks=40"],
    "crash_count": ["protocol=crash_count", "protocol.min_ticks=20", "protocol.success_ticks=60",
                    "protocol.max_episodes=3"],
    "convergence": ["protocol=convergence", "protocol.episodes=3", "protocol.ticks_per_episode=40"],
}


def compose_cfg(overrides: list[str]):
    with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
        return compose(config_name="config", overrides=overrides)


def run(tmp_path: Path, overrides: list[str], name: str = "run") -> Path:
    cfg = compose_cfg([*overrides, f"runner.results_dir={tmp_path / name}",
                       "runner.progress=false"])
    run_dir = run_config(cfg)
    assert run_dir is not None
    return run_dir


def csvs(run_dir: Path) -> dict[str, str]:
    return {name: (run_dir / name).read_text() for name in ("episodes.csv", "runs.csv")}


# --------------------------------------------------------------------------- PPO on the car


@pytest.mark.parametrize("protocol", sorted(CAR_PROTOCOLS))
def test_ppo_learns_online_under_every_car_protocol(tmp_path, protocol):
    run_dir = run(tmp_path, [*TINY_PPO, *CAR_PROTOCOLS[protocol], "env.track=cross",
                             "repeats=2"])
    runs = pd.read_csv(run_dir / "runs.csv")
    assert runs.arm.tolist() == ["ppo", "ppo"] and (runs.status == "complete").all()
    episodes = pd.read_csv(run_dir / "episodes.csv")
    assert len(episodes) >= 2 and episodes.ticks.gt(0).all()
    # the final policies are saved (SB3's zip) and recorded in the manifest
    manifest = OmegaConf.load(run_dir / "manifest.json")
    saved = manifest.agents.ppo
    assert sorted(saved) == ["0", "1"]
    for entry in saved.values():
        assert entry.file.endswith("_agent.zip") and (run_dir / entry.file).is_file()


def test_ppo_on_the_car_is_deterministic_and_independent_of_its_batch(tmp_path):
    overrides = [*TINY_PPO, *CAR_PROTOCOLS["crash_count"], "env.track=cross", "repeats=2"]
    together = csvs(run(tmp_path, overrides, "together"))
    again = csvs(run(tmp_path, overrides, "again"))
    alone = csvs(run(tmp_path, [*overrides, "runner.batch_size=1"], "alone"))
    assert together == again == alone


def car_learner(batch: int = 2, n_steps: int = 8, **agent):
    env = env_declaration(OmegaConf.create({"name": "car_track", "controls": 2}))
    cfg = validate_node("agent", OmegaConf.create({
        "name": "ppo", "n_envs": 1, "n_steps": n_steps, "batch_size": 4, "n_epochs": 2,
        "net_arch_pi": [8], "net_arch_vf": [8], **agent}))
    none = validate_node("modulation", OmegaConf.create({"name": "none"}))
    return build_learner(cfg, none, env, batch, BatchRNG(np.arange(1, batch + 1,
                                                                   dtype=np.uint64)))


def drive(learner, ticks: int, rewards=1.0, end_at=()):
    """Feed a learner random observations; end every seed's episode after the ticks in end_at."""
    rng = np.random.default_rng(0)
    B = learner.batch_size
    obs = rng.random((B, 11))
    feedback = Feedback(Signals(observation=obs), Signals(), reward=np.full(B, rewards))
    actions = []
    for tick in range(ticks):
        feedback.before.observation = obs
        actions.append(learner.act(obs, np.ones(B, dtype=bool)).copy())
        obs = rng.random((B, 11))
        feedback.after.observation = obs
        learner.observe(feedback, np.ones(B, dtype=bool))
        if tick in end_at:
            learner.end_episode(np.ones(B, dtype=bool))
    return np.array(actions)


def test_online_ppo_trains_every_n_steps_and_clips_to_the_action_box():
    learner = car_learner(log_std_init=1.0)  # wide noise: samples fall outside [-0.1, 1.1]
    actions = drive(learner, 8 * 3 + 1)
    assert actions.shape == (25, 2, 2)
    assert actions.min() == -0.1 and actions.max() == 1.1
    for model in learner.models:  # trained after ticks 8, 16, 24 (at the next act)
        assert model._n_updates == 3 * 2 and model.num_timesteps == 25


def test_an_episode_end_is_a_truncation_bootstrapped_with_the_value():
    """At reset the last stored reward gets gamma * V(last observation), as SB3 does for a
    TimeLimit.truncated step, and the next transition starts an episode."""
    import torch

    learner = car_learner(batch=1, n_steps=16)
    drive(learner, 3, rewards=1.0, end_at=(2,))
    online = learner.online_seeds[0]
    buffer = online.buffer
    with torch.no_grad():
        value = float(learner.models[0].policy.predict_values(
            torch.as_tensor(online.next_observation))[0, 0])
    np.testing.assert_allclose(buffer.rewards[:3, 0], [1.0, 1.0, 1.0 + 0.99 * value], rtol=1e-6)
    drive(learner, 1)
    np.testing.assert_array_equal(buffer.episode_starts[:4, 0], [1, 0, 0, 1])


def test_the_protocols_reward_is_eq_5_1_after_the_move_or_lap_progress():
    from hebbrun.envs.car_track import make_car_sim
    from hebbrun.protocols.car_session import CarReward

    env = OmegaConf.create({"name": "car_track", "track": "cross"})
    sim = make_car_sim(validate_node("env", env), 2)
    after = Signals(observation=sim.activations, speed=sim.speed)
    laps_cfg = validate_node("protocol", OmegaConf.create({"name": "laps",
                                                           "crash_penalty": 2.0}))
    assert laps_cfg.reward == "lap_progress" and laps_cfg.lap_reward == 1000.0
    progress = CarReward(laps_cfg, None, 2)
    eq_5_1 = CarReward(validate_node("protocol", OmegaConf.create({
        "name": "crash_count", "crash_penalty": 2.0})), None, 2)
    for reward in (eq_5_1, progress):
        reward.capture(sim)
    laps = sim.laps.copy()
    sim.step(np.array([[1.0], [0.0]]))
    sim.crashed[:] = [True, False]  # as if car 0 hit a wall on this move
    expected = 1.3 * (1.0 - sim.activations[:, 5]) + 0.3 * np.hypot(*sim.speed.T)
    np.testing.assert_allclose(eq_5_1(after, sim), expected - 2.0 * sim.crashed)
    np.testing.assert_allclose(progress(after, sim), 1000.0 * (sim.laps - laps) - 2.0 * sim.crashed)


# --------------------------------------------------------------------------- LQR on cart-pole


def test_cartpole_linear_model_is_the_jacobian_of_gymnasiums_dynamics():
    a, b, tau = cartpole_linear_model()
    env = gym.make("CartPole-v0").unwrapped
    env.reset(seed=0)

    def f(state, action):  # gymnasium's Euler step: s' = s + tau * f(s, F)
        env.state = np.array(state, dtype=np.float64)
        env.steps_beyond_terminated = None
        new, *_ = env.step(action)
        return (np.asarray(env.state, dtype=np.float64) - state) / tau

    eps = 1e-6
    zero = np.zeros(4)
    # F = +-10 around 0: B = (f(0, +F) - f(0, -F)) / 2F; A column by column at F = 0 (average)
    b_num = (f(zero, 1) - f(zero, 0)) / (2 * env.force_mag)
    np.testing.assert_allclose(b[:, 0], b_num, rtol=1e-6)
    for i in range(4):
        step = np.zeros(4)
        step[i] = eps
        column = ((f(step, 1) + f(step, 0)) - (f(-step, 1) + f(-step, 0))) / (4 * eps)
        np.testing.assert_allclose(a[:, i], column, atol=1e-5)
    assert tau == 0.02


def test_lqr_is_a_ceiling_on_cartpole_solve(tmp_path):
    run_dir = run(tmp_path, ["experiment=lqr_cartpole_solve", "repeats=2"])
    runs = pd.read_csv(run_dir / "runs.csv")
    assert runs.solved.all() and runs.episodes_to_solve.tolist() == [100, 100]
    assert (runs.best_mean_return_100 == 200.0).all()


# --------------------------------------------------------------------------- pendulum


def test_pendulum_preprocessing_maps_the_termination_limits_to_0_and_1():
    scale, offset = pendulum_preprocessing(2.4, 12.0)
    limit = np.radians(12.0)
    low = np.array([-2.4, -1.25, -limit, -3.2, -limit, -2.5])
    np.testing.assert_allclose(low * scale + offset, 0.0, atol=1e-12)
    np.testing.assert_allclose(-low * scale + offset, 1.0, atol=1e-12)
    spec = env_declaration(OmegaConf.create({"name": "double_pendulum", "x_threshold": 1.2}))
    np.testing.assert_allclose(spec.preprocessing[0][0], 1 / 2.4)


PENDULUM = ["env=double_pendulum", "protocol=angle_sweep", "env.theta0=0.05", "env.phi0=0.05",
            "protocol.max_episodes=30", "protocol.checkpoints=[10]",
            "protocol.eval_episodes=5"]
PENDULUM_ARMS = {
    "hebbian_episodic": ["agent=hebbian", "modulation=episodic", "modulation.perfect_steps=500"],
    "raahn_global_reward": ["agent=raahn", "modulation=global_reward",
                            "modulation.state_weights=[0.1,0.1,1.3,0.1,1.3,0.1]",
                            "agent.buffer_capacity=20"],
    "sign_net": ["agent=sign_net", "modulation=episodic", "modulation.perfect_steps=500"],
}


@pytest.mark.parametrize("arm", sorted(PENDULUM_ARMS))
def test_online_learners_run_the_angle_sweep(tmp_path, arm):
    overrides = [*PENDULUM, *PENDULUM_ARMS[arm], "repeats=2"]
    run_dir = run(tmp_path, overrides, "together")
    runs = pd.read_csv(run_dir / "runs.csv")
    assert (runs.episodes == 30).all() and (runs.status == "complete").all()
    episodes = pd.read_csv(run_dir / "episodes.csv")
    assert len(episodes) == 60 and (episodes["length"] == episodes["return"]).all()
    assert episodes.groupby("repeat")["length"].sum().tolist() == runs.steps.tolist()
    checkpoints = pd.read_csv(run_dir / "checkpoints.csv")
    assert checkpoints.episodes.tolist() == [10, 30, 10, 30]
    assert checkpoints.eval_accuracy.between(0, 100).all()
    alone = run(tmp_path, [*overrides, "runner.batch_size=1"], "alone")
    assert csvs(run_dir) == csvs(alone)
    assert (run_dir / "checkpoints.csv").read_text() == (alone / "checkpoints.csv").read_text()


def test_laps_segments_add_up_to_the_run(tmp_path):
    """protocol.segment_ticks: one row per segment (the car drives on); the rows add up to
    the run's totals, and without it the run is one row as before."""
    common = ["agent=hebbian", "modulation=wall_avoidance", "env.track=cross", "repeats=2",
              "protocol.ticks=2500"]
    run_dir = run(tmp_path, [*common, "protocol.segment_ticks=1000"], "segments")
    episodes = pd.read_csv(run_dir / "episodes.csv")
    runs = pd.read_csv(run_dir / "runs.csv").set_index("repeat")
    assert episodes.groupby("repeat").ticks.apply(list).tolist() == [[1000, 1000, 500]] * 2
    for column in ("ticks", "crashes", "blocked_ticks"):
        assert episodes.groupby("repeat")[column].sum().tolist() == runs[column].tolist()
    # a segment's laps are driven either way round; the run's are |total angle| / 360
    assert (episodes.laps >= 0).all()
    assert (episodes.groupby("repeat").laps.sum() >= runs.laps - 1e-9).all()
    whole = run(tmp_path, common, "whole")
    assert (whole / "runs.csv").read_text() == (run_dir / "runs.csv").read_text()
    assert len(pd.read_csv(whole / "episodes.csv")) == 2
