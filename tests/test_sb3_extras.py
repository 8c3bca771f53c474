"""PPO as SB3 users expect: agent.sb3_kwargs reaches SB3's PPO (names
checked against its signature when the experiment is built), agent.tensorboard_log needs the
[tensorboard] extra, and gymnasium's RecordVideo records both envs ([video] extra)."""

from __future__ import annotations

import importlib.util

import gymnasium as gym
import numpy as np
import pytest
from omegaconf import OmegaConf

from hebbrun.agents.ppo_sb3 import PPOTrainer, check_sb3_kwargs
from hebbrun.core.config import ConfigError, validate_node
from hebbrun.core.declarations import env_declaration
from hebbrun.core.rng import BatchRNG
from hebbrun.engine.assembly import build_learner


def ppo(**keys):
    return validate_node("agent", OmegaConf.create({"name": "ppo_sb3", "n_envs": 1, "n_steps": 16,
                                                    "batch_size": 8, "net_arch_pi": [8],
                                                    "net_arch_vf": [8], **keys}))


def test_sb3_kwargs_reach_sb3s_ppo_in_both_modes():
    agent = ppo(sb3_kwargs={"target_kl": 0.02, "clip_range_vf": 0.3,
                            "policy_kwargs": {"share_features_extractor": False}})
    check_sb3_kwargs(agent, "agent")
    pendulum = env_declaration(OmegaConf.create({"name": "double_pendulum"}))
    model = PPOTrainer(pendulum.make_env, agent, seed=0).model
    assert model.target_kl == 0.02 and model.clip_range_vf(1.0) == 0.3
    assert model.policy.share_features_extractor is False
    car = env_declaration(OmegaConf.create({"name": "car_track"}))
    online = build_learner(agent, validate_node("modulation", OmegaConf.create({"name": "none"})),
                           car, 1, BatchRNG(np.ones(1, dtype=np.uint64)))
    assert online.models[0].target_kl == 0.02


@pytest.mark.parametrize("kwargs,message", [
    ({"n_step": 8}, r"^agent\.sb3_kwargs\.n_step: not an argument of stable_baselines3\.PPO "
                    r"\(did you mean 'n_steps'\?\)$"),
    ({"learning_rate": 0.1}, r"^agent\.sb3_kwargs\.learning_rate: set by agent\.learning_rate, "
                             r"not here$"),
    ({"seed": 3}, r"^agent\.sb3_kwargs\.seed: set by hebbrun \(from the job's seed\), not here$"),
    ({"policy_kwargs": {"net_arch": [4]}},
     r"^agent\.sb3_kwargs\.policy_kwargs\.net_arch: set by agent\.net_arch_pi / "
     r"agent\.net_arch_vf, not here$"),
])
def test_sb3_kwargs_are_refused_by_name(kwargs, message):
    with pytest.raises(ConfigError, match=message):
        check_sb3_kwargs(ppo(sb3_kwargs=kwargs), "agent")


def test_online_mode_keeps_its_rollout_buffer():
    car = env_declaration(OmegaConf.create({"name": "car_track"}))
    agent = ppo(sb3_kwargs={"rollout_buffer_kwargs": {}})
    from hebbrun.agents.ppo_sb3 import PPOLearner

    with pytest.raises(ConfigError, match=r"^agent\.sb3_kwargs\.rollout_buffer_kwargs: set by "
                                          r"hebbrun in online mode, not here$"):
        PPOLearner.check(agent, car, "agent")


def test_tensorboard_log_needs_the_tensorboard_extra(monkeypatch, tmp_path):
    agent = ppo(tensorboard_log=str(tmp_path / "tb"))
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "tensorboard" else real(name, *a))
    with pytest.raises(ConfigError, match=r"^agent\.tensorboard_log: needs the tensorboard "
                                          r"package \(pip install 'hebbrun\[tensorboard\]'\)$"):
        check_sb3_kwargs(agent, "agent")
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: object())
    check_sb3_kwargs(agent, "agent")  # with the package installed the option is accepted


def test_tensorboard_logs_every_seeds_updates_in_both_modes(tmp_path):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    from hebbrun.core.declarations import Feedback, Signals

    agent = ppo(tensorboard_log=str(tmp_path / "tb"))
    check_sb3_kwargs(agent, "agent")
    none = validate_node("modulation", OmegaConf.create({"name": "none"}))
    car = build_learner(agent, none, env_declaration(OmegaConf.create({"name": "car_track"})), 2,
                        BatchRNG(np.array([3, 4], dtype=np.uint64)))
    obs = np.random.default_rng(0).random((2, 11))
    feedback = Feedback(Signals(observation=obs), Signals(observation=obs), reward=np.ones(2))
    for _ in range(40):  # two updates per seed (16-tick rollouts)
        car.act(obs, np.ones(2, dtype=bool))
        car.observe(feedback, np.ones(2, dtype=bool))
    pendulum = env_declaration(OmegaConf.create({"name": "double_pendulum"}))
    trainer = build_learner(agent, none, pendulum, 1, BatchRNG(np.ones(1, dtype=np.uint64)))
    trainer.train(0, pendulum.make_env, 7, 64)
    folders = sorted(p.name for p in (tmp_path / "tb").iterdir())
    assert folders == ["ppo_seed3", "ppo_seed4", "ppo_seed7"]
    for folder in folders:
        events = EventAccumulator(str(tmp_path / "tb" / folder))
        events.Reload()
        assert "train/loss" in events.Tags()["scalars"]
    events = EventAccumulator(str(tmp_path / "tb" / "ppo_seed3"))
    events.Reload()
    assert [e.step for e in events.Scalars("train/loss")] == [16, 32]


@pytest.mark.parametrize("env_id,kwargs,action", [
    ("hebbrun/CarTrack-v0", {"max_ticks": 12}, np.array([0.6])),
    ("hebbrun/DoublePendulumCart-v0", {"horizon": 12}, 1),
])
def test_record_video_writes_an_episode_of_both_envs(tmp_path, env_id, kwargs, action):
    from gymnasium.wrappers import RecordVideo

    import hebbrun.envs  # noqa: F401  (registers the ids)

    env = RecordVideo(gym.make(env_id, render_mode="rgb_array", **kwargs), str(tmp_path),
                      episode_trigger=lambda episode: True, disable_logger=True)
    frame = env.unwrapped.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    env.reset(seed=0)
    done, steps = False, 0
    while not done:
        _, _, terminated, truncated, _ = env.step(action)
        done, steps = terminated or truncated, steps + 1
    env.close()
    [video] = list(tmp_path.glob("*.mp4"))
    from moviepy import VideoFileClip

    clip = VideoFileClip(str(video))
    assert list(clip.size) == [frame.shape[1], frame.shape[0]]
    fps = env.unwrapped.metadata["render_fps"]
    assert clip.duration == pytest.approx((steps + 1) / fps, abs=1.5 / fps)  # reset + steps
    clip.close()
