"""The tied-weight autoencoder of novelty-RAAHN (MSc thesis, sec. 2-2-2, eqs. 2-6 .. 2-11).

Encoder x_hat = s(W y) (eq. 2-6) with W of shape (n_features, n_inputs); the decoder uses
the same weights transposed. Each learning tick trains on ``samples_per_tick`` = 20
*distinct* experiences drawn uniformly at random from the novelty buffer (fewer when the
buffer holds fewer; the thesis code's net3.py ``train_several`` / agent_functions.py
``select_several``), one after the other, the weights changing after each sample (as in the
thesis code), each step followed by the +-10 cap (:func:`hebbrun.agents.rules.autoencoder_steps`).
No weight noise (the thesis' raahn settings give the autoencoder layer weight noise 0).
"""

from __future__ import annotations

import numba
import numpy as np
from numba import prange

from hebbrun.agents.novelty_buffer import PARALLEL_MIN_BATCH
from hebbrun.agents.rules import autoencoder_steps
from hebbrun.core.rng import uniform01_scalar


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

    Draws min(samples_per_tick, fill[b]) distinct buffer slots (:func:`distinct_sample_slots`
    with the seed's key and ``counter``) and learns them in that order with
    :func:`~hebbrun.agents.rules.autoencoder_steps` (eqs. 2-6 .. 2-11, the cap). Adds each
    sample's mean squared reconstruction error mean((y - y_hat)^2) to ``error_sum[b]`` and
    the number of samples to ``error_count[b]`` (the ``reconstruction_error`` diagnostic).

    Args:
        weights: (B, h, n). experiences: (B, capacity, n). fill: (B,). active: (B,) bool.
    """
    for b in prange(weights.shape[0]):
        n = fill[b]
        if not active[b] or n == 0:
            continue
        chosen = distinct_sample_slots(n, samples_per_tick, keys[b], counter)
        error_sum[b] = autoencoder_steps(weights[b], experiences[b], chosen, alpha, cap,
                                         error_sum[b])
        error_count[b] += chosen.shape[0]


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
