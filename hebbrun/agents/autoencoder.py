"""The tied-weight autoencoder of novelty-RAAHN (thesis 2-2-2, eqs. 2-6 .. 2-11).

Encoder x_hat = s(W y) (eq. 2-6) with W of shape (n_features, n_inputs); the decoder uses
the same weights transposed. Each learning tick trains on ``samples_per_tick`` = 20
*distinct* experiences drawn uniformly at random from the novelty buffer (fewer when the
buffer holds fewer; net3.py ``train_several`` / agent_functions.py ``select_several``),
one after the other, the weights changing after each sample (as in the thesis code), each
step followed by the +-10 cap. No weight noise (the thesis' raahn settings give the
autoencoder layer weight noise 0).
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numba import prange

from hebbrun.agents.networks import init_weights
from hebbrun.agents.novelty_buffer import PARALLEL_MIN_BATCH, BatchNoveltyBuffer
from hebbrun.core.rng import BatchRNG, uniform01_scalar


def encode(weights: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Eq. 2-6: x_hat = s(W y) for one sample (W: (h, n), y: (n,))."""
    return 1.0 / (1.0 + np.exp(-(weights * y[None, :]).sum(axis=1)))


def decode(weights: np.ndarray, x_hat: np.ndarray) -> np.ndarray:
    """Eq. 2-7: y_hat = s(W^T x_hat) for one sample."""
    return 1.0 / (1.0 + np.exp(-(weights * x_hat[:, None]).sum(axis=0)))


def autoencoder_delta(weights: np.ndarray, y: np.ndarray, alpha: float = 0.1) -> np.ndarray:
    """Eqs. 2-6 .. 2-11 for one sample (numpy reference of the numba kernel).

    x_hat = s(W y); y_hat = s(W^T x_hat); e = y - y_hat (2-8);
    d_y = e * s'(y_hat) (2-9); d_x = (W d_y) * s'(x_hat) (2-10);
    dW = alpha * (x_hat d_y^T + d_x y^T) (2-11), with s'(a) = a (1 - a).
    """
    x_hat = encode(weights, y)
    y_hat = decode(weights, x_hat)
    d_y = (y - y_hat) * y_hat * (1.0 - y_hat)
    d_x = (weights * d_y[None, :]).sum(axis=1) * x_hat * (1.0 - x_hat)
    return alpha * (np.outer(x_hat, d_y) + np.outer(d_x, y))


@numba.njit(cache=True)
def distinct_sample_slots(n, count, key, counter):
    """min(count, n) distinct slots of a buffer holding n, uniformly at random: a partial
    Fisher-Yates shuffle, draw t picking position t + floor(u_t (n - t)) of the remaining
    slots with u_t = uniform01_scalar(key, counter, t). Returns an int64 array."""
    order = np.arange(n)
    m = min(count, n)
    for t in range(m):
        pick = t + int(uniform01_scalar(key, counter, np.uint64(t)) * (n - t))
        if pick >= n:
            pick = n - 1
        slot = order[pick]
        order[pick] = order[t]
        order[t] = slot
    return order[:m]


def _sample_and_train_py(weights, experiences, fill, active, samples_per_tick, alpha, cap,
                     keys, counter, error_sum, error_count):
    """One autoencoder learning tick for every active seed, in place.

    Draws min(samples_per_tick, fill[b]) distinct buffer slots by a partial Fisher-Yates
    shuffle (draw t picks slot t + floor(u_t * (fill - t)) of the remaining ones, u_t =
    uniform01_scalar(keys[b], counter, t)) and applies eqs. 2-6 .. 2-11 to each in turn.
    Adds each sample's mean squared reconstruction error mean((y - y_hat)^2) to
    ``error_sum[b]`` and 1 to ``error_count[b]`` (the ``reconstruction_error`` diagnostic).

    Args:
        weights: (B, h, n). experiences: (B, capacity, n). fill: (B,). active: (B,) bool.
    """
    n_batch, n_hidden, n_in = weights.shape
    for b in prange(n_batch):
        n = fill[b]
        if not active[b] or n == 0:
            continue
        chosen = distinct_sample_slots(n, samples_per_tick, keys[b], counter)
        x_hat = np.empty(n_hidden)
        y_hat = np.empty(n_in)
        d_y = np.empty(n_in)
        d_x = np.empty(n_hidden)
        W = weights[b]
        for t in range(chosen.shape[0]):
            y = experiences[b, chosen[t]]
            for i in range(n_hidden):  # eq. 2-6
                z = 0.0
                for j in range(n_in):
                    z += W[i, j] * y[j]
                x_hat[i] = 1.0 / (1.0 + math.exp(-z))
            squared_error = 0.0
            for j in range(n_in):  # eqs. 2-7, 2-8, 2-9
                z = 0.0
                for i in range(n_hidden):
                    z += W[i, j] * x_hat[i]
                y_hat[j] = 1.0 / (1.0 + math.exp(-z))
                error = y[j] - y_hat[j]
                squared_error += error * error
                d_y[j] = error * y_hat[j] * (1.0 - y_hat[j])
            for i in range(n_hidden):  # eq. 2-10
                z = 0.0
                for j in range(n_in):
                    z += W[i, j] * d_y[j]
                d_x[i] = z * x_hat[i] * (1.0 - x_hat[i])
            for i in range(n_hidden):  # eq. 2-11 and the cap
                for j in range(n_in):
                    w = W[i, j] + alpha * (x_hat[i] * d_y[j] + d_x[i] * y[j])
                    W[i, j] = min(cap, max(-cap, w))
            error_sum[b] += squared_error / n_in
            error_count[b] += 1


_sample_and_train_parallel = numba.njit(cache=True, parallel=True)(_sample_and_train_py)
_sample_and_train_serial = numba.njit(cache=True)(_sample_and_train_py)


def sample_and_train(weights, experiences, fill, active, samples_per_tick, alpha, cap,
                     keys, counter, error_sum, error_count) -> None:
    """One autoencoder learning tick (eqs. 2-6 .. 2-11) for every active seed, in place:
    see :func:`_sample_and_train_py` (serial kernel for small batches, prange otherwise)."""
    kernel = (_sample_and_train_parallel if weights.shape[0] >= PARALLEL_MIN_BATCH
              else _sample_and_train_serial)
    kernel(weights, experiences, fill, active, samples_per_tick, alpha, cap, keys, counter,
           error_sum, error_count)


def make_feature_layer(agent_cfg, rng: BatchRNG, batch_size: int, observation_dim: int
                       ) -> tuple[np.ndarray, BatchNoveltyBuffer, float, int]:
    """The novelty-RAAHN feature layer of B seeds from an agent config: tied autoencoder
    weights (B, features, observation_dim), its novelty buffer, alpha and the samples
    trained per tick (shared by the car learner and the car structure on cart-pole)."""
    weights = init_weights(rng, int(agent_cfg.features), observation_dim, str(agent_cfg.init))
    buffer = BatchNoveltyBuffer(batch_size, int(agent_cfg.buffer_capacity),
                                int(agent_cfg.novelty_neighbours), observation_dim)
    return weights, buffer, float(agent_cfg.autoencoder_rate), int(agent_cfg.samples_per_tick)

