"""The Hebbian car network of B seeds: optional tied-weight autoencoder with its novelty
buffer (novelty-RAAHN, MSc thesis, sec. 2-2-2, eqs. 2-5 .. 2-11) and the Hebbian output
layer (eqs. 2-3, 2-12).

One :class:`HebbianNetwork` is what the car agents (hebbian, raahn, global_reward) learn
with, on the car track and, with eq. 5-3 preprocessing, on cart-pole
(:class:`hebbrun.agents.car_learner.CarStructureLearner` drives it). It owns the weights,
the buffer and the per-episode diagnostics accumulators (:class:`LearnerDiagnostics`);
the learner decides which sample is learned with which modulation.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Literal

import numpy as np

from hebbrun.agents.autoencoder import sample_and_train
from hebbrun.agents.networks import (
    LOGISTIC,
    episode_hebbian_update,
    finite_per_seed,
    frobenius_norm,
    init_weights,
    modulated_hebbian_update,
    propagate_frozen,
    propagate_layer,
)
from hebbrun.agents.novelty_buffer import BatchNoveltyBuffer, FifoBuffer
from hebbrun.core.config import bounded
from hebbrun.core.rng import BatchRNG


@dataclass
class HebbianConfig:
    """Schema of ``conf/agent/hebbian.yaml`` (agent ``hebbian``, the base of every car agent's
    schema; the thesis' defaults): the one place every default of the Hebbian layer is
    written. :class:`HebbianNetwork` is built from an instance of it."""

    name: str = "hebbian"
    #: eta of eq. 2-12
    learning_rate: float = bounded(1.0, min=0.0)
    #: output noise U(-a, a) added to every output (after the logistic)
    output_noise: float = bounded(0.1, min=0.0)
    #: keep the output noise when learning is off (evaluation)
    eval_output_noise: bool = True
    #: weight noise xi ~ U(-a, a) per weight of each Hebbian step (eq. 2-12)
    weight_noise: float = bounded(0.1, min=0.0)
    #: add xi on every learning tick, also when m = 0 or no sample is due (eq. 2-12 and the
    #: thesis code); false: no update at all when m = 0 or no sample is due
    noise_when_unmodulated: bool = True
    #: weights are capped at +-weight_cap
    weight_cap: float = bounded(10.0, above=0.0)
    #: initial weights: uniform = U(+-sqrt(6/(n_in+n_out))) (thesis code, net3.py),
    #: normal = N(0,1) (MSc thesis, Algorithms 1 and 2)
    init: Literal["uniform", "normal"] = "uniform"
    #: the Hebbian layer's presynaptic input x minus 1/2 (:func:`presynaptic_input`): every
    #: input of the car structure lies in [0, 1] (rangefinders, the eq. 5-3-style
    #: preprocessing v / (2h) + 1/2, logistic features), so with centring an input at the
    #: middle of its range gives no drive; false: x as in the thesis (eqs. 2-3, 2-12)
    input_centring: bool = False
    #: a constant presynaptic input 1 appended to the Hebbian layer (a bias weight b,
    #: u = s(w x + b), learned by eq. 2-12 like every other weight); false: none, as in the
    #: thesis
    bias_input: bool = False


@dataclass
class RaahnConfig(HebbianConfig):
    """Schema of ``conf/agent/raahn.yaml`` (agent ``raahn``; ``global_reward`` adds only its
    name): the Hebbian keys and the feature layer's."""

    name: str = "raahn"
    #: autoencoder features (hidden neurons)
    features: int = bounded(5, min=1)
    #: alpha of eq. 2-11
    autoencoder_rate: float = bounded(0.1, min=0.0)
    #: novelty buffer capacity (eq. 2-5)
    buffer_capacity: int = bounded(500, min=1)
    #: k of the novelty score (sum of distances to the k nearest other experiences)
    novelty_neighbours: int = bounded(20, min=1)
    #: distinct buffer samples the autoencoder trains on per tick
    samples_per_tick: int = bounded(20, min=1)
    #: ablation: false keeps the encoder W at its random initial weights (no eqs. 2-6 ..
    #: 2-11 update; the buffer still fills, the Hebbian layer learns on the frozen random
    #: features); true: the autoencoder learns, as in the thesis
    encoder_learning: bool = True
    #: ablation: which experiences the autoencoder trains on: ``novelty`` keeps the
    #: buffer_capacity most novel (eq. 2-5, the thesis); ``fifo`` the buffer_capacity most
    #: recent, the oldest replaced by each new one (:class:`FifoBuffer`)
    buffer: Literal["novelty", "fifo"] = "novelty"


class LearnerDiagnostics:
    """Per-seed sums over the current episode, read by the protocols at episode ends.

    ``mean_modulation`` / ``sd_modulation`` (population SD) cover every tick on which a
    sample received a modulation (every tick for wall_avoidance and none; ticks with a due
    delayed sample for global_reward; one per episode for episodic), whether learning was on
    or not. ``reconstruction_error`` is the mean over the autoencoder's training samples of
    the episode of mean((y - y_hat)^2) (NaN when it did not train).
    """

    def __init__(self, batch_size: int) -> None:
        self.modulation_sum = np.zeros(batch_size)
        self.modulation_sq_sum = np.zeros(batch_size)
        self.modulation_count = np.zeros(batch_size, dtype=np.int64)
        self.error_sum = np.zeros(batch_size)
        self.error_count = np.zeros(batch_size, dtype=np.int64)

    def add_modulation(self, modulation: np.ndarray, mask: np.ndarray) -> None:
        m = np.where(mask, modulation, 0.0)
        self.modulation_sum += m
        self.modulation_sq_sum += m * m
        self.modulation_count += mask

    def modulation_stats(self) -> tuple[np.ndarray, np.ndarray]:
        count = self.modulation_count
        with np.errstate(invalid="ignore", divide="ignore"):
            mean = np.where(count > 0, self.modulation_sum / count, np.nan)
            var = np.where(count > 0, self.modulation_sq_sum / count - mean * mean, np.nan)
        return mean, np.sqrt(np.maximum(var, 0.0))

    def reconstruction_error(self) -> np.ndarray:
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(self.error_count > 0, self.error_sum / self.error_count, np.nan)

    def reset(self, mask: np.ndarray | None = None) -> None:
        mask = slice(None) if mask is None else np.asarray(mask, dtype=bool)
        for array in (self.modulation_sum, self.modulation_sq_sum, self.modulation_count,
                      self.error_sum, self.error_count):
            array[mask] = 0


def presynaptic_input(values: np.ndarray, centring: bool, bias: bool,
                      out: np.ndarray | None = None) -> np.ndarray:
    """The Hebbian layer's presynaptic vector from its raw input (N, n): x - 1/2 with
    ``centring``, then a constant 1 appended with ``bias`` (shape (N, n + bias)).

    Why: with inputs in [0, 1] (the eq. 5-3-style map v / (2h) + 1/2 of the pendulum state)
    the drive is w x = sum_i w_i v_i / (2 h_i) + (1/2) sum_i w_i, so a weight vector
    proportional to a linear controller's -K adds the constant (1/2) sum_i w_i and the
    rounded output becomes a constant push; centring removes it (w (x - 1/2) =
    sum_i w_i v_i / (2 h_i)), a bias weight b can cancel it (b = -(1/2) sum_i w_i).
    """
    n = values.shape[1]
    if out is None:
        out = np.ones((values.shape[0], n + int(bias)))
    if centring:
        np.subtract(values, 0.5, out=out[:, :n])
    else:
        out[:, :n] = values
    return out


class EpisodeMemory:
    """Per-seed record of an episode's layer activations, (B, T, n) arrays that grow."""

    def __init__(self, batch_size: int, sizes: list[int], steps: int = 256) -> None:
        self.arrays = [np.zeros((batch_size, steps, n)) for n in sizes]
        self.count = np.zeros(batch_size, dtype=np.int64)

    def record(self, values: list[np.ndarray], mask: np.ndarray) -> None:
        rows = np.flatnonzero(mask)
        if not len(rows):
            return
        if self.count[rows].max() >= self.arrays[0].shape[1]:
            self.arrays = [np.concatenate([a, np.zeros_like(a)], axis=1) for a in self.arrays]
        position = self.count[rows]
        for array, value in zip(self.arrays, values, strict=False):
            array[rows, position] = value[rows]
        self.count[rows] += 1

    def clear(self, mask: np.ndarray) -> None:
        self.count[mask] = 0


class HebbianNetwork:
    """B seeds of the car network: [autoencoder ->] Hebbian output layer.

    Args:
        config: the agent's schema instance (:class:`HebbianConfig`, or :class:`RaahnConfig`
            with the feature layer); every parameter is read from it, so its defaults are the
            only ones.
        rng: the batch's random streams (the initial weights are drawn here: the encoder's
            first, then the output layer's).
        batch_size: B.
        n_inputs: input size (11 rangefinders; 4 preprocessed cart-pole state variables).
        n_outputs: Hebbian outputs (1 steering; 2 steering + acceleration).
        feature_layer: with the novelty-RAAHN autoencoder (``config.features`` hidden units).

    Attributes:
        config: the schema instance it was built from.
        encoder: (B, features, n_inputs) autoencoder weights W, or None.
        output: (B, n_outputs, n_in) Hebbian weights w (n_in = features or n_inputs).
        novelty_buffer: :class:`~hebbrun.agents.novelty_buffer.BatchNoveltyBuffer` or None.
        features, outputs: (B, .) x_hat_k and u_k of the last propagation.
        stats: the per-episode :class:`LearnerDiagnostics`.
    """

    def __init__(self, config: HebbianConfig | RaahnConfig, rng: BatchRNG, batch_size: int,
                 n_inputs: int, n_outputs: int, feature_layer: bool) -> None:
        B = self.batch_size = batch_size
        self.config = config
        if feature_layer:  # the novelty-RAAHN feature layer: W and its buffer (eq. 2-5)
            n_features = config.features
            self.encoder = init_weights(rng, n_features, n_inputs, config.init)
            self.novelty_buffer = (
                FifoBuffer(B, config.buffer_capacity, n_inputs) if config.buffer == "fifo" else
                BatchNoveltyBuffer(B, config.buffer_capacity, config.novelty_neighbours,
                                   n_inputs))
        else:
            self.encoder, self.novelty_buffer, n_features = None, None, 0
        self.centring, self.bias = bool(config.input_centring), bool(config.bias_input)
        self.n_in = (n_features or n_inputs) + int(self.bias)
        self.output = init_weights(rng, n_outputs, self.n_in, config.init)
        self.features = np.zeros((B, n_features))
        self.outputs = np.zeros((B, n_outputs))
        # the Hebbian layer's input when centred or with a bias (else the raw x or x_hat)
        self.presynaptic = (np.ones((B, self.n_in)) if self.centring or self.bias else None)
        self.stats = LearnerDiagnostics(B)
        self._no_noise = np.zeros(B)

    def propagate(self, x: np.ndarray, learning: np.ndarray, keys: np.ndarray,
                  counter: np.uint64) -> np.ndarray:
        """x_hat = s(W x) (eq. 2-6) and u = s(w x_hat) + U(-a, a) (eq. 2-3; the output noise
        where learning, or always with ``eval_output_noise``); returns the Hebbian layer's
        input (x_hat, or x itself without an autoencoder; centred and with the bias input 1
        per ``input_centring`` / ``bias_input``). Writes ``features``, ``outputs``."""
        if self.encoder is not None:
            propagate_layer(self.encoder, x, self.features, LOGISTIC, self._no_noise, keys,
                            counter)
            pre = self.features
        else:
            pre = x
        if self.presynaptic is not None:
            pre = presynaptic_input(pre, self.centring, self.bias, out=self.presynaptic)
        config = self.config
        noise = np.where(learning | config.eval_output_noise, config.output_noise, 0.0)
        propagate_layer(self.output, pre, self.outputs, LOGISTIC, noise, keys, counter)
        return pre

    def frozen(self, index: int):
        """Seed ``index``'s current network as a function of N (preprocessed) inputs ->
        (N, n_outputs) outputs without output noise: the same numbers as :meth:`propagate`
        (copies of the weights: later learning does not change it)."""
        encoder = None if self.encoder is None else self.encoder[index].copy()
        output = self.output[index].copy()
        centring, bias, plain = self.centring, self.bias, self.presynaptic is None

        def forward(x: np.ndarray) -> np.ndarray:
            if encoder is not None:
                x = propagate_frozen([encoder], [LOGISTIC], x)
            if not plain:
                x = presynaptic_input(np.asarray(x, dtype=np.float64), centring, bias)
            return propagate_frozen([output], [LOGISTIC], x)

        return forward

    def frozen_batch(self):
        """Every seed's current network, batched: (B, n) preprocessed inputs -> (B, n_outputs)
        outputs by the propagation of :meth:`propagate` (the same kernel, centring and bias
        input) on copies of the weights, without output noise; later learning does not
        change it."""
        encoder = None if self.encoder is None else self.encoder.copy()
        output = self.output.copy()
        centring, bias, plain = self.centring, self.bias, self.presynaptic is None
        batch = output.shape[0]
        no_noise, keys = np.zeros(batch), np.zeros(batch, dtype=np.uint64)

        def forward(x: np.ndarray) -> np.ndarray:
            if encoder is not None:
                features = np.zeros((batch, encoder.shape[1]))
                propagate_layer(encoder, x, features, LOGISTIC, no_noise, keys, np.uint64(0))
                x = features
            if not plain:
                x = presynaptic_input(x, centring, bias)
            outputs = np.zeros((batch, output.shape[1]))
            propagate_layer(output, np.ascontiguousarray(x), outputs, LOGISTIC, no_noise, keys,
                            np.uint64(0))
            return outputs

        return forward

    def offer(self, x: np.ndarray, alive: np.ndarray) -> None:
        """Offer the experience x to the novelty buffer (eq. 2-5) of the alive seeds."""
        if self.novelty_buffer is not None:
            self.novelty_buffer.add(x, alive)

    def learn_sample(self, pre: np.ndarray, post: np.ndarray, modulation: np.ndarray,
                     active: np.ndarray, keys: np.ndarray, counter: np.uint64) -> None:
        """Eq. 2-12 on the output layer for one sample per seed, where ``active``
        (with m = 0: the weight noise alone, unless ``noise_when_unmodulated`` is off)."""
        config = self.config
        modulated_hebbian_update(self.output, np.ascontiguousarray(pre),
                                 np.ascontiguousarray(post), modulation, active,
                                 config.learning_rate, config.weight_noise, config.weight_cap,
                                 keys, counter, config.noise_when_unmodulated)

    def learn_episode(self, memory: EpisodeMemory, modulation: np.ndarray, active: np.ndarray,
                      keys: np.ndarray, counters: np.ndarray) -> None:
        """Eq. 2-12 summed over an episode's recorded samples (episodic modulation)."""
        config = self.config
        episode_hebbian_update(self.output, memory.arrays[0], memory.arrays[1], memory.count,
                               modulation, active, config.learning_rate, config.weight_noise,
                               config.weight_cap, keys, counters, False,
                               config.noise_when_unmodulated)

    def train_features(self, learning: np.ndarray, keys: np.ndarray, counter: np.uint64) -> None:
        """The autoencoder update on buffer samples (eqs. 2-6 .. 2-11), where learning (never
        with ``encoder_learning: false``: the random initial encoder stays)."""
        if self.encoder is not None and self.config.encoder_learning:
            buffer, config = self.novelty_buffer, self.config
            sample_and_train(self.encoder, buffer.experiences, buffer.fill, learning,
                             config.samples_per_tick, config.autoencoder_rate,
                             config.weight_cap, keys, counter, self.stats.error_sum,
                             self.stats.error_count)

    def finite(self) -> np.ndarray:
        """(B,) bool: every weight of each seed is finite."""
        if self.encoder is None:
            return finite_per_seed(self.output)
        return finite_per_seed(self.output, self.encoder)

    def diagnostics(self) -> dict[str, np.ndarray | None]:
        """Per-seed diagnostics of the current episode, (B,) float arrays.

        Keys (the results/README.md columns): ``mean_modulation``, ``sd_modulation``,
        ``weight_norm_output`` (Frobenius norm of w), ``weight_norm_encoder`` (of W),
        ``reconstruction_error``, ``buffer_fill``; the last three are None without an
        autoencoder.
        """
        mean, sd = self.stats.modulation_stats()
        out: dict[str, np.ndarray | None] = {
            "mean_modulation": mean,
            "sd_modulation": sd,
            "weight_norm_output": frobenius_norm(self.output),
            "weight_norm_encoder": None,
            "reconstruction_error": None,
            "buffer_fill": None,
        }
        if self.encoder is not None:
            out["weight_norm_encoder"] = frobenius_norm(self.encoder)
            out["reconstruction_error"] = self.stats.reconstruction_error()
            out["buffer_fill"] = self.novelty_buffer.fill.astype(np.float64)
        return out

    def state_dict(self) -> dict[str, np.ndarray]:
        """Weights (and the novelty buffer's contents), copies with a leading batch axis."""
        state = {"output": self.output.copy()}
        if self.encoder is not None:
            state["encoder"] = self.encoder.copy()
            for key in self.novelty_buffer.STATE:
                state[f"buffer_{key}"] = getattr(self.novelty_buffer, key).copy()
        return state

    def load_state_dict(self, state: Mapping[str, np.ndarray]) -> None:
        """Copy a :meth:`state_dict` into the arrays, in place."""
        targets = {"output": self.output}
        if self.encoder is not None:
            targets["encoder"] = self.encoder
            for key in self.novelty_buffer.STATE:
                targets[f"buffer_{key}"] = getattr(self.novelty_buffer, key)
        for key, target in targets.items():
            value = np.asarray(state[key])
            if value.shape != target.shape:
                raise ValueError(f"state {key}: shape {value.shape}, expected {target.shape}")
        if self.encoder is not None:
            self._check_buffer_indices(state)
        for key, target in targets.items():
            np.copyto(target, np.asarray(state[key]))

    def _check_buffer_indices(self, state: Mapping[str, np.ndarray]) -> None:
        """The buffer's integer state indexes arrays in compiled kernels without bounds
        checks, so a loaded state must keep every index in range (the buffer's
        ``index_limits``: e.g. fill in 0 .. capacity)."""
        for key, highest in self.novelty_buffer.index_limits():
            value = np.asarray(state[f"buffer_{key}"])
            if value.size and (value.min() < 0 or value.max() > highest):
                raise ValueError(f"buffer_{key}: values must lie in 0 .. {highest}, got "
                                 f"{value.min()} .. {value.max()}")
