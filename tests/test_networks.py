"""The named equations (hebbrun.agents.rules) on hand-computed values, and the batched
layers built from them: propagation, eq. 2-12 with 2u-1, weight noise, the cap, init, the
episodic sum and the sign rule."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hebbrun.agents.networks import (
    LOGISTIC,
    SIGN,
    episode_hebbian_update,
    event_counter,
    finite_per_seed,
    frobenius_norm,
    init_weights,
    modulated_hebbian_update,
    propagate_layer,
)
from hebbrun.agents.rules import (
    capped,
    centred,
    coincidence,
    hebbian_term,
    logistic,
    logistic_delta,
    sign,
    summed_hebbian_term,
    symmetric_noise,
)
from hebbrun.core.rng import BatchRNG

KEYS = np.array([11, 22, 33], dtype=np.uint64)


def _rng() -> BatchRNG:
    return BatchRNG(KEYS)


def test_propagate_logistic_with_output_noise():
    w = np.array([[[1.0, -2.0]], [[0.5, 0.5]], [[0.0, 0.0]]])
    x = np.array([[1.0, 1.0], [2.0, 0.0], [3.0, 3.0]])
    out = np.zeros((3, 1))
    propagate_layer(w, x, out, LOGISTIC, np.zeros(3), KEYS, np.uint64(0))
    np.testing.assert_allclose(out[:, 0], [1 / (1 + math.e), 1 / (1 + math.exp(-1)), 0.5])
    noisy = np.zeros((3, 1))
    propagate_layer(w, x, noisy, LOGISTIC, np.full(3, 0.1), KEYS, np.uint64(7))
    rng = _rng()
    rng.counter = np.uint64(7)
    expected_noise = rng.uniform(-0.1, 0.1, (1,))  # the same stream as BatchRNG
    np.testing.assert_allclose(noisy - out, expected_noise, atol=1e-15)
    assert np.all(np.abs(noisy - out) <= 0.1)


def test_propagate_sign():
    w = np.array([[[1.0, -1.0], [-1.0, 0.0]]])
    out = np.zeros((1, 2))
    propagate_layer(w, np.array([[0.2, 0.5]]), out, SIGN, np.zeros(1), KEYS[:1], np.uint64(0))
    np.testing.assert_array_equal(out, [[-1.0, -1.0]])
    propagate_layer(w, np.array([[0.0, 0.0]]), out, SIGN, np.zeros(1), KEYS[:1], np.uint64(0))
    np.testing.assert_array_equal(out, [[1.0, 1.0]])  # sgn(0) = +1


def test_hebbian_rule_eq_2_12_hand_computed():
    """dW = eta*m*(2u-1)*x^T; no noise here; u = 0.8 -> 2u-1 = 0.6."""
    w = np.zeros((1, 1, 3))
    x = np.array([[1.0, 0.5, 0.0]])
    u = np.array([[0.8]])
    modulated_hebbian_update(w, x, u, np.array([0.5]), np.array([True]), 1.0, 0.0, 10.0,
                             KEYS[:1], np.uint64(0), True)
    np.testing.assert_allclose(w[0, 0], [0.5 * 0.6 * 1.0, 0.5 * 0.6 * 0.5, 0.0])
    # u < 0.5 unlearns: 2u - 1 = -0.8 for u = 0.1
    modulated_hebbian_update(w, x, np.array([[0.1]]), np.array([1.0]), np.array([True]), 1.0,
                             0.0, 10.0, KEYS[:1], np.uint64(0), True)
    np.testing.assert_allclose(w[0, 0], [0.3 - 0.8, 0.15 - 0.4, 0.0])


def test_hebbian_weight_noise_and_no_update_when_m_is_zero():
    w = np.zeros((3, 2, 2))
    x = np.ones((3, 2))
    u = np.full((3, 2), 0.5)  # 2u - 1 = 0: only the noise moves the weights
    m = np.array([1.0, 0.0, 1.0])
    active = np.array([True, True, False])
    modulated_hebbian_update(w, x, u, m, active, 1.0, 0.1, 10.0, KEYS, np.uint64(3), False)
    expected = np.array([symmetric_noise(KEYS[0], np.uint64(3), i, 0.1)
                         for i in range(4)]).reshape(2, 2)
    np.testing.assert_allclose(w[0], expected)
    assert np.all(w[1] == 0.0)  # m = 0 with noise_when_unmodulated off: no update, no noise
    assert np.all(w[2] == 0.0)  # learning off
    assert np.all(np.abs(w[0]) <= 0.1) and np.any(w[0] != 0)


def test_m_zero_learning_tick_adds_exactly_the_weight_noise():
    """Eq. 2-12 with m = 0 (the default): dW = xi, element i * n_in + j of the stream;
    a seed with learning off does not change."""
    w = np.array([[[0.3, -0.2], [1.0, 9.95]], [[0.5, 0.5], [0.5, 0.5]]])
    before = w.copy()
    x = np.array([[0.4, 0.9], [1.0, 1.0]])
    u = np.array([[0.8, 0.1], [0.9, 0.9]])
    modulated_hebbian_update(w, x, u, np.zeros(2), np.array([True, False]), 1.0, 0.1, 10.0,
                             KEYS[:2], np.uint64(6), True)
    xi = np.array([symmetric_noise(KEYS[0], np.uint64(6), i, 0.1)
                   for i in range(4)]).reshape(2, 2)
    np.testing.assert_array_equal(w[0], np.clip(before[0] + xi, -10.0, 10.0))
    np.testing.assert_array_equal(w[1], before[1])


def test_cap_sets_sign_times_ten():
    w = np.array([[[9.5, -9.5, 3.0]]])
    x = np.array([[1.0, 1.0, 1.0]])
    modulated_hebbian_update(w, x, np.array([[1.0]]), np.array([1.0]), np.array([True]), 1.0,
                             0.0, 10.0, KEYS[:1], np.uint64(0), True)
    np.testing.assert_array_equal(w[0, 0], [10.0, -8.5, 4.0])  # 10.5 -> 10
    modulated_hebbian_update(w, x, np.array([[0.0]]), np.array([2.0]), np.array([True]), 1.0,
                             0.0, 10.0, KEYS[:1], np.uint64(0), True)
    np.testing.assert_array_equal(w[0, 0], [8.0, -10.0, 2.0])  # -10.5 -> -10


def test_init_schemes():
    w = init_weights(_rng(), 5, 11, "uniform")
    bound = math.sqrt(6 / 16)
    assert w.shape == (3, 5, 11) and np.all(np.abs(w) <= bound)
    assert np.abs(w).max() > 0.8 * bound
    n = init_weights(BatchRNG(np.arange(50, dtype=np.uint64)), 20, 20, "normal")
    assert abs(n.mean()) < 0.05 and abs(n.std() - 1.0) < 0.05


def test_episode_sign_rule_hand_computed():
    """Sign rule: each sample adds +eta*m when signs agree, -eta*m otherwise."""
    w = np.zeros((1, 1, 2))
    pre = np.array([[[1.0, -1.0], [0.3, 2.0], [9.0, 9.0]]])  # third sample not recorded
    post = np.array([[[-0.4], [1.0], [1.0]]])
    episode_hebbian_update(w, pre, post, np.array([2]), np.array([0.5]), np.array([True]),
                           1.0, 0.0, 10.0, KEYS[:1], event_counter(np.array([0]), 0), True,
                           True)
    # sample 0: post -, pre (+,-) -> (-1, +1); sample 1: post +, pre (+,+) -> (+1, +1)
    np.testing.assert_allclose(w[0, 0], [0.5 * (-1 + 1), 0.5 * (1 + 1)])
    w2 = np.zeros((1, 1, 2))
    episode_hebbian_update(w2, pre, post, np.array([2]), np.array([0.5]), np.array([True]),
                           1.0, 0.0, 10.0, KEYS[:1], event_counter(np.array([0]), 0), False,
                           True)
    np.testing.assert_allclose(w2[0, 0], [0.5 * (-0.4 * 1 + 0.3), 0.5 * (0.4 + 2.0)])


def test_event_counters_do_not_collide_with_lockstep():
    c = event_counter(np.array([0, 1, 5]), 2)
    assert c.dtype == np.uint64 and np.all(c >= np.uint64(2**63))
    assert len(set(c.tolist())) == 3


def test_norms_and_finiteness():
    w = np.zeros((2, 2, 2))
    w[0] = [[3.0, 0.0], [0.0, 4.0]]
    np.testing.assert_allclose(frobenius_norm(w), [5.0, 0.0])
    w[1, 0, 0] = np.nan
    np.testing.assert_array_equal(finite_per_seed(w), [True, False])


def test_update_kernels_follow_the_named_eq_2_12_function_on_random_inputs():
    """One source per equation: the per-sample kernel's modulated term is hebbian_term of
    centred(u) (eq. 2-12), bit for bit; the episodic kernel sums the coincidences first
    (summed_hebbian_term), the same value to rounding for a one-sample episode."""
    rng = np.random.default_rng(5)
    B, n_out, n_in = 4, 2, 3
    w = rng.uniform(-1, 1, (B, n_out, n_in))
    x = rng.uniform(0, 1, (B, n_in))
    u = rng.uniform(-0.1, 1.1, (B, n_out))
    m = rng.uniform(-2, 2, B)
    expected = w + np.array([[[hebbian_term(0.7, m[b], centred(u[b, i]), x[b, j])
                               for j in range(n_in)] for i in range(n_out)] for b in range(B)])
    got = w.copy()
    modulated_hebbian_update(got, x, u, m, np.ones(B, bool), 0.7, 0.0, 1e9, KEYS[:1].repeat(4),
                             np.uint64(0), True)
    np.testing.assert_array_equal(got, expected)
    one = w.copy()  # an episode of one sample: the recorded post is 2u - 1
    episode_hebbian_update(one, x[:, None, :], centred(u)[:, None, :], np.ones(B, np.int64), m,
                           np.ones(B, bool), 0.7, 0.0, 1e9, KEYS[:1].repeat(4),
                           np.zeros(B, np.uint64), False, True)
    np.testing.assert_allclose(one, expected, rtol=1e-13, atol=1e-13)
    summed = w + np.array([[[summed_hebbian_term(0.7, m[b], coincidence(centred(u[b, i]),
                                                                        x[b, j]))
                             for j in range(n_in)] for i in range(n_out)] for b in range(B)])
    np.testing.assert_array_equal(one, summed)


# --------------------------------------------------------------------------- the equations


def test_logistic_hand_computed():
    """s(z) = 1 / (1 + e^-z) (eqs. 2-3, 2-6, 2-7): s(0) = 1/2, s(-z) = 1 - s(z)."""
    assert logistic(0.0) == 0.5
    assert logistic(1.0) == pytest.approx(0.7310585786300049, rel=1e-15)
    assert logistic(-1.0) == pytest.approx(1.0 - 0.7310585786300049, rel=1e-15)
    assert logistic(800.0) == 1.0 and logistic(-800.0) == 0.0  # saturates, no overflow error


def test_logistic_delta_hand_computed():
    """e s'(z) = e a (1 - a) at the output a (eqs. 2-9, 2-10): largest slope at a = 1/2."""
    assert logistic_delta(1.0, 0.5) == 0.25
    assert logistic_delta(0.5, 0.8) == pytest.approx(0.5 * 0.8 * 0.2)
    assert logistic_delta(2.0, 1.0) == 0.0 and logistic_delta(2.0, 0.0) == 0.0


def test_sign_and_centring():
    """sgn(0) = +1 (sec. 5-2); 2u - 1 maps the logistic's (0, 1) onto (-1, 1), 0.5 to 0
    (eq. 2-12), and the noisy range [-0.1, 1.1] onto [-1.2, 1.2]."""
    assert (sign(0.0), sign(-0.0), sign(3.0), sign(-1e-300)) == (1.0, 1.0, 1.0, -1.0)
    assert (centred(0.5), centred(1.0), centred(0.0)) == (0.0, 1.0, -1.0)
    np.testing.assert_allclose(centred(np.array([-0.1, 0.8, 1.1])), [-1.2, 0.6, 1.2])


def test_hebbian_term_on_a_2x2_example():
    """eta m (2u - 1) x^T of eq. 2-12 by hand: eta = 0.5, m = 2, u = (0.75, 0.25),
    x = (1, -2): 2u - 1 = (0.5, -0.5), so dW = [[0.5, -1], [-0.5, 1]]."""
    u, x = (0.75, 0.25), (1.0, -2.0)
    dw = [[hebbian_term(0.5, 2.0, centred(u[i]), x[j]) for j in range(2)] for i in range(2)]
    assert dw == [[0.5, -1.0], [-0.5, 1.0]]
    w = np.zeros((1, 2, 2))
    modulated_hebbian_update(w, np.array([x]), np.array([u]), np.array([2.0]), np.array([True]),
                             0.5, 0.0, 10.0, KEYS[:1], np.uint64(0), True)
    np.testing.assert_array_equal(w[0], [[0.5, -1.0], [-0.5, 1.0]])


def test_summed_hebbian_term_of_an_episode_hand_computed():
    """Eq. 2-12 summed over an episode (eq. 5-9): eta m sum_t post_t pre_t; posts 0.5, -1,
    pres 2, 3 with eta m = 0.1 * 2: 0.2 * (1 - 3) = -0.4."""
    total = coincidence(0.5, 2.0) + coincidence(-1.0, 3.0)
    assert total == -2.0
    assert summed_hebbian_term(0.1, 2.0, total) == pytest.approx(-0.4)


def test_symmetric_noise_is_the_batch_streams_uniform():
    """U(-a, a) of eqs. 2-3 and 2-12: element i of call c of seed b is BatchRNG.uniform's."""
    rng = BatchRNG(KEYS)
    rng.counter = np.uint64(4)
    expected = rng.uniform(-0.1, 0.1, (5,))
    got = np.array([[symmetric_noise(k, np.uint64(4), i, 0.1) for i in range(5)] for k in KEYS])
    np.testing.assert_array_equal(got, expected)
    assert np.all(np.abs(got) < 0.1)


def test_cap_keeps_nan_so_divergence_is_seen():
    assert (capped(10.5, 10.0), capped(-10.5, 10.0), capped(3.0, 10.0)) == (10.0, -10.0, 3.0)
    assert capped(math.inf, 10.0) == 10.0 and capped(-math.inf, 10.0) == -10.0
    assert math.isnan(capped(math.nan, 10.0))
