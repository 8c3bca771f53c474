"""Batched layers of the Hebbian networks: initialisation, propagation (eq. 2-3), the
modulated Hebbian rule (eq. 2-12) per sample and summed over an episode (eq. 5-9), and the
sign rule of the cart-pole sign network (MSc thesis, sec. 5-2).

Every array has a leading batch axis B (one entry per seed). Weights of a layer are stored
as ``(B, n_out, n_in)``; there is no bias (MSc thesis, sec. 2-2-1). All arithmetic is
explicit loops in numba kernels (no BLAS), so a seed's numbers do not depend on the batch it
runs in. The equations themselves (the logistic, 2u - 1, the Hebbian term, the noise, the
cap) are the functions of :mod:`hebbrun.agents.rules`.

Randomness: every kernel that draws takes the per-seed ``keys`` and one ``counter`` from
:meth:`hebbrun.core.rng.BatchRNG.next_counters`; element ``i`` of seed ``b`` is
``uniform01_scalar(keys[b], counter, i)``, the same number :meth:`BatchRNG.random` would give.
Draws of masked-out seeds are simply not looked at (the counter advances for everyone).
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numba import prange

from hebbrun.agents.rules import (
    capped,
    centred,
    coincidence,
    hebbian_term,
    logistic,
    sign,
    summed_hebbian_term,
    symmetric_noise,
)
from hebbrun.core.rng import BatchRNG

#: layer activations of :func:`propagate_layer`
LOGISTIC = 0
SIGN = 1


def init_weights(rng: BatchRNG, n_out: int, n_in: int, scheme: str) -> np.ndarray:
    """Initial weights of one layer for the whole batch, shape (B, n_out, n_in).

    Args:
        rng: the batch's random streams (one draw call, lockstep).
        n_out, n_in: layer size.
        scheme: the agent's ``init``: ``"uniform"``: U(-r, r) with r = sqrt(6 / (n_in +
            n_out)) (the thesis code's net3.py ``init_weights``); ``"normal"``: N(0, 1)
            (MSc thesis, Algorithms 1 and 2).
    """
    if scheme == "uniform":
        bound = math.sqrt(6.0 / (n_in + n_out))
        return rng.uniform(-bound, bound, (n_out, n_in))
    if scheme == "normal":
        return rng.normal((n_out, n_in))
    raise ValueError(f"unknown weight init '{scheme}' (uniform | normal)")


@numba.njit(cache=True)
def propagate_layer(weights, inputs, outputs, activation, noise_magnitude, keys, counter):
    """outputs[b] = f(W[b] @ inputs[b]) + U(-a_b, a_b) per output (eq. 2-3, output noise);
    f is the logistic or the sign of :mod:`hebbrun.agents.rules`.

    Args:
        weights: (B, n_out, n_in). inputs: (B, n_in). outputs: (B, n_out), written.
        activation: LOGISTIC or SIGN. noise_magnitude: (B,) output noise a_b (0: none).
        keys, counter: from ``BatchRNG.next_counters()``; output i uses element index i.
    """
    n_batch, n_out, n_in = weights.shape
    for b in range(n_batch):
        for i in range(n_out):
            z = 0.0
            for j in range(n_in):
                z += weights[b, i, j] * inputs[b, j]
            value = logistic(z) if activation == LOGISTIC else sign(z)
            if noise_magnitude[b] > 0.0:
                value += symmetric_noise(keys[b], counter, i, noise_magnitude[b])
            outputs[b, i] = value


def propagate_frozen(layers: list[np.ndarray], activations: list[int],
                     observations: np.ndarray) -> np.ndarray:
    """N observations through one seed's layers, no output noise (a frozen policy).

    Args:
        layers: one seed's weights per layer, each (n_out, n_in).
        activations: LOGISTIC or SIGN per layer.
        observations: (N, n_in), already preprocessed.

    Returns:
        (N, n_out) of the last layer; the same numbers :func:`propagate_layer` gives.
    """
    x = np.ascontiguousarray(observations, dtype=np.float64)
    n = x.shape[0]
    zero, keys = np.zeros(n), np.zeros(n, dtype=np.uint64)
    for weights, activation in zip(layers, activations, strict=True):
        out = np.zeros((n, weights.shape[0]))
        propagate_layer(np.ascontiguousarray(np.broadcast_to(weights, (n, *weights.shape))),
                        x, out, activation, zero, keys, np.uint64(0))
        x = out
    return x


@numba.njit(cache=True)
def modulated_hebbian_update(
    weights, presynaptic, postsynaptic, modulation, active, learning_rate, weight_noise, cap,
    keys, counter, noise_when_unmodulated,
):
    """The modulated Hebbian rule with postsynaptic normalisation, eq. 2-12, in place.

    For each seed b with ``active[b]`` (a learning tick):
    dW = eta * m * (2u - 1) x^T + xi (:func:`~hebbrun.agents.rules.hebbian_term` of
    :func:`~hebbrun.agents.rules.centred` u), xi ~ U(-weight_noise, weight_noise) per weight,
    then the cap (a weight that would cross +-cap becomes sign*cap). With m = 0 only the noise
    moves the weights (eq. 2-12 and the thesis code: the noise is part of every update);
    ``noise_when_unmodulated=False`` skips m = 0 entirely instead (no noise either).

    Args:
        weights: (B, n_out, n_in). presynaptic x: (B, n_in). postsynaptic u: (B, n_out)
            (the outputs including their output noise, in [-0.1, 1.1]).
        modulation: (B,). active: (B,) bool. keys, counter: per-seed weight-noise stream,
            element index i * n_in + j. noise_when_unmodulated: bool.
    """
    n_batch, n_out, n_in = weights.shape
    for b in range(n_batch):
        m = modulation[b]
        if not active[b] or (m == 0.0 and not noise_when_unmodulated):
            continue
        for i in range(n_out):
            post = centred(postsynaptic[b, i])
            for j in range(n_in):
                dw = hebbian_term(learning_rate, m, post, presynaptic[b, j])
                if weight_noise > 0.0:
                    dw += symmetric_noise(keys[b], counter, i * n_in + j, weight_noise)
                weights[b, i, j] = capped(weights[b, i, j] + dw, cap)


@numba.njit(cache=True, parallel=True)
def episode_hebbian_update(
    weights, presynaptic, postsynaptic, counts, modulation, active, learning_rate,
    weight_noise, cap, keys, counters, sign_rule, noise_when_unmodulated,
):
    """Learn every recorded sample of an episode with the episode's modulation, in place
    (episodic modulation, eq. 5-9; cartpole.py adds the summed episode update at once).

    dW = eta * m * sum_t post_t pre_t^T + xi
    (:func:`~hebbrun.agents.rules.summed_hebbian_term` of the summed
    :func:`~hebbrun.agents.rules.coincidence`), then the cap, where ``post`` is the centred
    postsynaptic activity as recorded (2u - 1 for a logistic output, +-1 for a sign layer) and

    - ``sign_rule=False``: post_t pre_t^T as recorded (eq. 2-12 summed over the episode);
    - ``sign_rule=True``: sgn(post_t) sgn(pre_t)^T, i.e. +eta*m when the pre- and
      postsynaptic signs agree and -eta*m when they differ (MSc thesis, sec. 5-2, after its
      reference [12]; sgn(0) = +1).

    xi ~ U(-weight_noise, weight_noise) is drawn once per weight per episode. An episode with
    m = 0 changes the weights by the noise alone, or not at all with
    ``noise_when_unmodulated=False``; an episode without recorded samples (learning off)
    changes nothing.

    Args:
        weights: (B, n_out, n_in). presynaptic: (B, T, n_in). postsynaptic: (B, T, n_out).
        counts: (B,) samples recorded. modulation: (B,). active: (B,) bool.
        keys, counters: per-seed keys and per-seed event counters (:func:`event_counter`);
            weight (i, j) uses element index i * n_in + j. sign_rule,
            noise_when_unmodulated: bool.
    """
    n_batch, n_out, n_in = weights.shape
    for b in prange(n_batch):
        m = modulation[b]
        if not active[b] or counts[b] == 0 or (m == 0.0 and not noise_when_unmodulated):
            continue
        for i in range(n_out):
            for j in range(n_in):
                total = 0.0
                for t in range(counts[b]):
                    post = postsynaptic[b, t, i]
                    pre = presynaptic[b, t, j]
                    if sign_rule:
                        total += coincidence(sign(post), sign(pre))
                    else:
                        total += coincidence(post, pre)
                dw = summed_hebbian_term(learning_rate, m, total)
                if weight_noise > 0.0:
                    dw += symmetric_noise(keys[b], counters[b], i * n_in + j, weight_noise)
                weights[b, i, j] = capped(weights[b, i, j] + dw, cap)


_EVENT_STREAM = np.uint64(0x8000000000000000)


def event_counter(events: np.ndarray, layer: int) -> np.ndarray:
    """Per-seed counters for draws at per-seed events (episode ends), shape (B,) uint64.

    Episode ends happen at different ticks for different seeds, so their draws cannot use
    the batch's lockstep counter (a seed's numbers would depend on its batch-mates). They
    use counter ``2**63 + 16 * events[b] + layer`` instead, far above any lockstep counter,
    so the numbers depend only on (seed key, how many episodes that seed has finished).
    """
    return _EVENT_STREAM + np.asarray(events, dtype=np.uint64) * np.uint64(16) + np.uint64(layer)


def frobenius_norm(weights: np.ndarray) -> np.ndarray:
    """Per-seed Frobenius norm of a (B, n_out, n_in) layer, shape (B,)."""
    flat = weights.reshape(weights.shape[0], -1)
    return np.sqrt(np.einsum("bi,bi->b", flat, flat))


def finite_per_seed(*layers: np.ndarray) -> np.ndarray:
    """(B,) bool: every weight of every given layer is finite, per seed."""
    ok = np.ones(layers[0].shape[0], dtype=bool)
    for w in layers:
        ok &= np.isfinite(w.reshape(w.shape[0], -1)).all(axis=1)
    return ok
