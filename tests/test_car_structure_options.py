"""Options of the car structure that separate wiring from learning: centred inputs and a bias
input (``agent.input_centring``, ``agent.bias_input``), and the novelty-RAAHN ablations
(``agent.encoder_learning: false``, ``agent.buffer: fifo``)."""

from __future__ import annotations

import numpy as np
import pytest
from omegaconf import OmegaConf

from hebbrun.agents.car_learner import preprocess
from hebbrun.agents.hebbian_network import presynaptic_input
from hebbrun.agents.lqr import LQRConfig, LQRController
from hebbrun.agents.novelty_buffer import FifoBuffer
from hebbrun.core.config import validate_node
from hebbrun.core.declarations import Feedback, Signals, env_declaration
from hebbrun.core.rng import BatchRNG
from hebbrun.engine.assembly import build_learner
from hebbrun.protocols.drivers import evaluate_episodes, vector_env

START = {"theta0": 0.05, "phi0": 0.05}
EPISODES = 20
HORIZON = 500


def _pendulum():
    return env_declaration(OmegaConf.create({"name": "double_pendulum", **START}))


def _learner(env, batch, modulation="none", **agent):
    agent_cfg = validate_node("agent", OmegaConf.create({"name": "hebbian", **agent}))
    mod_cfg = validate_node("modulation", OmegaConf.create({"name": modulation}))
    return build_learner(agent_cfg, mod_cfg, env, batch,
                         BatchRNG(np.arange(1, batch + 1, dtype=np.uint64)))


def _lqr_weights(env, bias: bool, magnitude: float = 10.0) -> np.ndarray:
    """w_i = -c K_i / scale_i, so that w (scale (.) s) = -c K s (the LQR force times c > 0),
    c such that the largest |w_i| is ``magnitude`` (the weight cap: eq. 2-12 can reach it);
    with ``bias`` the bias weight -(1/2) sum_i w_i cancels the preprocessing's offsets."""
    a, b, dt = env.linear_model()
    gain = LQRController(a, b, dt, LQRConfig()).gain[0]
    scale, offset = env.preprocessing
    np.testing.assert_array_equal(offset, 0.5)  # v / (2h) + 1/2
    w = -gain / scale
    w *= magnitude / np.abs(w).max()
    return np.append(w, -0.5 * w.sum()) if bias else w


def _drive(learner, env):
    """``EPISODES`` episodes through learner.act with learning off (its output noise on)."""
    off = np.zeros(learner.batch_size, dtype=bool)
    return evaluate_episodes(lambda obs: learner.act(obs, off), vector_env(env, EPISODES),
                             seed=0)


def test_presynaptic_input_centres_and_appends_the_bias():
    x = np.array([[0.0, 0.5, 1.0], [0.25, 0.75, 0.1]])
    np.testing.assert_array_equal(presynaptic_input(x, False, False), x)
    np.testing.assert_allclose(presynaptic_input(x, True, False),
                               [[-0.5, 0.0, 0.5], [-0.25, 0.25, -0.4]])
    np.testing.assert_allclose(presynaptic_input(x, False, True),
                               [[0.0, 0.5, 1.0, 1.0], [0.25, 0.75, 0.1, 1.0]])
    np.testing.assert_allclose(presynaptic_input(x, True, True),
                               [[-0.5, 0.0, 0.5, 1.0], [-0.25, 0.25, -0.4, 1.0]])


@pytest.mark.parametrize("option", ["bias_input", "input_centring"])
def test_lqr_weights_balance_through_the_structure_with_bias_or_centring(option):
    env = _pendulum()
    learner = _learner(env, EPISODES, **{option: True})
    w = _lqr_weights(env, bias=option == "bias_input")
    assert learner.output.shape == (EPISODES, 1, w.size)
    assert np.abs(w).max() <= learner.config.weight_cap  # inside the reachable weights
    learner.output[:] = w
    result = _drive(learner, env)
    assert result["balanced"].all()
    assert (result["length"] == HORIZON).all()
    # the deterministic policy (no output noise) is the bang-bang LQR exactly
    states = np.random.default_rng(3).uniform(-0.05, 0.05, (200, 6))
    lqr = LQRController(*env.linear_model(), LQRConfig())
    np.testing.assert_array_equal(learner.policy(0)(states), lqr.act(states))


def test_the_same_weights_without_bias_or_centring_are_a_constant_push():
    env = _pendulum()
    learner = _learner(env, EPISODES)
    learner.output[:] = _lqr_weights(env, bias=False)
    # the thesis wiring adds (1/2) sum_i w_i to the drive: one action wherever the rods are
    states = np.random.default_rng(3).uniform(-0.05, 0.05, (200, 6))
    actions = learner.policy(0)(states)
    assert len(set(actions.tolist())) == 1
    result = _drive(learner, env)
    assert not result["balanced"].any()
    assert result["length"].max() < 50


def test_bias_weight_learns_with_eq_2_12_like_every_weight():
    """One learning tick of eq. 2-12 with m = 1 on the bias input 1: dw_b = eta (2u - 1)."""
    from hebbrun.agents.hebbian_network import HebbianConfig, HebbianNetwork

    config = HebbianConfig(bias_input=True, input_centring=True, weight_noise=0.0,
                           output_noise=0.0)
    net = HebbianNetwork(config, BatchRNG(np.array([7], dtype=np.uint64)), 1, 4, 1, False)
    assert net.output.shape == (1, 1, 5)
    before = net.output.copy()
    x = np.array([[0.5, 1.0, 0.0, 0.75]])
    keys, counter = BatchRNG(np.array([7], dtype=np.uint64)).next_counters()
    pre = net.propagate(x, np.ones(1, bool), keys, counter).copy()
    np.testing.assert_allclose(pre, [[0.0, 0.5, -0.5, 0.25, 1.0]])
    u = 1.0 / (1.0 + np.exp(-(before[0, 0] @ pre[0])))
    np.testing.assert_allclose(net.outputs, [[u]])
    net.learn_sample(pre, net.outputs, np.ones(1), np.ones(1, bool), keys, counter)
    np.testing.assert_allclose(net.output[0, 0] - before[0, 0], 1.0 * (2 * u - 1) * pre[0])


def test_options_default_to_the_thesis_wiring():
    env = _pendulum()
    learner = _learner(env, 2)
    assert learner.output.shape == (2, 1, 6)
    assert learner.network.presynaptic is None


# ---------------------------------------------------------------- novelty-RAAHN ablations


def _raahn(batch=2, **agent):
    """novelty-RAAHN on the pendulum's 6 preprocessed inputs, unmodulated (m = 0: the output
    layer moves by eq. 2-12's weight noise alone, the autoencoder by eqs. 2-6 .. 2-11)."""
    agent_cfg = validate_node("agent", OmegaConf.create({"name": "raahn", **agent}))
    mod_cfg = validate_node("modulation", OmegaConf.create({"name": "none"}))
    return build_learner(agent_cfg, mod_cfg, _pendulum(), batch,
                         BatchRNG(np.arange(1, batch + 1, dtype=np.uint64)))


def _tick(learner, rng):
    obs = rng.uniform(-0.1, 0.1, (learner.batch_size, 6))
    learning = np.ones(learner.batch_size, dtype=bool)
    learner.act(obs, learning)
    learner.observe(Feedback(before=Signals(obs), after=Signals(obs),
                             reward=np.ones(learner.batch_size)), learning)


def test_frozen_encoder_keeps_its_random_weights_while_the_output_layer_learns():
    rng = np.random.default_rng(0)
    frozen, learning = _raahn(encoder_learning=False), _raahn()
    np.testing.assert_array_equal(frozen.encoder, learning.encoder)  # same random start
    start_encoder, start_output = frozen.encoder.copy(), frozen.output.copy()
    for _ in range(30):
        _tick(frozen, np.random.default_rng(rng.integers(1 << 30)))
    np.testing.assert_array_equal(frozen.encoder, start_encoder)
    assert not np.array_equal(frozen.output, start_output)
    assert (frozen.novelty_buffer.fill == 30).all()
    for _ in range(30):
        _tick(learning, np.random.default_rng(rng.integers(1 << 30)))
    assert not np.array_equal(learning.encoder, start_encoder)  # the thesis: it learns


def test_fifo_buffer_keeps_the_most_recent_in_arrival_order():
    buffer = FifoBuffer(2, 3, 1)
    for value in range(1, 8):
        buffer.add(np.array([[value], [10 * value]], dtype=float),
                   np.array([True, value % 2 == 1]))
    np.testing.assert_array_equal(buffer.fill, [3, 3])
    np.testing.assert_array_equal(buffer.ordered(0)[:, 0], [5, 6, 7])  # oldest first
    np.testing.assert_array_equal(buffer.ordered(1)[:, 0], [30, 50, 70])  # odd ticks only
    np.testing.assert_array_equal(buffer.experiences[0, :, 0], [7, 5, 6])  # ring slots
    assert buffer.next_slot[0] == 1
    part = FifoBuffer(1, 5, 2)
    part.add(np.array([[1.0, 2.0]]))
    part.add(np.array([[3.0, 4.0]]))
    np.testing.assert_array_equal(part.ordered(0), [[1.0, 2.0], [3.0, 4.0]])


def test_raahn_with_a_fifo_buffer_stores_every_offer_and_saves_its_state():
    rng = np.random.default_rng(1)
    learner = _raahn(buffer="fifo", buffer_capacity=4)
    assert isinstance(learner.novelty_buffer, FifoBuffer)
    offers = []
    for _ in range(6):
        obs = rng.uniform(-0.1, 0.1, (2, 6))
        offers.append(preprocess(obs, *learner.preprocessing))
        learner.act(obs, np.ones(2, dtype=bool))
    np.testing.assert_array_equal(learner.novelty_buffer.ordered(1), np.stack(offers[2:])[:, 1])
    state = learner.state_dict()
    assert {"buffer_experiences", "buffer_fill", "buffer_next_slot"} <= set(state)
    other = _raahn(buffer="fifo", buffer_capacity=4)
    other.load_state_dict(state)
    np.testing.assert_array_equal(other.novelty_buffer.ordered(0),
                                  learner.novelty_buffer.ordered(0))
    state["buffer_next_slot"] = np.array([0, 4])
    with pytest.raises(ValueError, match=r"buffer_next_slot: values must lie in 0 \.\. 3"):
        other.load_state_dict(state)


@pytest.mark.parametrize(("agent", "message"), [
    ({"name": "raahn", "buffer": "lifo"}, "agent.buffer: 'lifo' is not one of 'novelty', 'fifo'"),
    ({"name": "hebbian", "bias_input": "maybe"},
     "agent.bias_input: must be true or false, got 'maybe'"),
    ({"name": "hebbian", "encoder_learning": False},
     "agent.encoder_learning: unknown key for agent 'hebbian' (accepts: name, learning_rate, "
     "output_noise, eval_output_noise, weight_noise, noise_when_unmodulated, weight_cap, init, "
     "input_centring, bias_input)"),
])
def test_bad_option_values_are_refused_in_one_line(agent, message):
    from hebbrun.core.config import ConfigError

    with pytest.raises(ConfigError) as refused:
        validate_node("agent", OmegaConf.create(agent))
    assert str(refused.value) == message
