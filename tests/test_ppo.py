"""The SB3 PPO agent (ppo_sb3): train_ppo on the double pendulum, CartPole-v0 and the car
track; determinism; its saved agents are npz arrays."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from omegaconf import OmegaConf

import hebbrun  # noqa: F401
from hebbrun.agents.ppo_sb3 import (
    PPOConfig,
    PPOTrainer,
    evaluate_policy,
    policy_actor,
    train_ppo,
)
from hebbrun.core.config import ConfigError, validate_node
from hebbrun.engine.cli import compose_group
from hebbrun.envs.double_pendulum import DoublePendulumCartEnv, DoublePendulumVectorEnv
from hebbrun.protocols.drivers import evaluate_episodes

TINY = PPOConfig(n_envs=4, n_steps=32, batch_size=64, n_epochs=2, net_arch_pi=[16],
                 net_arch_vf=[16])


def _episodes(seed: int, cfg=TINY, steps: int = 512) -> list[tuple[int, float, int]]:
    seen: list[tuple[int, float, int]] = []

    def on_episode(i, ret, length):
        seen.append((i, ret, length))
        return False

    train_ppo(lambda: DoublePendulumCartEnv(theta0=0.05, phi0=0.05), cfg, seed, steps, on_episode)
    return seen


def test_on_episode_called_and_can_stop():
    calls: list[int] = []

    def stop_after_five(i, ret, length):
        calls.append(i)
        assert ret == length  # reward 1 per step
        return len(calls) >= 5

    trainer = PPOTrainer(lambda: DoublePendulumCartEnv(theta0=0.1, phi0=0.1), TINY, 0)
    trainer.learn(100_000, stop_after_five)
    assert calls[:5] == [0, 1, 2, 3, 4]
    assert trainer.steps < 1_000  # stopped long before the budget


def test_same_seed_same_episodes_and_different_seed_differs():
    a, b, c = _episodes(3), _episodes(3), _episodes(4)
    assert a == b and len(a) > 10
    assert a != c


def test_unbatched_env_path_and_eval_helpers():
    cfg = PPOConfig(**{**TINY.__dict__, "batched_env": False})
    env_fn = lambda: DoublePendulumCartEnv(theta0=0.05, phi0=0.05)  # noqa: E731
    model = train_ppo(env_fn, cfg, 0, 256)
    returns, lengths = evaluate_policy(model, env_fn, 3, seed=0)
    assert (returns == lengths).all() and (lengths >= 1).all()
    batch = DoublePendulumVectorEnv(5, autoreset_mode="Disabled", theta0=0.05, phi0=0.05)
    result = evaluate_episodes(policy_actor(model), batch, seed=0)
    assert result["length"].shape == (5,)


def test_cartpole_v0_runs():
    seen = []
    model = train_ppo(lambda: gym.make("CartPole-v0"), TINY, 0, 512,
                      lambda i, r, n: seen.append(r) or False)
    assert seen and max(seen) <= 200
    returns, _ = evaluate_policy(model, lambda: gym.make("CartPole-v0"), 2, seed=0)
    assert (returns <= 200).all()


def test_car_track_continuous_steering_runs():
    pytest.importorskip("hebbrun.envs.car_track")
    env_fn = lambda: gym.make("hebbrun/CarTrack-v0", max_ticks=64)  # noqa: E731
    seen = []
    model = train_ppo(env_fn, TINY, 0, 256, lambda i, r, n: seen.append(n) or False)
    assert seen and all(n == 64 for n in seen)
    action, _ = model.predict(env_fn().reset(seed=0)[0], deterministic=True)
    assert action.shape == (1,)


def test_presets_validate():
    for preset in ("ppo_sb3", "ppo_seed", "ppo_car_sb3"):
        node = validate_node("agent", compose_group("agent", preset))
        assert node.name == "ppo_sb3"
    for preset in ("ppo", "ppo_car"):
        assert validate_node("agent", compose_group("agent", preset)).name == "ppo"
    with pytest.raises(ConfigError, match="activation"):  # the schema refuses it
        validate_node("agent", OmegaConf.create({"name": "ppo_sb3", "activation": "gelu"}))


@pytest.mark.slow
def test_cartpole_v0_solved_with_on_episode():
    returns: list[float] = []

    def solved(i, ret, length):
        returns.append(ret)
        return len(returns) >= 100 and np.mean(returns[-100:]) >= 195.0

    cfg = validate_node("agent", compose_group("agent", "ppo_sb3"))
    train_ppo(lambda: gym.make("CartPole-v0"), cfg, 0, 300_000, solved)
    assert np.mean(returns[-100:]) >= 195.0


def test_linear_lr_schedule_decays_over_the_budget():
    cfg = PPOConfig(**{**TINY.__dict__, "learning_rate": 1e-3, "lr_schedule": "linear",
                       "lr_final_fraction": 0.1})
    trainer = PPOTrainer(lambda: DoublePendulumCartEnv(theta0=0.05, phi0=0.05), cfg, 0,
                         schedule_steps=1024)
    assert trainer.model.lr_schedule(1.0) == pytest.approx(1e-3)
    trainer.learn(512)
    assert trainer.model.lr_schedule(1.0) == pytest.approx(1e-3 - 0.9e-3 * 512 / 1024)
    trainer.learn(2048)  # past the schedule's budget: stays at the final rate
    assert trainer.model.lr_schedule(1.0) == pytest.approx(1e-4)
    lr = trainer.model.policy.optimizer.param_groups[0]["lr"]
    assert 1e-4 <= lr < 1e-3


def test_constant_lr_and_unknown_schedule():
    trainer = PPOTrainer(lambda: DoublePendulumCartEnv(), TINY, 0)
    trainer.learn(256)
    assert trainer.model.lr_schedule(0.5) == pytest.approx(TINY.learning_rate)
    with pytest.raises(ConfigError, match="lr_schedule"):  # the schema refuses it
        validate_node("agent", OmegaConf.create({"name": "ppo_sb3", "lr_schedule": "cos"}))


def test_models_get_a_logger_that_writes_nothing(tmp_path, monkeypatch):
    """SB3's default logger makes an empty SB3-<date> folder in the temp dir per model."""
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    trainer = PPOTrainer(lambda: DoublePendulumCartEnv(theta0=0.05, phi0=0.05), TINY, 0)
    trainer.learn(256)
    assert trainer.model.logger.output_formats == [] and trainer.model.logger.dir is None
    assert list(tmp_path.iterdir()) == []


def test_ppo_sb3_agent_trains_per_seed_saves_arrays_and_acts_with_the_loaded_policy(tmp_path):
    from hebbrun.agents import PPOLearner
    from hebbrun.core.declarations import env_declaration
    from hebbrun.core.rng import BatchRNG
    from hebbrun.engine.assembly import build_learner

    env = env_declaration(OmegaConf.create({"name": "double_pendulum", "theta0": 0.05,
                                            "phi0": 0.05}))
    agent = validate_node("agent", OmegaConf.create({"name": "ppo_sb3", **{
        k: v for k, v in TINY.__dict__.items() if k != "name"}}))
    none = validate_node("modulation", OmegaConf.create({"name": "none"}))
    learner = build_learner(agent, none, env, 2, BatchRNG(np.arange(2, dtype=np.uint64)))
    assert isinstance(learner, PPOLearner)
    episodes = []
    learner.train(0, env.make_env, 0, 256, lambda i, r, n: episodes.append(n) is not None)
    assert learner.trained_steps(0) >= 128 and episodes
    path = learner.save(0, tmp_path / "seed0")
    assert path.suffix == ".npz" and path.is_file()
    with np.load(path, allow_pickle=False) as saved:  # plain arrays: SB3's policy keys
        assert "action_net.weight" in saved.files and saved["action_net.weight"].shape == (2, 16)
    other = build_learner(agent, none, env, 2, BatchRNG(np.arange(2, dtype=np.uint64)))
    obs = np.random.default_rng(0).normal(size=(2, 6)).astype(np.float32) * 0.05
    other.load(1, path)
    np.testing.assert_array_equal(other.policy(1)(obs), learner.policy(0)(obs))
    other.load(0, path)
    np.testing.assert_array_equal(other.act(obs, np.zeros(2, bool)), learner.policy(0)(obs))
