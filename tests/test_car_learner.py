"""The car structure on the car track: per-tick order, delayed credit, learning off,
divergence, batch invariance, pairing checks."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import REFERENCE_MAP  # noqa: E402  (the built-in raahn map file)
from omegaconf import OmegaConf

from hebbrun.agents.rules import centred, hebbian_term, logistic, symmetric_noise
from hebbrun.core.config import ConfigError, validate_node
from hebbrun.core.declarations import env_declaration
from hebbrun.core.rng import BatchRNG
from hebbrun.engine.assembly import build_learner, check_pairing
from hebbrun.envs.tracks import load_track
from hebbrun.modulation import distance_speed_reward, eq_5_1_weights, global_reward_modulation
from hebbrun.protocols.car_session import CarDriver


def agent(name: str, **overrides):
    return validate_node("agent", OmegaConf.create({"name": name, **overrides}))


def modulation(name: str, **overrides):
    return validate_node("modulation", OmegaConf.create({"name": name, **overrides}))


def car_env(controls: int = 1, name: str = "car_track", **extra):
    return env_declaration(OmegaConf.create({"name": name, "controls": controls, **extra}))


def make_car_learner(agent_cfg, modulation_cfg, batch: int, rng: BatchRNG, controls: int = 1,
                     track: str = "cross", walls=None):
    """A car learner built as CarSession builds it, with the walls of ``track``."""
    walls = load_track(track).walls if walls is None else walls
    return build_learner(agent_cfg, modulation_cfg, car_env(controls).with_data(walls=walls),
                         batch, rng)


def tick(learner, sim, learning) -> None:
    """One tick through the learner interface (capture, act, sim step, observe)."""
    CarDriver(sim, learner).tick(np.asarray(learning, dtype=bool))


def reset_episode(learner, mask) -> None:
    learner.end_episode(mask)
    learner.reset_diagnostics(mask)


def keys(n: int, offset: int = 0) -> np.ndarray:
    return (np.arange(n, dtype=np.uint64) + np.uint64(offset)) * np.uint64(7919) + np.uint64(1)


class FakeTrack:
    walls = np.array([[0.0, 0.0, 100.0, 0.0], [0.0, 0.0, 0.0, 100.0]])


class FakeSim:
    """Scripted CarTrackSim stand-in: activations/speed/feeler per tick, records actions."""

    def __init__(self, activations, speeds, headings, feeler_walls):
        self.script = list(zip(activations, speeds, headings, feeler_walls, strict=False))
        self.track = FakeTrack()
        self.k = 0
        self.actions = []
        self._load(0)

    def _load(self, k):
        y, s, h, w = self.script[k]
        self.activations = np.array(y, dtype=float)
        self.speed = np.array(s, dtype=float)
        self.heading = np.array(h, dtype=float)
        self.feeler_wall = np.array(w, dtype=np.int64)

    def step(self, actions):
        self.actions.append(np.array(actions))
        self.k += 1
        self._load(self.k)


def eq_2_12(w, m, u, x):
    """The noise-free eq. 2-12 update of one output's weights, eta = 1 (the rules' terms)."""
    return w + hebbian_term(1.0, m, centred(u), x)


def test_hebbian_wall_avoidance_tick_hand_computed():
    """Tick k: u_k = s(w y_k); after the step the feeler is at k+1; m_k from beta_k vs
    beta_{k+1}; dW = m (2u-1) y_k (noise off)."""
    cfg = agent("hebbian", output_noise=0.0, weight_noise=0.0)
    learner = make_car_learner(cfg, modulation("wall_avoidance"), 1, BatchRNG(keys(1)),
                               walls=FakeTrack.walls)
    w0 = learner.output.copy()
    y0 = np.zeros((1, 11))
    y0[0, 5] = 0.5
    y0[0, 2] = 0.25
    sim = FakeSim([y0, y0, y0], [[[15, 12]]] * 3, [[100.0], [100.0], [103.0]], [[0], [0], [0]])
    # tick 0: the feeler at the new pose sees wall 0 for the first time: only records
    tick(learner, sim, np.array([True]))
    u0 = logistic(float(w0[0, 0] @ y0[0]))
    np.testing.assert_allclose(sim.actions[0][0, 0], u0)
    np.testing.assert_array_equal(learner.output, w0)
    # tick 1: same wall, beta 100 -> 103: m = 1.5
    tick(learner, sim, np.array([True]))
    assert learner.modulation[0] == pytest.approx(1.5)
    np.testing.assert_allclose(learner.output[0, 0], eq_2_12(w0[0, 0], 1.5, u0, y0[0]))


def drive_global_reward(horizon: int, credit: str, seed: int, speeds: list):
    """Four ticks of a noise-free Hebbian learner with global-reward modulation on a scripted
    sim; returns the learner, observations, eq. 5-1 rewards, weights before/after each tick
    and the outputs of each tick."""
    cfg = agent("hebbian", output_noise=0.0, weight_noise=0.0)
    mod = modulation("global_reward", horizon=horizon, gain=2.0, credit=credit)
    learner = make_car_learner(cfg, mod, 1, BatchRNG(keys(1)), controls=1)
    rng = np.random.default_rng(seed)
    ys = [rng.uniform(0, 1, (1, 11)) for _ in range(6)]
    sim = FakeSim(ys, speeds, [[0.0]] * 6, [[-1]] * 6)
    reward = [distance_speed_reward(y, np.array(sp, dtype=float), *eq_5_1_weights())[0]
              for y, sp in zip(ys, speeds, strict=True)]
    weights, outputs = [learner.output.copy()], []
    for _k in range(4):
        tick(learner, sim, np.array([True]))
        outputs.append(sim.actions[-1][0, 0])
        weights.append(learner.output.copy())
    return learner, ys, reward, weights, outputs


def test_global_reward_delayed_credit_in_the_learner():
    """The sample of tick k (its input and output) is updated at tick k+N with
    tanh(gamma (r_{k+N} - r_k) / N), r from the state observed at each tick (eq. 5-1)."""
    N = 2
    speeds = [[[15.0, 12.0]], [[14.0, 11.2]], [[13.0, 10.4]], [[15, 12]], [[15, 12]], [[15, 12]]]
    learner, ys, reward, weights, outputs = drive_global_reward(N, "delayed", 0, speeds)
    np.testing.assert_array_equal(weights[1], weights[0])  # ticks 0, 1: nothing due
    np.testing.assert_array_equal(weights[2], weights[0])
    m0 = global_reward_modulation(reward[2], reward[0], N, 2.0)
    np.testing.assert_allclose(weights[3][0, 0],
                               eq_2_12(weights[0][0, 0], m0, outputs[0], ys[0][0]))
    m1 = global_reward_modulation(reward[3], reward[1], N, 2.0)
    np.testing.assert_allclose(weights[4][0, 0],
                               eq_2_12(weights[3][0, 0], m1, outputs[1], ys[1][0]))
    # the outputs were computed with the weights of their own tick
    np.testing.assert_allclose(outputs[1], logistic(float(weights[1][0, 0] @ ys[1][0])))


def test_global_reward_immediate_credit_in_the_learner():
    """credit: immediate (appendix wall_avoidance2): r is taken after the move, and the
    sample of tick k is learned at tick k with tanh(gamma (r_{k+1} - r_{k+1-N}) / N)."""
    N = 2
    speeds = [[[15.0, 12.0]], [[14.0, 11.2]], [[13.0, 10.4]], [[15, 12]], [[12, 9.6]], [[15, 12]]]
    learner, ys, reward, weights, outputs = drive_global_reward(N, "immediate", 1, speeds)
    # ticks 0, 1: fewer than N earlier rewards (r_1, r_2 after the moves of ticks 0, 1)
    np.testing.assert_array_equal(weights[2], weights[0])
    # tick 2: the current sample (y_2, u_2) with r_3 (after its move) - r_1
    m2 = global_reward_modulation(reward[3], reward[1], N, 2.0)
    np.testing.assert_allclose(weights[3][0, 0],
                               eq_2_12(weights[2][0, 0], m2, outputs[2], ys[2][0]))
    m3 = global_reward_modulation(reward[4], reward[2], N, 2.0)
    assert learner.modulation[0] == pytest.approx(m3)
    np.testing.assert_allclose(weights[4][0, 0],
                               eq_2_12(weights[3][0, 0], m3, outputs[3], ys[3][0]))


def test_reset_episode_discards_pending_samples():
    cfg = agent("hebbian", output_noise=0.0, weight_noise=0.0)
    learner = make_car_learner(cfg, modulation("global_reward", horizon=2), 1, BatchRNG(keys(1)))
    ys = [np.full((1, 11), 0.1 * i) for i in range(6)]
    sim = FakeSim(ys, [[[15, 12]]] * 6, [[0.0]] * 6, [[-1]] * 6)
    tick(learner, sim, np.array([True]))
    tick(learner, sim, np.array([True]))
    reset_episode(learner, np.array([True]))
    w = learner.output.copy()
    tick(learner, sim, np.array([True]))
    tick(learner, sim, np.array([True]))
    np.testing.assert_array_equal(learner.output, w)  # pending samples were dropped
    tick(learner, sim, np.array([True]))
    assert not np.array_equal(learner.output, w)


def _real_sim(batch: int, controls: int = 1, track: str = "cross"):
    from hebbrun.envs.car_track import CarTrackSim
    from hebbrun.envs.tracks import load_track

    return CarTrackSim(load_track(track), batch, controls)


@pytest.mark.parametrize("name,mod,controls", [("raahn", "wall_avoidance", 1),
                                               ("global_reward", "global_reward", 2)])
def test_seed_trajectory_does_not_depend_on_the_batch(name, mod, controls):
    """Repeat b alone (B=1) and inside a batch of 5: bit-identical weights and poses."""
    cfg = agent(name, buffer_capacity=60)
    ks = keys(5)
    batch = make_car_learner(cfg, modulation(mod), 5, BatchRNG(ks), controls=controls)
    alone = make_car_learner(cfg, modulation(mod), 1, BatchRNG(ks[3:4]), controls=controls)
    sim5, sim1 = _real_sim(5, controls), _real_sim(1, controls)
    learning5 = np.array([True, False, True, True, True])
    for k in range(400):
        if k == 200:  # an episode end for some cars of the batch only
            mask = np.array([False, True, False, False, True])
            sim5.reset(mask=mask)
            reset_episode(batch, mask)
        tick(batch, sim5, learning5)
        tick(alone, sim1, np.array([True]))
    np.testing.assert_array_equal(batch.output[3], alone.output[0])
    np.testing.assert_array_equal(batch.encoder[3], alone.encoder[0])
    np.testing.assert_array_equal(sim5.position[3], sim1.position[0])
    np.testing.assert_array_equal(batch.novelty_buffer.experiences[3],
                                  alone.novelty_buffer.experiences[0])


def test_learning_off_keeps_weights_but_fills_buffer():
    cfg = agent("raahn")
    learner = make_car_learner(cfg, modulation("wall_avoidance"), 2, BatchRNG(keys(2)))
    sim = _real_sim(2)
    w_out, w_enc = learner.output.copy(), learner.encoder.copy()
    for _ in range(50):
        tick(learner, sim, np.array([False, True]))
    np.testing.assert_array_equal(learner.output[0], w_out[0])
    np.testing.assert_array_equal(learner.encoder[0], w_enc[0])
    assert not np.array_equal(learner.encoder[1], w_enc[1])
    assert learner.novelty_buffer.fill.tolist() == [50, 50]
    d = learner.diagnostics()
    assert np.isnan(d["reconstruction_error"][0]) and d["reconstruction_error"][1] > 0


def test_diagnostics_and_reset():
    learner = make_car_learner(agent("raahn"), modulation("wall_avoidance"), 3, BatchRNG(keys(3)))
    sim = _real_sim(3)
    for _ in range(100):
        tick(learner, sim, np.ones(3, bool))
    d = learner.diagnostics()
    assert set(d) == {"mean_modulation", "sd_modulation", "weight_norm_output",
                      "weight_norm_encoder", "reconstruction_error", "buffer_fill"}
    assert all(v.shape == (3,) and np.isfinite(v).all() for v in d.values())
    np.testing.assert_array_equal(d["buffer_fill"], [100, 100, 100])
    reset_episode(learner, np.array([True, False, False]))
    d2 = learner.diagnostics()
    assert np.isnan(d2["mean_modulation"][0])
    assert d2["mean_modulation"][1] == d["mean_modulation"][1]
    hebbian = make_car_learner(agent("hebbian"), modulation("wall_avoidance"), 1, BatchRNG(keys(1)))
    assert hebbian.diagnostics()["buffer_fill"] is None
    assert hebbian.diagnostics()["weight_norm_encoder"] is None


def test_diverged_seed_stops_and_others_continue():
    learner = make_car_learner(agent("raahn"), modulation("wall_avoidance"), 3, BatchRNG(keys(3)))
    sim = _real_sim(3)
    for _ in range(20):
        tick(learner, sim, np.ones(3, bool))
    learner.encoder[1, 0, 0] = np.nan
    tick(learner, sim, np.ones(3, bool))
    np.testing.assert_array_equal(learner.diverged, [False, True, False])
    frozen = learner.output[1].copy()
    before = learner.output[[0, 2]].copy()
    for _ in range(20):
        tick(learner, sim, np.ones(3, bool))
    np.testing.assert_array_equal(learner.output[1], frozen)
    assert not np.array_equal(learner.output[[0, 2]], before)
    assert np.isfinite(sim.position).all()


def test_pairing_errors():
    with pytest.raises(ConfigError, match="agent 'sign_net' produces discrete actions; "
                                          r"env 'car_track' takes 1 continuous control\(s\)"):
        check_pairing(agent("sign_net"), modulation("none"), car_env())
    with pytest.raises(ConfigError, match="controls=2"):
        check_pairing(agent("global_reward"), modulation("global_reward"), car_env(1))
    with pytest.raises(ConfigError, match="episodic"):
        check_pairing(agent("raahn"), modulation("episodic"), car_env())
    with pytest.raises(ConfigError, match="state_norm"):
        check_pairing(agent("raahn"), modulation("global_reward", reward="state_norm"), car_env())
    with pytest.raises(ConfigError, match="takes one discrete action"):
        check_pairing(agent("global_reward"), modulation("global_reward"),
                      env_declaration(OmegaConf.create({"name": "cartpole"})))
    check_pairing(agent("raahn"), modulation("wall_avoidance"), car_env(2))


def test_pairing_messages_name_the_reason():
    """The declarations give one-line reasons: action space, sizes, learning mode."""
    with pytest.raises(ConfigError, match=r"^agent.name: agent 'global_reward' steers and "
                                          r"accelerates \(2 outputs\) and needs env.controls=2; "
                                          r"env 'car_track' has controls=1$"):
        check_pairing(agent("global_reward"), modulation("global_reward"), car_env(1))
    with pytest.raises(ConfigError, match=r"^agent.name: agent 'raahn' needs a 11-dimensional "
                                          r"observation; env 'car_track' gives 7$"):
        check_pairing(agent("raahn"), modulation("none"), car_env(n_sensors=7))
    with pytest.raises(ConfigError, match=r"^agent.name: agent 'ppo' learns only in its own "
                                          r"training loop .*; protocol 'stepwise' drives agents "
                                          r"with learns: online, never$"):
        check_pairing(agent("ppo"), modulation("none"),
                      env_declaration(OmegaConf.create({"name": "cartpole"})),
                      learns=("online", "never"), protocol="stepwise")
    with pytest.raises(ConfigError, match=r"^modulation.name: 'episodic' does not work with agent "
                                          r"'hebbian' on env 'car_track' \(use global_reward, "
                                          r"none, wall_avoidance\)$"):
        check_pairing(agent("hebbian"), modulation("episodic"), car_env())


def test_steering_only_agent_on_two_controls_keeps_speed():
    learner = make_car_learner(agent("hebbian"), modulation("wall_avoidance"), 2,
                               BatchRNG(keys(2)), controls=2)
    sim = _real_sim(2, controls=2)
    for _ in range(30):
        tick(learner, sim, np.ones(2, bool))
    np.testing.assert_allclose(learner._actions[:, 1], 0.5)
    np.testing.assert_allclose(sim.speed[:, 0], 15.0)


def test_runs_on_the_reference_map():
    learner = make_car_learner(agent("hebbian"), modulation("wall_avoidance"), 2, BatchRNG(keys(2)),
                               track=str(REFERENCE_MAP))
    sim = _real_sim(2, track=str(REFERENCE_MAP))
    for _ in range(200):
        tick(learner, sim, np.ones(2, bool))
    assert np.isfinite(learner.output).all()


def _drive(name, mod, controls, track, batch, ticks):
    from hebbrun.core.rng import keys_from_seeds

    seeds = np.random.SeedSequence(7).spawn(batch)
    learner = make_car_learner(agent(name), modulation(mod), batch,
                               BatchRNG(keys_from_seeds(seeds)), controls=controls, track=track)
    sim = _real_sim(batch, controls, track)
    for _ in range(ticks):
        tick(learner, sim, np.ones(batch, bool))
    return sim


@pytest.mark.slow
@pytest.mark.parametrize("track", ["reference", "cross"])
def test_hebbian_and_raahn_learn_to_drive_laps(track):
    """Reduced scale of the thesis' 10,000-tick laps runs: 6 seeds x 6,000 ticks. On the
    reference map both agents average well above 3 laps (thesis at 10,000 ticks: ~9.2 and
    ~8.8), and on the built-in cross track (which resembles it) as well."""
    if track == "reference":
        track = str(REFERENCE_MAP)
    hebbian = _drive("hebbian", "wall_avoidance", 1, track, 6, 6000)
    raahn = _drive("raahn", "wall_avoidance", 1, track, 6, 6000)
    assert raahn.laps.mean() > 3.0
    assert hebbian.laps.mean() > 3.0


def _no_wall_ticks(learning: list[bool], **agent_options):
    """Hebbian + wall_avoidance on a scripted sim whose feeler never sees a wall (m = 0 on
    every tick); returns the learner, the weights before each tick and the weight-noise
    counter of each tick."""
    cfg = agent("hebbian", output_noise=0.0, **agent_options)
    learner = make_car_learner(cfg, modulation("wall_avoidance"), 1, BatchRNG(keys(1)),
                               walls=FakeTrack.walls)
    n = len(learning)
    y = np.random.default_rng(3).uniform(0, 1, (1, 11))
    sim = FakeSim([y] * (n + 1), [[[15, 12]]] * (n + 1), [[30.0]] * (n + 1), [[-1]] * (n + 1))
    weights, counters = [], []
    for on in learning:
        weights.append(learner.output.copy())
        counters.append(learner.rng.counter + np.uint64(1))  # output noise, weight noise, ...
        tick(learner, sim, np.array([on]))
        assert learner.modulation[0] == 0.0
    weights.append(learner.output.copy())
    return learner, weights, counters


def test_m_zero_learning_tick_changes_the_weights_by_exactly_the_noise():
    """Eq. 2-12: dW = eta m (2u - 1) x^T + xi with xi ~ U(-0.1, 0.1) on every learning tick,
    also when m = 0 (the default, as the thesis code); a learning-off tick changes nothing."""
    learner, weights, counters = _no_wall_ticks([True, False, True])
    key = learner.rng.keys[0]
    for k in (0, 2):
        xi = np.array([symmetric_noise(key, counters[k], j, 0.1) for j in range(11)])
        np.testing.assert_array_equal(weights[k + 1][0, 0], weights[k][0, 0] + xi)
    np.testing.assert_array_equal(weights[2], weights[1])  # learning off: no noise either


def test_noise_when_unmodulated_false_restores_no_update_at_m_zero():
    _, weights, _ = _no_wall_ticks([True, True], noise_when_unmodulated=False)
    np.testing.assert_array_equal(weights[2], weights[0])


def test_delayed_credit_ticks_without_a_due_sample_get_the_noise():
    """The first N ticks of an episode have no due sample: with the default, the layer still
    gets xi (a learning tick with m = 0); without it, nothing."""
    for option, moves in ((True, True), (False, False)):
        cfg = agent("hebbian", output_noise=0.0, noise_when_unmodulated=option)
        learner = make_car_learner(cfg, modulation("global_reward", horizon=3), 1,
                                   BatchRNG(keys(1)))
        sim = FakeSim([np.full((1, 11), 0.3)] * 3, [[[15, 12]]] * 3, [[0.0]] * 3, [[-1]] * 3)
        w = learner.output.copy()
        tick(learner, sim, np.array([True]))
        assert (not np.array_equal(learner.output, w)) == moves
