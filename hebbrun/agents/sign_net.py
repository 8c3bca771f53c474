"""Cart-pole learners (thesis 5-2): the sign network and the car structure on cart-pole.

Both share one interface, batched over B seeds, each seed driving its own CartPole env.
Call, for the **whole batch every step** (lockstep draws; mask with ``learning``)::

    actions = learner.act(observations, learning)      # (B, 4) -> (B,) int64 in {0, 1}
    observations, ... = envs.step(actions)
    learner.observe(observations, learning)            # real-time learning (after the step)
    learner.end_episode(done_mask, steps_alive)        # when episodes end (per seed)

:class:`SignNetLearner` (agent ``sign_net``): 4 -> 12 -> 24 -> 1 on the raw state, sign
activations (+-1) in the hidden layers, a logistic output with output noise rounded to the
action (u > 0.5 -> 1 = push right). It learns episodically (modulation ``episodic``,
eqs. 5-7 .. 5-9): at the end of an episode, R = steps_alive / 200 and every recorded sample
of the episode is learned with m = 1 - R (or a baseline form, ``modulation.baseline``) by
the sign rule: +eta*m where the pre- and postsynaptic signs agree, -eta*m where they differ
(the output's sign is that of 2u - 1, i.e. the action taken). The samples are applied one
after the other with the cap and the weight noise after each, as net3.py ``Agent.train``
(the multi-layer class with exactly the 4-12-24-1 hyper-parameters) does per call;
``episode_update: sum`` applies the summed update instead. The thesis appendix has no code
of the sign network itself (cartpole.py is the car-structure attempt); docs/cartpole.md
lists the readings and their measured results.

:class:`CarStructureCartPoleLearner` (agents ``hebbian`` / ``raahn`` on cart-pole): the car
network (4 -> 1, or 4 -> 5 autoencoder -> 1) on the eq. 5-3 preprocessed state
x_p = (1, 1/4, 2, 1/6) (.) x + (0.5, 0.5, 0.25, 0.5), learning with eq. 2-12 and either the
global-reward modulation in real time (reward eqs. 5-5/5-6, N-step delayed credit, the
sample of step k updated at step k+N, pending samples dropped at an episode end) or the
episodic modulation. The thesis reports this structure fails on cart-pole.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

import numba
import numpy as np
from numba import prange

from hebbrun.agents.autoencoder import make_feature_layer, sample_and_train
from hebbrun.agents.car_learner import LearnerDiagnostics
from hebbrun.agents.networks import (
    LOGISTIC,
    SIGN,
    _capped,
    _uniform_noise,
    episode_hebbian_update,
    event_counter,
    finite_per_seed,
    frobenius_norm,
    init_weights,
    modulated_hebbian_update,
    propagate_layer,
)
from hebbrun.config import bounded, register_schema
from hebbrun.modulation.episodic import EpisodicModulation
from hebbrun.modulation.global_reward import DelayedCredit, resolve_reward
from hebbrun.modulation.rewards import state_norm_reward
from hebbrun.rng import BatchRNG

#: eq. 5-3 preprocessing of the cart-pole state (scale, offset)
CARTPOLE_SCALE = np.array([1.0, 1.0 / 4.0, 2.0, 1.0 / 6.0])
CARTPOLE_OFFSET = np.array([0.5, 0.5, 0.25, 0.5])


@register_schema("agent", "sign_net")
@dataclass
class SignNetConfig:
    """Schema of ``conf/agent/sign_net.yaml``."""

    name: str = "sign_net"
    #: hidden layer sizes (sign activations)
    hidden: list[int] = bounded(default_factory=lambda: [12, 24], min=1)
    #: eta: each sample changes a weight by +-eta*m
    learning_rate: float = bounded(1.0, min=0.0)
    #: output noise U(-a, a) on the logistic output before rounding
    output_noise: float = bounded(0.1, min=0.0)
    #: keep the output noise when learning is off (evaluation)
    eval_output_noise: bool = True
    #: weight noise U(-a, a) per weight and episode, one value per layer (net3.py: 0, 0, 0.1)
    weight_noise: list[float] = bounded(default_factory=lambda: [0.0, 0.0, 0.1], min=0.0)
    #: weights are capped at +-weight_cap
    weight_cap: float = bounded(10.0, above=0.0)
    #: initial weights: normal = N(0, 1) (net3.py ``Agent``, the 4-12-24-1 network),
    #: uniform = U(+-sqrt(6/(n_in+n_out))) (net3.py ``NetworkLayer``, the car network)
    init: Literal["normal", "uniform"] = "normal"
    #: feed the eq. 5-3 preprocessed state instead of the raw state
    preprocess: bool = False
    #: how an episode's samples are learned: sequential = one sample after the other, the
    #: cap and the weight noise after each (net3.py ``Agent.train`` per sample); sum = the
    #: summed episode update, then one noise draw and the cap
    episode_update: Literal["sequential", "sum"] = "sequential"
    #: which layers learn (input->h1, h1->h2, h2->output); the others keep their init
    learn_layers: list[bool] = field(default_factory=lambda: [True, True, True])


EPISODE_UPDATES = ("sequential", "sum")


@numba.njit(cache=True, inline="always")
def _sgn(value):
    return 1.0 if value >= 0.0 else -1.0


@numba.njit(cache=True, parallel=True)
def sequential_sign_update(weights, presynaptic, postsynaptic, counts, modulation, active,
                           learning_rate, weight_noise, cap, keys, counters):
    """The sign rule applied to an episode's samples one after the other, in place.

    For each seed b with ``active[b]``, m = modulation[b] != 0 and each recorded sample
    t = 0 .. counts[b]-1 in order: W += eta*m*sgn(post_t) sgn(pre_t)^T + xi_t, then the cap
    (a weight that would cross +-cap becomes sign*cap), xi_t ~ U(-weight_noise, weight_noise)
    per weight and sample (net3.py ``Agent.train`` called once per sample; sgn(0) = +1).

    Args:
        weights: (B, n_out, n_in). presynaptic: (B, T, n_in). postsynaptic: (B, T, n_out).
        counts: (B,). modulation: (B,). active: (B,) bool. keys, counters: per-seed keys and
            event counters; weight (i, j) of sample t uses element index
            (t * n_out + i) * n_in + j.
    """
    n_batch, n_out, n_in = weights.shape
    for b in prange(n_batch):
        m = modulation[b]
        if not active[b] or m == 0.0 or counts[b] == 0:
            continue
        step = learning_rate * m
        for t in range(counts[b]):
            for i in range(n_out):
                post = _sgn(postsynaptic[b, t, i])
                for j in range(n_in):
                    dw = step * post * _sgn(presynaptic[b, t, j])
                    if weight_noise > 0.0:
                        dw += _uniform_noise(keys[b], counters[b], (t * n_out + i) * n_in + j,
                                             weight_noise)
                    weights[b, i, j] = _capped(weights[b, i, j] + dw, cap)


def preprocess_cartpole(state: np.ndarray) -> np.ndarray:
    """Eq. 5-3: x_p = (1, 1/4, 2, 1/6) (.) x + (0.5, 0.5, 0.25, 0.5), shape (B, 4)."""
    return state * CARTPOLE_SCALE[None, :] + CARTPOLE_OFFSET[None, :]


def output_to_action(u: np.ndarray) -> np.ndarray:
    """Round the logistic output (with noise) to the discrete action: 1 if u > 0.5 else 0
    (u = 0.5 exactly, probability zero, goes to 0 as Python's round does)."""
    return (u[:, 0] > 0.5).astype(np.int64)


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


class _CartPoleBase:
    """Shared bookkeeping: divergence, episode counters, modulation statistics."""

    def __init__(self, batch_size: int, rng: BatchRNG) -> None:
        self.batch_size = int(batch_size)
        self.rng = rng
        self.diverged = np.zeros(self.batch_size, dtype=bool)
        self.episodes = np.zeros(self.batch_size, dtype=np.int64)
        self.modulation = np.zeros(self.batch_size)
        self.stats = LearnerDiagnostics(self.batch_size)  # the car learner's accumulators

    def _add_modulation(self, m: np.ndarray, mask: np.ndarray) -> None:
        self.stats.add_modulation(m, mask)

    def _modulation_stats(self) -> tuple[np.ndarray, np.ndarray]:
        return self.stats.modulation_stats()

    def reset_diagnostics(self, mask: np.ndarray | None = None) -> None:
        """Zero the diagnostics accumulators of the masked seeds only."""
        self.stats.reset(mask)


class SignNetLearner(_CartPoleBase):
    """The sign network of thesis 5-2 for B seeds (see the module docstring).

    Attributes:
        layers: list of (B, n_out, n_in) weights, input -> hidden ... -> output.
        diverged: (B,) bool.
    """

    def __init__(self, agent_cfg: Any, modulation_cfg: Any, batch_size: int, rng: BatchRNG,
                 observation_dim: int = 4) -> None:
        super().__init__(batch_size, rng)
        if str(modulation_cfg.name) not in ("episodic", "none"):
            raise ValueError("sign_net learns episodically (modulation episodic or none)")
        self.learns = str(modulation_cfg.name) == "episodic"
        self.episodic = EpisodicModulation(modulation_cfg, self.batch_size)
        self.sizes = [int(observation_dim), *[int(h) for h in agent_cfg.hidden], 1]
        self.layers = [init_weights(rng, n_out, n_in, str(agent_cfg.init))
                       for n_in, n_out in zip(self.sizes[:-1], self.sizes[1:], strict=False)]
        noise = [float(a) for a in agent_cfg.weight_noise]
        if len(noise) != len(self.layers):
            raise ValueError(f"agent.weight_noise: needs {len(self.layers)} values, one per layer")
        self.weight_noise = noise
        self.learn_layers = [bool(v) for v in getattr(agent_cfg, "learn_layers", [True] * 3)]
        if len(self.learn_layers) != len(self.layers):
            raise ValueError(f"agent.learn_layers: needs {len(self.layers)} values, one per layer")
        self.episode_update = str(getattr(agent_cfg, "episode_update", "sequential"))
        if self.episode_update not in EPISODE_UPDATES:
            raise ValueError(f"agent.episode_update: one of {', '.join(EPISODE_UPDATES)}, "
                             f"not '{self.episode_update}'")
        self.learning_rate = float(agent_cfg.learning_rate)
        self.weight_cap = float(agent_cfg.weight_cap)
        self.output_noise = float(agent_cfg.output_noise)
        self.eval_output_noise = bool(agent_cfg.eval_output_noise)
        self.preprocess = bool(agent_cfg.preprocess)
        self.memory = EpisodeMemory(self.batch_size, self.sizes)
        self.activations = [np.zeros((self.batch_size, n)) for n in self.sizes]

    def act(self, observation: np.ndarray, learning: np.ndarray) -> np.ndarray:
        """Propagate (sign hidden layers, logistic output + noise), record the sample for
        the learning seeds, and return the rounded actions (B,) int64."""
        learning = np.asarray(learning, dtype=bool) & ~self.diverged
        keys, counter = self.rng.next_counters()
        x = np.asarray(observation, dtype=np.float64)
        x = preprocess_cartpole(x) if self.preprocess else x.copy()
        self.activations[0] = x
        no_noise = np.zeros(self.batch_size)
        for layer, weights in enumerate(self.layers):
            last = layer == len(self.layers) - 1
            out = self.activations[layer + 1]
            noise = np.where(learning | self.eval_output_noise, self.output_noise, 0.0)
            propagate_layer(weights, self.activations[layer], out, LOGISTIC if last else SIGN,
                            noise if last else no_noise, keys, counter)
        u = self.activations[-1]
        centred = [*self.activations[:-1], 2.0 * u - 1.0]
        self.memory.record(centred, learning)
        actions = output_to_action(u)
        actions[self.diverged] = 0
        return actions

    def observe(self, observation: np.ndarray, learning: np.ndarray) -> None:
        """No real-time learning for the episodic sign network (kept for the interface)."""

    def end_episode(self, mask: np.ndarray, steps_alive: np.ndarray | None = None) -> None:
        """Episode end of the masked seeds: R = steps_alive / 200 (eq. 5-7), the episodic
        modulation m (eq. 5-9 m = 1 - R, or a baseline form, see
        :mod:`hebbrun.modulation.episodic`), every recorded sample learned by the sign rule
        (sequentially or summed, ``agent.episode_update``) in the layers that learn; then
        clear the record.

        Args:
            mask: (B,) bool, seeds whose episode ended. steps_alive: (B,) steps of those
                episodes (default: the number of recorded samples).
        """
        mask = np.asarray(mask, dtype=bool)
        steps = self.memory.count if steps_alive is None else np.asarray(steps_alive)
        m = self.episodic(steps, mask)
        active = mask & ~self.diverged & self.learns
        self.modulation = np.where(mask, m, 0.0)
        self._add_modulation(m, active & (self.memory.count > 0))
        keys = self.rng.keys
        for layer, weights in enumerate(self.layers):
            if not self.learn_layers[layer]:
                continue
            counters = event_counter(self.episodes, layer)
            pre, post = self.memory.arrays[layer], self.memory.arrays[layer + 1]
            if self.episode_update == "sequential":
                sequential_sign_update(weights, pre, post, self.memory.count, self.modulation,
                                       active, self.learning_rate, self.weight_noise[layer],
                                       self.weight_cap, keys, counters)
            else:
                episode_hebbian_update(weights, pre, post, self.memory.count, self.modulation,
                                       active, self.learning_rate, self.weight_noise[layer],
                                       self.weight_cap, keys, counters, True)
        self.episodes[mask] += 1
        self.memory.clear(mask)
        self.diverged |= ~finite_per_seed(*self.layers)

    def diagnostics(self) -> dict[str, np.ndarray | None]:
        """mean/sd of the episode modulations since the last reset, weight norms per layer."""
        mean, sd = self._modulation_stats()
        out: dict[str, np.ndarray | None] = {"mean_modulation": mean, "sd_modulation": sd,
                                             "weight_norm_output": frobenius_norm(self.layers[-1])}
        for i, w in enumerate(self.layers[:-1]):
            out[f"weight_norm_hidden{i + 1}"] = frobenius_norm(w)
        return out


class CarStructureCartPoleLearner(_CartPoleBase):
    """The car agents' structure on cart-pole with eq. 5-3 preprocessing (thesis 5-2).

    ``hebbian``: 4 -> 1; ``raahn``: 4 -> 5 tied autoencoder (novelty buffer of the
    preprocessed states) -> 1. Modulation ``global_reward`` (real time, reward eq. 5-5) or
    ``episodic`` (eq. 2-12 rule summed over the episode with m = 1 - R).
    """

    def __init__(self, agent_cfg: Any, modulation_cfg: Any, batch_size: int, rng: BatchRNG,
                 observation_dim: int = 4) -> None:
        super().__init__(batch_size, rng)
        B = self.batch_size
        self.agent_name = str(agent_cfg.name)
        self.modulation_name = str(modulation_cfg.name)
        n_features = int(agent_cfg.features) if self.agent_name == "raahn" else 0
        self.learning_rate = float(agent_cfg.learning_rate)
        self.output_noise = float(agent_cfg.output_noise)
        self.eval_output_noise = bool(agent_cfg.eval_output_noise)
        self.weight_noise = float(agent_cfg.weight_noise)
        self.weight_cap = float(agent_cfg.weight_cap)
        if n_features:
            (self.encoder, self.novelty_buffer, self.autoencoder_rate,
             self.samples_per_tick) = make_feature_layer(agent_cfg, rng, B, observation_dim)
        else:
            self.encoder, self.novelty_buffer = None, None
        n_in = n_features or observation_dim
        self.output = init_weights(rng, 1, n_in, str(agent_cfg.init))
        self.features = np.zeros((B, n_features))
        self.outputs = np.zeros((B, 1))
        if self.modulation_name == "global_reward":
            resolve_reward(modulation_cfg, "cartpole")
            self.state_weights = [float(w) for w in modulation_cfg.state_weights]
            self.credit = DelayedCredit(modulation_cfg, B, n_in, 1)
        elif self.modulation_name == "episodic":
            self.episodic = EpisodicModulation(modulation_cfg, B)
            self.memory = EpisodeMemory(B, [n_in, 1])
        elif self.modulation_name != "none":
            raise ValueError(f"cart-pole: unsupported modulation '{self.modulation_name}'")
        self._pending = (np.zeros(B), np.zeros((B, n_in)), np.zeros((B, 1)),
                         np.zeros(B, dtype=bool))

    def act(self, observation: np.ndarray, learning: np.ndarray) -> np.ndarray:
        """Preprocess (eq. 5-3), propagate, offer to the buffer, queue the sample; actions."""
        learning = np.asarray(learning, dtype=bool) & ~self.diverged
        keys, counter = self.rng.next_counters()
        state = np.asarray(observation, dtype=np.float64)
        x_p = np.ascontiguousarray(preprocess_cartpole(state))
        if self.encoder is not None:
            propagate_layer(self.encoder, x_p, self.features, LOGISTIC,
                            np.zeros(self.batch_size), keys, counter)
            hebbian_in = self.features
        else:
            hebbian_in = x_p
        noise = np.where(learning | self.eval_output_noise, self.output_noise, 0.0)
        propagate_layer(self.output, hebbian_in, self.outputs, LOGISTIC, noise, keys, counter)
        if self.novelty_buffer is not None:
            self.novelty_buffer.add(x_p, ~self.diverged)
        if self.modulation_name == "global_reward":
            reward = state_norm_reward(state, self.state_weights)  # r_k of the raw state
            self._pending = self.credit.step(hebbian_in, self.outputs, reward)
        elif self.modulation_name == "episodic":
            self.memory.record([hebbian_in.copy(), 2.0 * self.outputs - 1.0], learning)
        actions = output_to_action(self.outputs)
        actions[self.diverged] = 0
        return actions

    def observe(self, observation: np.ndarray, learning: np.ndarray) -> None:
        """After the env step: Hebbian update of the due delayed sample (global_reward) and
        the autoencoder update on buffer samples (raahn), for the learning seeds."""
        learning = np.asarray(learning, dtype=bool) & ~self.diverged
        keys, weight_counter = self.rng.next_counters()
        _, sample_counter = self.rng.next_counters()
        if self.modulation_name == "global_reward":
            m, pre, post, due = self._pending
            self.modulation = m
            self._add_modulation(m, due & ~self.diverged)
            modulated_hebbian_update(self.output, pre, post, m, learning & due,
                                     self.learning_rate, self.weight_noise, self.weight_cap,
                                     keys, weight_counter)
        if self.encoder is not None:
            buf = self.novelty_buffer
            sample_and_train(self.encoder, buf.experiences, buf.fill, learning,
                             self.samples_per_tick, self.autoencoder_rate, self.weight_cap,
                             keys, sample_counter, self.stats.error_sum, self.stats.error_count)
        self._check()

    def end_episode(self, mask: np.ndarray, steps_alive: np.ndarray | None = None) -> None:
        """Episode end: episodic learning (eqs. 5-7 .. 5-9) or dropping the pending
        delayed samples (global_reward) of the masked seeds."""
        mask = np.asarray(mask, dtype=bool)
        if self.modulation_name == "global_reward":
            self.credit.reset(mask)
        elif self.modulation_name == "episodic":
            steps = self.memory.count if steps_alive is None else np.asarray(steps_alive)
            m = self.episodic(steps, mask)
            active = mask & ~self.diverged
            self.modulation = np.where(mask, m, 0.0)
            self._add_modulation(m, active & (self.memory.count > 0))
            episode_hebbian_update(
                self.output, self.memory.arrays[0], self.memory.arrays[1], self.memory.count,
                self.modulation, active, self.learning_rate, self.weight_noise,
                self.weight_cap, self.rng.keys, event_counter(self.episodes, 0), False)
            self.memory.clear(mask)
        self.episodes[mask] += 1
        self._check()

    def _check(self) -> None:
        layers = (self.output,) if self.encoder is None else (self.output, self.encoder)
        self.diverged |= ~finite_per_seed(*layers)

    def diagnostics(self) -> dict[str, np.ndarray | None]:
        mean, sd = self._modulation_stats()
        out: dict[str, np.ndarray | None] = {
            "mean_modulation": mean, "sd_modulation": sd,
            "weight_norm_output": frobenius_norm(self.output),
            "weight_norm_encoder": None, "reconstruction_error": None, "buffer_fill": None}
        if self.encoder is not None:
            out["weight_norm_encoder"] = frobenius_norm(self.encoder)
            out["reconstruction_error"] = self.stats.reconstruction_error()
            out["buffer_fill"] = self.novelty_buffer.fill.astype(np.float64)
        return out
