"""Tied-weight autoencoder, eqs. 2-6 .. 2-11, and its sampling of the novelty buffer."""

from __future__ import annotations

import numpy as np

from hebbrun.agents.autoencoder import distinct_sample_slots, sample_and_train
from hebbrun.agents.novelty_buffer import BatchNoveltyBuffer
from hebbrun.agents.rules import autoencoder_steps, logistic, logistic_delta


def steps(weights: np.ndarray, samples: np.ndarray, alpha: float, cap: float = 10.0):
    """autoencoder_steps on a copy of W over every row of ``samples`` in order; returns
    (new W, summed per-sample errors)."""
    W = weights.copy()
    error = autoencoder_steps(W, samples, np.arange(len(samples)), alpha, cap, 0.0)
    return W, error


def test_step_hand_computed_one_feature():
    """1 feature, 2 inputs, W = [[1, -1]], y = (1, 0), alpha = 0.1, each equation by hand."""
    W = np.array([[1.0, -1.0]])
    y = np.array([1.0, 0.0])
    x_hat = logistic(1.0 * 1.0 + -1.0 * 0.0)  # eq. 2-6
    y_hat = np.array([logistic(x_hat), logistic(-x_hat)])  # eq. 2-7: W^T x_hat
    e = y - y_hat  # eq. 2-8
    d_y = np.array([logistic_delta(e[0], y_hat[0]), logistic_delta(e[1], y_hat[1])])  # 2-9
    d_x = logistic_delta(1.0 * d_y[0] + -1.0 * d_y[1], x_hat)  # eq. 2-10: (W d_y) s'(x_hat)
    expected = W + 0.1 * (x_hat * d_y + d_x * y)  # eq. 2-11
    new, error = steps(W, y[None], 0.1)
    np.testing.assert_array_equal(new, expected)
    assert error == (e[0] ** 2 + e[1] ** 2) / 2
    # the numbers: s(1) = 0.7311, y_hat = (0.6750, 0.3250)
    np.testing.assert_allclose(y_hat, [0.67503752, 0.32496248], rtol=1e-7)


def test_steps_follow_one_another_and_add_the_errors():
    """Two samples: the second step starts from the weights the first left; the errors add
    to the running sum one sample at a time."""
    rng = np.random.default_rng(3)
    W = rng.uniform(-0.5, 0.5, (5, 11))
    samples = rng.uniform(0, 1, (2, 11))
    first, error_first = steps(W, samples[:1], 0.1)
    second, error_second = steps(first, samples[1:], 0.1)
    both = W.copy()
    total = autoencoder_steps(both, samples, np.array([0, 1]), 0.1, 10.0, 2.5)
    np.testing.assert_array_equal(both, second)
    assert total == (2.5 + error_first) + error_second


def test_step_caps_every_weight():
    """A step that would take weights past +-10 leaves them at sign * 10 (sec. 2-2-2)."""
    W = np.random.default_rng(2).uniform(-0.5, 0.5, (5, 11))
    y = np.linspace(0, 1, 11)[None]
    free, _ = steps(W, y, 1e4, cap=np.inf)
    new, _ = steps(W, y, 1e4)
    assert np.abs(free).max() > 10.0
    np.testing.assert_array_equal(new, np.clip(free, -10.0, 10.0))


def test_kernel_is_the_steps_on_the_drawn_slots():
    """One learning tick = autoencoder_steps on the distinct slots drawn for the seed, in
    that order (bit for bit); fewer than 20 stored: every one once."""
    rng = np.random.default_rng(0)
    W = rng.normal(size=(1, 5, 11))
    buffer = BatchNoveltyBuffer(1, capacity=3, k=2, dim=11)
    for x in rng.uniform(0, 1, (3, 11)):
        buffer.add(x[None])
    keys = np.array([99], dtype=np.uint64)
    err_sum, err_count = np.zeros(1), np.zeros(1, dtype=np.int64)
    W_kernel = W.copy()
    sample_and_train(W_kernel, buffer.experiences, buffer.fill, np.array([True]), 20, 0.1,
                     10.0, keys, np.uint64(5), err_sum, err_count)
    assert err_count[0] == 3
    slots = distinct_sample_slots(3, 20, keys[0], np.uint64(5))
    assert sorted(slots.tolist()) == [0, 1, 2]
    reference, errors = steps(W[0], buffer.experiences[0, slots], 0.1)
    np.testing.assert_array_equal(W_kernel[0], reference)
    assert err_sum[0] == errors


def test_twenty_distinct_samples_and_learning_reduces_error():
    rng = np.random.default_rng(1)
    buffer = BatchNoveltyBuffer(2, capacity=100, k=5, dim=11)
    for _ in range(100):
        buffer.add(np.round(rng.uniform(0, 1, (2, 11)) ** 3, 3))
    W = rng.uniform(-0.6, 0.6, (2, 5, 11))
    keys = np.array([1, 2], dtype=np.uint64)
    errors = []
    for tick in range(300):
        err_sum, err_count = np.zeros(2), np.zeros(2, dtype=np.int64)
        sample_and_train(W, buffer.experiences, buffer.fill, np.array([True, tick < 0]), 20,
                         0.1, 10.0, keys, np.uint64(tick), err_sum, err_count)
        assert err_count.tolist() == [20, 0]  # 20 samples for the learning seed only
        errors.append(err_sum[0] / 20)
    assert np.mean(errors[-20:]) < np.mean(errors[:20])


def test_distinct_sampling():
    key = np.uint64(3)
    for counter in range(50):
        slots = distinct_sample_slots(500, 20, key, np.uint64(counter))
        assert len(slots) == 20 and len(set(slots.tolist())) == 20
        assert slots.min() >= 0 and slots.max() < 500
    assert sorted(distinct_sample_slots(7, 20, key, np.uint64(0)).tolist()) == list(range(7))
    # uniform: every slot of 30 is about equally likely
    counts = np.zeros(30)
    for counter in range(3000):
        counts[distinct_sample_slots(30, 5, key, np.uint64(counter))] += 1
    assert counts.min() > 0.8 * 500 and counts.max() < 1.2 * 500
