"""The RL baselines set up as a practitioner would: separate gradient clipping of PPO's actor
and critic (agent.clip_grad), running return normalisation of the reward in the batched PPO
and SAC learners (agent.normalize_reward), the linear-policy PPO (net_arch_pi: []), and the
presets that use them (ppo_car_linear, ppo_car_normalized, versus_car*, tune_*_car)."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
import torch
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf
from test_rl_learners import _car
from test_rl_ppo import check_against_sb3

import hebbrun  # noqa: F401
from hebbrun.core.config import ConfigError, validate_node
from hebbrun.core.declarations import Feedback, Signals, env_declaration
from hebbrun.core.rng import BatchRNG
from hebbrun.engine.assembly import build_learner
from hebbrun.engine.cli import CONFIG_DIR
from hebbrun.rl.batched_nets import clip_grad_norm_per_seed
from hebbrun.rl.normalize import RunningReturnNormalizer
from hebbrun.rl.ppo import BatchedPPO, PPOHyperparameters, clip_grad_norm_per_part

pytestmark = pytest.mark.usefixtures("one_torch_thread")


# --- separate gradient clipping ---------------------------------------------------------------

def test_separate_clipping_hand_computed():
    """Columns 2-4 are the critic's: actor (3, 4) has norm 5, critic (0, 12, 5) norm 13; at
    max_norm 1 each part is scaled by 1 / (its norm + 1e-6); SB3's joint clipping scales both
    by 1 / (sqrt(194) + 1e-6). A row below the limit is left as it is."""
    rows = [[3.0, 4.0, 0.0, 12.0, 5.0], [0.3, 0.4, 0.0, 0.12, 0.05]]
    grad = torch.tensor(rows)
    norms = clip_grad_norm_per_part(grad, 1.0, slice(2, 5))
    expected = torch.tensor([[3 / 5.000001, 4 / 5.000001, 0.0, 12 / 13.000001, 5 / 13.000001],
                             rows[1]])
    torch.testing.assert_close(grad, expected, rtol=1e-6, atol=0)
    torch.testing.assert_close(norms, torch.tensor([math.sqrt(194), math.sqrt(0.25 + 0.0169)]),
                               rtol=1e-6, atol=0)
    joint = torch.tensor(rows)
    clip_grad_norm_per_seed(joint, 1.0)
    torch.testing.assert_close(joint[0], torch.tensor(rows[0]) / (math.sqrt(194) + 1e-6),
                               rtol=1e-6, atol=0)


def _trained_ppo(vf_coef: float, clip_grad: str, net_arch_pi: list[int],
                 net_arch_vf: list[int]) -> dict[str, np.ndarray]:
    """Two seeds, one rollout of rewards ~100 (a large value loss), one update."""
    hp = PPOHyperparameters(n_steps=32, batch_size=8, n_epochs=2, learning_rate=1e-3,
                            net_arch_pi=net_arch_pi, net_arch_vf=net_arch_vf, vf_coef=vf_coef,
                            max_grad_norm=0.5, clip_grad=clip_grad, log_std_init=-1.0)
    seed_keys = np.array([7, 8], dtype=np.uint64)
    agent = BatchedPPO(3, gym.spaces.Box(0, 1, (1,), np.float32), hp, BatchRNG(seed_keys),
                       [11, 12])
    data = np.random.default_rng(0)
    for t in range(hp.n_steps):
        obs = data.normal(size=(2, 1, 3)).astype(np.float32)
        actions, values, log_probs = agent.act(obs)
        rewards = 100.0 * (1.0 + obs[..., 0]) - 50.0 * actions[..., 0]
        agent.store(obs, actions, rewards, np.full((2, 1), t == 0), values, log_probs)
    agent.update(data.normal(size=(2, 1, 3)).astype(np.float32), np.zeros((2, 1), bool))
    return agent.params.numpy_state()


@pytest.mark.parametrize("net_arch_pi, net_arch_vf", [([8, 8], [8, 8]), ([8], [6]), ([], [8])],
                         ids=["fused", "separate-layout", "linear-actor"])
def test_separate_clipping_makes_the_actor_independent_of_the_value_loss_scale(net_arch_pi,
                                                                               net_arch_vf):
    """With clip_grad=separate the actor's parameters (and log_std) after an update are the
    same bits whether the value loss weighs 0.5 or 50; with SB3's joint clipping the critic's
    larger gradient shrinks the actor's step, so they differ."""
    actor = [name for name in _trained_ppo(0.5, "joint", net_arch_pi, net_arch_vf)
             if name.startswith("actor.") or name == "log_std"]
    assert actor and "log_std" in actor
    small, large = (_trained_ppo(vf, "separate", net_arch_pi, net_arch_vf) for vf in (0.5, 50.0))
    for name in actor:
        assert small[name].tobytes() == large[name].tobytes(), name
    assert not np.array_equal(small["critic.0.weight"], large["critic.0.weight"])
    small, large = (_trained_ppo(vf, "joint", net_arch_pi, net_arch_vf) for vf in (0.5, 50.0))
    assert any(not np.array_equal(small[name], large[name]) for name in actor)


def test_clip_grad_and_clip_reward_refused_in_one_line():
    with pytest.raises(ValueError, match="clip_grad: joint or separate, got 'both'"):
        PPOHyperparameters(clip_grad="both")
    with pytest.raises(ConfigError) as caught:
        validate_node("agent", OmegaConf.create({"name": "ppo", "clip_grad": "both"}))
    assert str(caught.value) == "agent.clip_grad: 'both' is not one of 'joint', 'separate'"
    for name in ("ppo", "sac"):
        with pytest.raises(ConfigError) as caught:
            validate_node("agent", OmegaConf.create({"name": name, "clip_reward": 0}))
        assert str(caught.value) == "agent.clip_reward: must be > 0.0, got 0.0"


# --- the linear policy ----------------------------------------------------------------------

def test_linear_policy_update_equals_sb3(monkeypatch):
    """net_arch_pi [] (SB3's action_net on the observation): initial parameters, rollout,
    losses, gradients and the parameters after the update equal SB3's PPO."""
    hp = PPOHyperparameters(n_steps=256, batch_size=64, n_epochs=2, learning_rate=1e-3,
                            net_arch_pi=[], net_arch_vf=[16], log_std_init=-1.0)
    stats = check_against_sb3("Pendulum-v1", hp, monkeypatch)
    assert stats["n_minibatch_steps"][0] == 8


# --- reward normalisation in the learners ---------------------------------------------------

def _drive(env, learner, ticks: int, learning: np.ndarray, rewards: np.ndarray,
           end_at: int | None = None) -> None:
    data = np.random.default_rng(4)
    obs = data.random((2, env.observation_dim))
    for t in range(ticks):
        learner.act(obs, learning)
        after = Signals(observation=data.random((2, env.observation_dim)))
        learner.observe(Feedback(Signals(observation=obs), after, reward=rewards[t]), learning)
        obs = after.observation
        if end_at is not None and t == end_at:
            learner.end_episode(np.array([True, False]))


def test_ppo_car_stores_the_normalised_reward_and_restarts_the_return_at_episode_ends():
    """The rollout's rewards are VecNormalize's for the same stream: the running return of
    seed 0 restarts at its episode end (tick 5); seed 1, learning off, keeps its statistics
    (its stored rewards are not learned from)."""
    env, learner = _car({"name": "ppo", "n_envs": 1, "n_steps": 16, "batch_size": 8,
                         "normalize_reward": True, "gamma": 0.9})
    rewards = np.random.default_rng(5).normal(3.0, 5.0, (10, 2)).astype(np.float32)
    learning = np.array([True, False])
    _drive(env, learner, 10, learning, rewards, end_at=5)
    reference = RunningReturnNormalizer(2, 1, gamma=0.9)
    expected = []
    for t in range(10):
        expected.append(reference.step(rewards[t][:, None], mask=learning)[:, 0])
        if t == 5:
            reference.reset(np.array([True, False]))
    stored = learner.agent.rollout.rewards[:, :10, 0]
    # tick 5's reward of seed 0 also has the truncation bootstrap gamma * V(next observation)
    ticks = [t for t in range(10) if t != 5]
    np.testing.assert_allclose(stored[0, ticks], np.array(expected)[ticks, 0], rtol=1e-6)
    assert learner.reward_norm.count[1] == pytest.approx(1e-4)  # seed 1 never updated
    assert learner.reward_norm.returns[0, 0] == pytest.approx(
        sum(0.9 ** (9 - t) * float(rewards[t, 0]) for t in range(6, 10)), rel=1e-6)


def test_ppo_without_normalize_reward_stores_the_raw_reward():
    env, learner = _car({"name": "ppo", "n_envs": 1, "n_steps": 16, "batch_size": 8})
    rewards = np.random.default_rng(5).normal(3.0, 5.0, (6, 2))
    _drive(env, learner, 6, np.ones(2, bool), rewards)
    assert learner.reward_norm is None
    np.testing.assert_array_equal(learner.agent.rollout.rewards[:, :6, 0],
                                  rewards.T.astype(np.float32))


def test_sac_trains_on_the_sampled_rewards_scaled_by_the_current_statistics():
    """The replay keeps the raw reward; a minibatch's rewards are divided by the seed's
    sqrt(var + 1e-8) of that moment and clipped (SB3's ReplayBuffer.sample with VecNormalize)."""
    env, learner = _car({"name": "sac", "learning_starts": 1000, "batch_size": 8,
                         "net_arch": [8], "normalize_reward": True})
    rewards = np.random.default_rng(6).normal(-20.0, 30.0, (12, 2)).astype(np.float32)
    _drive(env, learner, 12, np.ones(2, bool), rewards, end_at=7)
    agent = learner.agent
    np.testing.assert_array_equal(agent.replay.rewards[:, :12, 0], rewards.T.astype(np.float32))
    reference = RunningReturnNormalizer(2, 1, gamma=0.99)
    for t in range(12):
        reference.update(rewards[t][:, None])
        if t == 7:
            reference.reset(np.array([True, False]))
    np.testing.assert_allclose(learner.reward_norm.var, reference.var, rtol=1e-12)
    block, counter = agent.batch_uniforms.numpy_state("b."), agent.rng.counter
    sampled = agent._sample()[4].numpy()
    agent.batch_uniforms.load_numpy_state(block, "b.")
    agent.rng.counter = counter
    agent.reward_scale = None
    raw = agent._sample()[4].numpy()
    scale = np.sqrt(reference.var + 1e-8)[:, None]
    np.testing.assert_allclose(sampled, np.clip(raw / scale, -10, 10).astype(np.float32),
                               rtol=1e-6)
    assert np.abs(sampled).max() < np.abs(raw).max()


def test_sac_sb3_refuses_normalize_reward():
    env = env_declaration(OmegaConf.create({"name": "car_track"}))
    from hebbrun.agents import SB3SACLearner

    node = validate_node("agent", OmegaConf.create({"name": "sac_sb3",
                                                    "normalize_reward": True}))
    with pytest.raises(ConfigError, match=r"^agent\.normalize_reward: not supported by "
                                          r"sac_sb3 \(the batched agent=sac_car has it\)$"):
        SB3SACLearner.check(node, env, "agent")


# --- presets ----------------------------------------------------------------------------------

def compose_cfg(overrides: list[str], hydra: bool = False):
    with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
        return compose(config_name="config", overrides=overrides, return_hydra_config=hydra)


@pytest.mark.parametrize("preset", ["versus_car", "versus_car_laps"])
def test_versus_presets_hold_the_like_for_like_arms(preset):
    cfg = compose_cfg([f"experiment={preset}"])
    arms = cfg.arms
    assert list(arms) == ["hebbian_feeler", "raahn_feeler", "global_reward",
                          "global_reward_steering", "ppo", "ppo_linear", "sac"]
    assert cfg.repeats == 20
    assert arms.hebbian_feeler.modulation.name == arms.raahn_feeler.modulation.name == \
        "wall_avoidance"
    for arm, agent, controls in (("global_reward", "global_reward", 2),
                                 ("global_reward_steering", "raahn", 1)):
        assert arms[arm].agent.name == agent and arms[arm].modulation.name == "global_reward"
        assert arms[arm].env.controls == controls
    for arm in ("ppo", "ppo_linear"):
        assert arms[arm].agent.normalize_reward is True
        assert arms[arm].agent.clip_grad == "separate"
    assert list(arms.ppo_linear.agent.net_arch_pi) == []
    # the RL arms carry the best trials of tune_ppo_car / tune_sac_car (docs/versus.md)
    tuned = compose_cfg(["agent=ppo_car_tuned"]).agent
    assert arms.ppo.agent == tuned and list(tuned.net_arch_pi) == [128, 128]
    assert tuned.n_steps == 256 and tuned.learning_rate == pytest.approx(1.0543e-3, rel=1e-4)
    # versus_car_laps: the first SAC study's best (runs of 500,000 ticks; docs/versus.md)
    sac = {"versus_car": "sac_car_tuned", "versus_car_laps": "sac_car_tuned_small"}[preset]
    assert arms.sac.agent == compose_cfg([f"agent={sac}"]).agent
    assert arms.sac.agent.name == "sac"
    if preset == "versus_car":
        assert arms.sac.agent.train_freq == 1 and list(arms.sac.agent.net_arch) == [256, 256]
        assert arms.sac.agent.learning_rate == pytest.approx(5.0797e-4, rel=1e-4)
    else:
        assert arms.sac.agent.train_freq == 2 and list(arms.sac.agent.net_arch) == [64, 64]


@pytest.mark.parametrize("preset, agent", [("tune_ppo_car", "ppo"), ("tune_sac_car", "sac")])
def test_tuning_presets_search_on_cross_with_the_global_reward_budget(preset, agent):
    cfg = compose_cfg([f"experiment={preset}"], hydra=True)
    reference = compose_cfg(["experiment=tune_global_reward"], hydra=True)
    assert cfg.agent.name == agent and cfg.env.track == "cross" and cfg.env.controls == 1
    assert cfg.repeats >= 5 and cfg.protocol.name == "crash_count"
    sweeper = cfg.hydra.sweeper
    for key in ("n_trials", "n_jobs"):
        assert sweeper[key] == reference.hydra.sweeper[key]
    assert sweeper.sampler.n_startup_trials == reference.hydra.sweeper.sampler.n_startup_trials
    assert sweeper.direction == "minimize" and cfg.objective == "total_crashes:mean"
    params = set(sweeper.params)
    assert {"agent.learning_rate", "agent.gamma", "agent.batch_size",
            "agent.normalize_reward"} <= params
    if agent == "ppo":
        assert {"agent.ent_coef", "agent.n_steps", "agent.net_arch_pi", "agent.net_arch_vf",
                "agent.clip_grad"} <= params
    else:
        assert {"agent.ent_coef", "agent.target_entropy", "agent.net_arch"} <= params


@pytest.mark.parametrize("stored, launched", [
    ("[64,64]", [64, 64]), ("-0.5", -0.5), ("auto_0.1", "auto_0.1"), ("separate", "separate"),
    (0.003, 0.003), (False, False)])
def test_best_trial_parameters_are_read_as_the_trial_got_them(stored, launched):
    """Optuna keeps a list or number-like categorical choice as text ('[64,64]'); the trial's
    override parsed it into a list / number, so the best trial's run folder is found by the
    parsed value (and its reproduce command passes the text unquoted)."""
    from hebbrun.engine.tuning import _matches, launched_value

    value = launched_value("agent.x", stored)
    assert value == launched and type(value) is type(launched)
    assert _matches({"agent": {"x": launched}}, {"agent.x": value})


def test_ppo_trainer_mode_normalises_what_it_stores_and_reports_raw_returns():
    """agent=ppo on the double pendulum with normalize_reward: the statistics follow every
    stored step of each seed's copies, and on_episode still gets the env's raw returns (the
    first episodes, before any update, equal those of a run without normalisation)."""
    env = env_declaration(OmegaConf.create({"name": "double_pendulum", "theta0": 0.05,
                                            "phi0": 0.05}))
    none = validate_node("modulation", OmegaConf.create({"name": "none"}))

    def trained(normalize: bool):
        agent = validate_node("agent", OmegaConf.create({
            "name": "ppo", "n_envs": 2, "n_steps": 32, "batch_size": 32, "n_epochs": 1,
            "net_arch_pi": [8], "net_arch_vf": [8], "normalize_reward": normalize}))
        learner = build_learner(agent, none, env, 2,
                                BatchRNG(np.arange(2, dtype=np.uint64) + np.uint64(11)))
        returns = {0: [], 1: []}
        learner.train_batch(env.make_vector_env, [5, 6], 64,
                            lambda index, ret, length: returns[index].append(ret) and False)
        return learner, returns

    learner, returns = trained(True)
    _, raw = trained(False)
    assert learner.reward_norm.count.tolist() == pytest.approx([1e-4 + 64, 1e-4 + 64])
    assert returns[0][0] == raw[0][0] and returns[1][0] == raw[1][0]
    assert all(value > 0 for value in returns[0])  # raw: +1 per balanced step
