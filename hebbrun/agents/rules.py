"""The equations of the Hebbian learners, one function each (MSc thesis numbering).

Every kernel of :mod:`hebbrun.agents.networks`, :mod:`hebbrun.agents.autoencoder` and
:mod:`hebbrun.agents.sign_net` computes these quantities by calling the functions here, and
the tests compute their reference values with the same functions (or with numbers worked
out by hand), so an equation has exactly one implementation.

All functions are numba ``njit(inline="always")``: inlined into the kernels (no call
overhead in the inner loops) and callable from Python with scalars, giving the same bits as
inside a kernel. The scalar ``exp`` here is libm's; numpy's vectorised ``exp`` differs from
it in the last bit for a few per cent of inputs, which is why no numpy twin of the logistic
exists: anything that needs the logistic outside a kernel calls this one.

Index of the equations:

- :func:`logistic`: the unit s(z) of eqs. 2-3 (outputs), 2-6 (encoder), 2-7 (decoder);
- :func:`logistic_delta`: e s'(z) = e a (1 - a), the deltas of eqs. 2-9, 2-10;
- :func:`sign`: the sign activation of the cart-pole sign network (sec. 5-2), sgn(0) = +1;
- :func:`centred`: the postsynaptic normalisation 2u - 1 of eq. 2-12;
- :func:`symmetric_noise`: the output noise of eq. 2-3 and the weight noise xi of eq. 2-12;
- :func:`capped`: the weight cap +-w_max (sec. 2-2-2, after eq. 2-11);
- :func:`hebbian_term`: eta m post pre, the modulated Hebbian term of eq. 2-12 for one weight;
- :func:`coincidence` and :func:`summed_hebbian_term`: eq. 2-12 summed over an episode
  (the episodic modulation of eqs. 5-7 .. 5-9);
- :func:`experience_distance` and :func:`novelty_score`: the novelty of eq. 2-5;
- :func:`autoencoder_steps`: eqs. 2-6 .. 2-11 and the cap, sample after sample.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from hebbrun.core.rng import scaled_uniform_kernel, uniform01_scalar


@numba.njit(cache=True, inline="always")
def logistic(z):
    """s(z) = 1 / (1 + e^-z), the unit of eqs. 2-3 (Hebbian outputs), 2-6 (encoder) and 2-7
    (decoder); s(0) = 0.5. Scalar."""
    return 1.0 / (1.0 + math.exp(-z))


@numba.njit(cache=True, inline="always")
def logistic_delta(error, output):
    """e s'(z) = e a (1 - a): the error e of a logistic unit with output a = s(z) times the
    logistic's derivative there, the deltas of eqs. 2-9 and 2-10. Evaluated left to right,
    (e a)(1 - a)."""
    return error * output * (1.0 - output)


@numba.njit(cache=True, inline="always")
def sign(value):
    """sgn(v) = +1 for v >= 0, else -1: the hidden units of the sign network and its sign
    rule (MSc thesis, sec. 5-2; sgn(0) = +1 so that every unit has a sign)."""
    return 1.0 if value >= 0.0 else -1.0


@numba.njit(cache=True, inline="always")
def centred(u):
    """2u - 1, the postsynaptic normalisation of eq. 2-12: a logistic output above 0.5
    strengthens the weights of active inputs, below 0.5 weakens them (scalars or arrays)."""
    return 2.0 * u - 1.0


@numba.njit(cache=True, inline="always")
def symmetric_noise(key, counter, index, magnitude):
    """U(-a, a) with a = ``magnitude``: the output noise of eq. 2-3 and the weight noise xi of
    eq. 2-12. Element ``index`` of call ``counter`` of the seed's stream ``key``, the same
    number as ``BatchRNG.uniform(-a, a)`` gives there."""
    return scaled_uniform_kernel(-magnitude, magnitude,
                                 uniform01_scalar(key, counter, np.uint64(index)))


@numba.njit(cache=True, inline="always")
def capped(value, cap):
    """The weight cap (MSc thesis, sec. 2-2-2, after eq. 2-11): a weight that would cross
    +-cap becomes sign * cap. NaN stays NaN, so a diverged seed is detected, not hidden."""
    if value > cap:
        return cap
    if value < -cap:
        return -cap
    return value


@numba.njit(cache=True, inline="always")
def hebbian_term(learning_rate, modulation, post, pre):
    """eta m post pre: the modulated Hebbian term of eq. 2-12 for one weight and one sample.

    ``post`` is the centred postsynaptic output 2u - 1 (:func:`centred`; under the sign rule
    of sec. 5-2 its sign, and ``pre`` the presynaptic sign). Evaluated left to right,
    ((eta m) post) pre. The weight noise and the cap are applied by the update kernels.
    """
    return learning_rate * modulation * post * pre


@numba.njit(cache=True, inline="always")
def coincidence(post, pre):
    """post pre, the Hebbian coincidence of one recorded sample, summed over an episode by
    the episodic update (:func:`summed_hebbian_term`)."""
    return post * pre


@numba.njit(cache=True, inline="always")
def summed_hebbian_term(learning_rate, modulation, coincidence_sum):
    """eta m sum_t post_t pre_t: eq. 2-12 summed over an episode's samples with the
    episode's one modulation (episodic modulation, eqs. 5-7 .. 5-9).

    The coincidences are summed first and scaled once, (eta m) sum_t (post_t pre_t); this
    rounds differently from summing :func:`hebbian_term` per sample, and it is the order the
    episodic results were produced with.
    """
    return learning_rate * modulation * coincidence_sum


@numba.njit(cache=True, inline="always")
def experience_distance(a, b):
    """d = ||a - b||_2 between two experiences (eq. 2-5): the square root of the sum of
    squared differences, summed in index order (so every path gets the same bits)."""
    total = 0.0
    for d in range(a.shape[0]):
        diff = a[d] - b[d]
        total += diff * diff
    return math.sqrt(total)


@numba.njit(cache=True, inline="always")
def novelty_score(sorted_distances, count, k):
    """The novelty of an experience (eq. 2-5): the sum of its distances to its k nearest
    other experiences, added in ascending order; ``sorted_distances[:count]`` are its
    smallest distances, ascending (with fewer than k others, all of them are summed)."""
    total = 0.0
    for t in range(min(k, count)):
        total += sorted_distances[t]
    return total


@numba.njit(cache=True, inline="always")
def autoencoder_steps(weights, experiences, order, alpha, cap, error_sum):
    """The tied-weight autoencoder's steps, eqs. 2-6 .. 2-11 and the cap, on the samples
    ``experiences[order[0]]``, ``experiences[order[1]]``, ... one after the other, in place.

    For each sample y: x_hat = s(W y) (2-6); y_hat = s(W^T x_hat) (2-7); e = y - y_hat
    (2-8); d_y = e s'(y_hat) (2-9); d_x = (W d_y) s'(x_hat) (2-10) (:func:`logistic_delta`);
    W <- cap(W + alpha (x_hat d_y^T + d_x y^T)) (2-11), so the next sample sees the changed
    weights (as the thesis code trains).

    Args:
        weights: W, (n_hidden, n_in), updated in place.
        experiences: (n, n_in) stored samples. order: the slots to learn, in order.
        alpha: the autoencoder's learning rate. cap: the weight cap.
        error_sum: a running sum of reconstruction errors.

    Returns:
        ``error_sum`` plus each sample's mean squared reconstruction error
        mean((y - y_hat)^2), added one sample at a time.
    """
    # One call per seed and tick, not per sample: every array an inlined call receives costs
    # reference counting, which per sample made the autoencoder tick ~10 % slower.
    n_hidden, n_in = weights.shape
    x_hat, y_hat = np.empty(n_hidden), np.empty(n_in)
    d_y, d_x = np.empty(n_in), np.empty(n_hidden)
    for t in range(order.shape[0]):
        y = experiences[order[t]]
        for i in range(n_hidden):  # eq. 2-6
            z = 0.0
            for j in range(n_in):
                z += weights[i, j] * y[j]
            x_hat[i] = logistic(z)
        squared_error = 0.0
        for j in range(n_in):  # eqs. 2-7, 2-8, 2-9
            z = 0.0
            for i in range(n_hidden):
                z += weights[i, j] * x_hat[i]
            y_hat[j] = logistic(z)
            error = y[j] - y_hat[j]
            squared_error += error * error
            d_y[j] = logistic_delta(error, y_hat[j])
        for i in range(n_hidden):  # eq. 2-10
            z = 0.0
            for j in range(n_in):
                z += weights[i, j] * d_y[j]
            d_x[i] = logistic_delta(z, x_hat[i])
        for i in range(n_hidden):  # eq. 2-11 and the cap
            for j in range(n_in):
                weights[i, j] = capped(
                    weights[i, j] + alpha * (x_hat[i] * d_y[j] + d_x[i] * y[j]), cap)
        error_sum += squared_error / n_in
    return error_sum
