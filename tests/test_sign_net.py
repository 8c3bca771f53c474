"""Cart-pole learners: the sign network (MSc thesis, sec. 5-2) and the car structure with
eq. 5-3."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pandas as pd
import pytest
from omegaconf import OmegaConf

from hebbrun.agents.car_learner import output_to_action
from hebbrun.agents.networks import episode_hebbian_update
from hebbrun.agents.rules import centred, hebbian_term, sign, symmetric_noise
from hebbrun.agents.sign_net import sequential_sign_update
from hebbrun.core.config import ConfigError, validate_node
from hebbrun.core.declarations import Feedback, Signals, env_declaration
from hebbrun.core.rng import BatchRNG
from hebbrun.engine.assembly import build_learner, check_pairing
from hebbrun.envs.cartpole import preprocess_cartpole
from hebbrun.modulation import (
    EpisodicModulation,
    ModulationContext,
    global_reward_modulation,
    state_norm_reward,
)

CARTPOLE = env_declaration(OmegaConf.create({"name": "cartpole"}))


def cfg(group, name, **kw):
    return validate_node(group, OmegaConf.create({"name": name, **kw}))


def make_cartpole_learner(agent_cfg, modulation_cfg, batch, rng):
    return build_learner(agent_cfg, modulation_cfg, CARTPOLE, batch, rng)


def episodic(modulation_cfg, batch):
    return EpisodicModulation(modulation_cfg, ModulationContext(batch, CARTPOLE))


def end_episode(learner, returns):
    """A one-step feedback with reward = the episode's return, then the episode end."""
    returns = np.asarray(returns, dtype=np.float64)
    obs = np.zeros((len(returns), 4))
    learner.observe(Feedback(Signals(obs), Signals(obs), reward=returns),
                    np.ones(len(returns), dtype=bool))
    learner.end_episode(returns >= 0)


def run_episodes(learner, batch, episodes, seed=0):
    """Lockstep loop over B CartPole-v0 envs: act/observe every step for the whole batch
    (the reward 1 per step alive is what the episodic modulation sums)."""
    envs = [gym.make("CartPole-v0") for _ in range(batch)]
    obs = np.stack([e.reset(seed=seed + i)[0] for i, e in enumerate(envs)])
    steps = np.zeros(batch, dtype=np.int64)
    returns = [[] for _ in range(batch)]
    before, rewards = Signals(obs.copy()), np.zeros(batch)
    feedback = Feedback(before, Signals(obs), reward=rewards)
    while min(len(r) for r in returns) < episodes:
        learning = np.array([len(r) < episodes for r in returns])
        np.copyto(before.observation, obs)
        actions = learner.act(before.observation, learning)
        done = np.zeros(batch, dtype=bool)
        for i, e in enumerate(envs):
            o, r, term, trunc, _ = e.step(int(actions[i]))
            obs[i] = o
            rewards[i] = r
            steps[i] += 1
            done[i] = term or trunc
        learner.observe(feedback, learning)
        if done.any():
            learner.end_episode(done)
            for i in np.flatnonzero(done):
                returns[i].append(int(steps[i]))
                obs[i] = envs[i].reset()[0]
            steps[done] = 0
    return returns


def test_preprocessing_eq_5_3_and_rounding():
    x = np.array([[0.0, 0.0, 0.0, 0.0], [1.0, 4.0, 0.1, 6.0]])
    np.testing.assert_allclose(preprocess_cartpole(x),
                               [[0.5, 0.5, 0.25, 0.5], [1.5, 1.5, 0.45, 1.5]])
    np.testing.assert_array_equal(output_to_action(np.array([[0.2], [0.51], [1.05], [0.5]])),
                                  [0, 1, 1, 0])


def test_sign_net_structure_and_episodic_learning():
    learner = make_cartpole_learner(cfg("agent", "sign_net"), cfg("modulation", "episodic"), 2,
                                    BatchRNG(np.array([5, 6], dtype=np.uint64)))
    assert [w.shape[1:] for w in learner.layers] == [(12, 4), (24, 12), (1, 24)]
    before = [w.copy() for w in learner.layers]
    returns = run_episodes(learner, 2, 3)
    assert all(len(r) >= 3 for r in returns)
    assert all(not np.array_equal(a, b) for a, b in zip(before, learner.layers, strict=False))
    assert np.all(np.abs(np.concatenate([w.ravel() for w in learner.layers])) <= 10.0)
    d = learner.diagnostics()
    assert np.all((d["mean_modulation"] >= 0) & (d["mean_modulation"] <= 1))  # m = 1 - R


def test_sign_net_hand_computed_episode_update():
    """One recorded sample, m = 1 - 50/200 = 0.75: the output layer moves by
    +-0.75 per weight by the signs of h2 and 2u-1 (noise off)."""
    agent = cfg("agent", "sign_net", weight_noise=[0.0, 0.0, 0.0], output_noise=0.0)
    learner = make_cartpole_learner(agent, cfg("modulation", "episodic"), 1,
                                    BatchRNG(np.array([9], dtype=np.uint64)))
    w_out = learner.layers[-1].copy()
    learner.act(np.array([[0.01, -0.02, 0.03, 0.04]]), np.array([True]))
    h2 = learner.activations[2][0].copy()
    u = learner.activations[3][0, 0]
    end_episode(learner, [50.0])
    expected = np.clip(w_out[0, 0] + hebbian_term(1.0, 0.75, sign(centred(u)), h2), -10, 10)
    np.testing.assert_allclose(learner.layers[-1][0, 0], expected)


def test_sign_net_defaults_follow_net3_agent():
    """net3.py Agent (the 4-12-24-1 network): N(0, 1) init, eta 1, weight noise only on the
    output layer, per-sample training; the literal modulation m = 1 - R."""
    agent, mod = cfg("agent", "sign_net"), cfg("modulation", "episodic")
    assert agent.init == "normal" and agent.learning_rate == 1.0
    assert list(agent.weight_noise) == [0.0, 0.0, 0.1] and agent.episode_update == "sequential"
    assert not agent.preprocess and mod.baseline == "none"


def test_episodic_modulation_baselines_hand_computed():
    """R = steps/200; none: 1 - R; optimum: R - 1; running_mean: R - Rbar, where the first
    episode of a seed only sets Rbar and Rbar <- Rbar + rate (R - Rbar); masked seeds keep
    their baseline and get m = 0."""
    both = np.array([True, True])
    none = episodic(cfg("modulation", "episodic"), 2)
    np.testing.assert_allclose(none.end_episode(both, np.array([50, 200])), [0.75, 0.0])
    optimum = episodic(cfg("modulation", "episodic", baseline="optimum"), 2)
    np.testing.assert_allclose(optimum.end_episode(both, np.array([50, 200])), [-0.75, 0.0])
    running = episodic(cfg("modulation", "episodic", baseline="running_mean",
                           baseline_rate=0.5), 2)
    np.testing.assert_allclose(running.end_episode(both, np.array([100, 40])),
                               [0.0, 0.0])                                      # Rbar .5, .2
    np.testing.assert_allclose(running.end_episode(np.array([True, False]), np.array([160, 0])),
                               [0.8 - 0.5, 0.0])                                # Rbar .65, .2
    np.testing.assert_allclose(running.end_episode(both, np.array([60, 80])),
                               [0.3 - 0.65, 0.4 - 0.2])
    np.testing.assert_allclose(running.mean, [0.475, 0.3])
    with pytest.raises(ConfigError, match="baseline"):  # the schema refuses it
        cfg("modulation", "episodic", baseline="mean")


def one_weight_episode(pre, post, start, m, eta=1.0, noise=0.0, mode="sequential"):
    """A 1 -> 1 layer, one seed, the episode's samples pre[t], post[t]; returns the weight."""
    w = np.array([[[start]]])
    args = (w, np.array(pre, float).reshape(1, -1, 1), np.array(post, float).reshape(1, -1, 1),
            np.array([len(pre)]), np.array([m]), np.array([True]), eta, noise, 10.0,
            np.array([7], dtype=np.uint64), np.array([3], dtype=np.uint64))
    if mode == "sequential":
        sequential_sign_update(*args)
    else:
        episode_hebbian_update(*args, True, False)  # the sign net keeps m = 0 a no-op
    return w[0, 0, 0]


def test_sign_rule_sequential_versus_summed_hand_computed():
    """Signs (pre, post) = (+,+) agree, (-,+) differ: +-eta*m each. From 9.5 with m = 1:
    sequential 9.5 -> 10 (cap) -> 9; summed 9.5 + 1 - 1 = 9.5. Real values only enter by
    their sign (0 counts as +)."""
    pre, post = [0.3, -2.0], [0.7, 0.2]
    assert one_weight_episode(pre, post, 9.5, 1.0) == pytest.approx(9.0)
    assert one_weight_episode(pre, post, 9.5, 1.0, mode="sum") == pytest.approx(9.5)
    # m = -0.5 (optimum baseline), eta = 0.1: three agreeing samples -> -0.15
    assert one_weight_episode([1.0, 0.0, -3.0], [1.0, 1.0, -1.0], 0.2, -0.5, eta=0.1) == \
        pytest.approx(0.05)
    assert one_weight_episode([1.0], [-1.0], 0.2, 0.0) == 0.2  # m = 0: nothing, no noise


def test_sequential_weight_noise_is_drawn_per_sample():
    """eta = 0 leaves the noise: U(-a, a) per sample at element index t (1 x 1 layer)."""
    a = 0.1
    got = one_weight_episode([1.0, 1.0], [1.0, 1.0], 0.0, 1.0, eta=0.0, noise=a)
    draws = [symmetric_noise(np.uint64(7), np.uint64(3), t, a) for t in range(2)]
    assert got == pytest.approx(sum(draws))


def test_sign_net_optimum_variant_and_frozen_layers_hand_computed():
    """One sample, m = 50/200 - 1 = -0.75, eta = 0.1, only the output layer learns:
    the output weights move by -0.075 * sgn(2u - 1) * h2, the hidden layers stay."""
    agent = cfg("agent", "sign_net", weight_noise=[0.0, 0.0, 0.0], output_noise=0.0,
                learning_rate=0.1, learn_layers=[False, False, True])
    learner = make_cartpole_learner(agent, cfg("modulation", "episodic", baseline="optimum"),
                                    1, BatchRNG(np.array([4], dtype=np.uint64)))
    before = [w.copy() for w in learner.layers]
    learner.act(np.array([[0.02, 0.1, -0.03, -0.2]]), np.array([True]))
    h2, u = learner.activations[2][0].copy(), learner.activations[3][0, 0]
    end_episode(learner, [50.0])
    np.testing.assert_array_equal(learner.layers[0], before[0])
    np.testing.assert_array_equal(learner.layers[1], before[1])
    action = 1.0 if u > 0.5 else -1.0
    np.testing.assert_allclose(learner.layers[2][0, 0], before[2][0, 0] - 0.075 * action * h2)
    assert learner.diagnostics()["mean_modulation"][0] == pytest.approx(-0.75)


def test_cartpole_learners_do_not_depend_on_the_batch():
    keys = np.array([3, 4, 5], dtype=np.uint64)
    for agent, mod in [("sign_net", "episodic"), ("raahn", "global_reward")]:
        a = cfg("agent", agent) if agent == "sign_net" else cfg("agent", agent, buffer_capacity=50)
        batch = make_cartpole_learner(a, cfg("modulation", mod), 3, BatchRNG(keys))
        alone = make_cartpole_learner(a, cfg("modulation", mod), 1, BatchRNG(keys[1:2]))
        # different seeds per env in the batch; env 1 of the batch = env 0 of the single run
        run_episodes(batch, 3, 4, seed=10)
        run_episodes(alone, 1, 4, seed=11)
        wa = batch.layers if agent == "sign_net" else [batch.output, batch.encoder]
        wb = alone.layers if agent == "sign_net" else [alone.output, alone.encoder]
        for x, y in zip(wa, wb, strict=False):
            np.testing.assert_array_equal(x[1], y[0])


def test_car_structure_on_cartpole_runs():
    for agent, mod in [("hebbian", "global_reward"), ("raahn", "episodic")]:
        learner = make_cartpole_learner(cfg("agent", agent), cfg("modulation", mod, **(
            {"horizon": 1} if mod == "global_reward" else {})), 2,
            BatchRNG(np.array([1, 2], dtype=np.uint64)))
        w = learner.output.copy()
        run_episodes(learner, 2, 3)
        assert not np.array_equal(w, learner.output)


def test_car_structure_on_cartpole_with_immediate_credit_hand_computed():
    """credit: immediate applies on cart-pole too: the sample of step k is learned at once
    with m = tanh(gamma (r_{k+1} - r_{k+1-N}) / N), r the eq. 5-5 reward of the state after
    the step (N = 1 here; the first step has no earlier reward: m = 0)."""
    agent = cfg("agent", "hebbian", output_noise=0.0, weight_noise=0.0)
    mod = cfg("modulation", "global_reward", credit="immediate", horizon=1, gain=2.0)
    learner = make_cartpole_learner(agent, mod, 1, BatchRNG(np.array([3], dtype=np.uint64)))
    states = [np.array([[0.1 * k, -0.2, 0.05 * k, 0.3]]) for k in range(3)]
    r = [state_norm_reward(state, mod.state_weights)[0] for state in states]  # eqs. 5-5, 5-6
    w = [learner.output.copy()]
    outputs = []
    for k in range(2):
        learner.act(states[k], np.array([True]))
        outputs.append(learner.network.outputs[0, 0])
        learner.observe(Feedback(Signals(states[k]), Signals(states[k + 1]), np.ones(1)),
                        np.array([True]))
        w.append(learner.output.copy())
    np.testing.assert_array_equal(w[1], w[0])  # step 0: no earlier reward
    m1 = global_reward_modulation(r[2], r[1], 1, 2.0)
    x_p = preprocess_cartpole(states[1])[0]
    np.testing.assert_allclose(w[2][0, 0],
                               w[1][0, 0] + hebbian_term(1.0, m1, centred(outputs[1]), x_p))
    assert learner.modulation[0] == pytest.approx(m1)


def test_car_structure_episodic_perfect_episode_gets_the_noise_alone():
    """A perfect episode (R = 1, m = 1 - R = 0) still applies eq. 2-12's xi once per weight
    (event counter of the seed's episode 0); ``noise_when_unmodulated: false`` skips it."""
    for option in (True, False):
        agent = cfg("agent", "hebbian", output_noise=0.0, noise_when_unmodulated=option)
        learner = make_cartpole_learner(agent, cfg("modulation", "episodic"), 1,
                                        BatchRNG(np.array([8], dtype=np.uint64)))
        w = learner.output.copy()
        learner.act(np.array([[0.01, 0.02, -0.01, 0.0]]), np.array([True]))
        end_episode(learner, [200.0])
        assert learner.modulation[0] == 0.0
        if not option:
            np.testing.assert_array_equal(learner.output, w)
            continue
        counter = np.uint64(2**63)  # event_counter(episodes=0, layer=0)
        xi = np.array([symmetric_noise(np.uint64(8), counter, j, 0.1) for j in range(4)])
        np.testing.assert_array_equal(learner.output[0, 0], w[0, 0] + xi)


def test_cartpole_pairing_errors():
    pendulum = env_declaration(OmegaConf.create({"name": "double_pendulum"}))
    with pytest.raises(ConfigError, match="agent 'global_reward' produces continuous controls; "
                                          "env 'double_pendulum' takes one discrete action of 2"):
        check_pairing(cfg("agent", "global_reward"), cfg("modulation", "none"), pendulum)
    with pytest.raises(ConfigError, match="wall_avoidance"):
        check_pairing(cfg("agent", "raahn"), cfg("modulation", "wall_avoidance"), CARTPOLE)
    with pytest.raises(ConfigError, match="episodic, none"):
        check_pairing(cfg("agent", "sign_net"), cfg("modulation", "global_reward"), CARTPOLE)
    with pytest.raises(ConfigError, match=r"^modulation.state_weights: needs 4 values"):
        check_pairing(cfg("agent", "raahn"),
                      cfg("modulation", "global_reward", state_weights=[1.0, 1.0]), CARTPOLE)
    with pytest.raises(ConfigError, match=r"^agent.weight_noise: needs 3 values, one per layer"):
        check_pairing(cfg("agent", "sign_net", weight_noise=[0.1]), cfg("modulation", "none"),
                      CARTPOLE)


@pytest.mark.slow
def test_cartpole_sign_net_optimum_arm_solves_on_3_seeds(tmp_path):
    """The preset's sign_net_optimum arm (m = R - 1, eta = 0.1) solves CartPole-v0 on the
    first 3 repeats within 1,000 episodes (measured: 20 of 20 seeds within 691)."""
    from hydra import compose, initialize_config_dir

    from hebbrun.engine.cli import CONFIG_DIR, run_config

    with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
        config = compose(config_name="config", overrides=[
            "experiment=cartpole_solve", "repeats=3", "~arms.sign_net", "~arms.car_structure",
            f"runner.results_dir={tmp_path}", "runner.progress=false"])
    runs = pd.read_csv(run_config(config) / "runs.csv")
    assert list(runs.arm.unique()) == ["sign_net_optimum"] and len(runs) == 3
    assert runs.solved.all() and (runs.episodes_to_solve <= 1000).all()
