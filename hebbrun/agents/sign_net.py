"""The sign network of MSc thesis, sec. 5-2, on cart-pole (agent ``sign_net``), batched over B
seeds.

4 -> 12 -> 24 -> 1 on the raw state, sign activations (+-1) in the hidden layers, a logistic
output with output noise rounded to the action (u > 0.5 -> 1 = push right). It learns
episodically (modulation ``episodic``, eqs. 5-7 .. 5-9): at the end of an episode (the
learner's ``end_episode``), R = return / 200 (eq. 5-7; the return is the sum of the env's rewards
of the episode, 1 per step alive) and every recorded sample of the episode is learned with
m = 1 - R (or a baseline form, ``modulation.baseline``) by the sign rule: +eta*m where the
pre- and postsynaptic signs agree, -eta*m where they differ (the output's sign is that of
2u - 1, i.e. the action taken; :func:`hebbrun.agents.rules.centred`). The samples are
applied one after the other with the cap and the weight noise after each, as the thesis
code's net3.py ``Agent.train`` (the multi-layer class with exactly the 4-12-24-1
hyper-parameters) does per call; ``episode_update: sum`` applies the summed
update instead. The thesis appendix has no code of the sign network itself (cartpole.py is
the car-structure attempt, :class:`hebbrun.agents.car_learner.CarStructureLearner`);
docs/cartpole.md lists the readings and their measured results.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

import numba
import numpy as np
from numba import prange

from hebbrun.agents.base import Learner, register_agent
from hebbrun.agents.car_learner import output_to_action, preprocess
from hebbrun.agents.hebbian_network import EpisodeMemory, LearnerDiagnostics
from hebbrun.agents.networks import (
    LOGISTIC,
    SIGN,
    episode_hebbian_update,
    event_counter,
    finite_per_seed,
    frobenius_norm,
    init_weights,
    propagate_frozen,
    propagate_layer,
)
from hebbrun.agents.rules import capped, centred, hebbian_term, sign, symmetric_noise
from hebbrun.core.config import ConfigError, bounded, typed
from hebbrun.core.declarations import (
    EPISODIC,
    UNMODULATED,
    EnvDeclaration,
    Feedback,
    LearnerDeclaration,
)
from hebbrun.core.rng import BatchRNG
from hebbrun.modulation.base import Modulation


@dataclass
class SignNetConfig:
    """Schema of ``conf/agent/sign_net.yaml``: the one place every default of the sign
    network is written; the learner is built from this instance."""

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


@numba.njit(cache=True, parallel=True)
def sequential_sign_update(weights, presynaptic, postsynaptic, counts, modulation, active,
                           learning_rate, weight_noise, cap, keys, counters):
    """The sign rule applied to an episode's samples one after the other, in place.

    For each seed b with ``active[b]``, m = modulation[b] != 0 and each recorded sample
    t = 0 .. counts[b]-1 in order: W += eta*m*sgn(post_t) sgn(pre_t)^T + xi_t (the
    :func:`~hebbrun.agents.rules.hebbian_term` of the signs), then the cap (a weight that
    would cross +-cap becomes sign*cap), xi_t ~ U(-weight_noise, weight_noise) per weight and
    sample (the thesis code's net3.py ``Agent.train`` called once per sample; sgn(0) = +1).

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
        for t in range(counts[b]):
            for i in range(n_out):
                post = sign(postsynaptic[b, t, i])
                for j in range(n_in):
                    dw = hebbian_term(learning_rate, m, post, sign(presynaptic[b, t, j]))
                    if weight_noise > 0.0:
                        dw += symmetric_noise(keys[b], counters[b], (t * n_out + i) * n_in + j,
                                              weight_noise)
                    weights[b, i, j] = capped(weights[b, i, j] + dw, cap)


@register_agent
class SignNetLearner(Learner):
    """The sign network of MSc thesis, sec. 5-2, for B seeds (see the module docstring).

    Attributes:
        config: the :class:`SignNetConfig` instance it was built from.
        layers: list of (B, n_out, n_in) weights, input -> hidden ... -> output.
        activations: the layer activations of the last ``act``.
        diverged: (B,) bool.
    """

    name = "sign_net"
    config_class = SignNetConfig

    @classmethod
    def declaration(cls, cfg: Any, env: EnvDeclaration) -> LearnerDeclaration:
        # the thesis's 4-12-24-1 on cart-pole; the input layer takes any state (the double
        # pendulum's 6 variables: 6-12-24-1)
        return LearnerDeclaration(observation_dims=None, action="discrete",
                           action_dims=(2,), learns="online", modulations=(EPISODIC, UNMODULATED),
                           env_features=("preprocessing",) if cfg.preprocess else (),
                           role="rounds one logistic output to an action")

    @classmethod
    def check(cls, cfg: Any, env: EnvDeclaration, where: str) -> None:
        n_layers = len(cfg.hidden) + 1
        for key in ("weight_noise", "learn_layers"):
            if len(cfg[key]) != n_layers:
                raise ConfigError(f"{where}.{key}: needs {n_layers} values, one per layer, "
                                  f"got {len(cfg[key])}")

    def __init__(self, cfg: Any, modulation: Modulation, env: EnvDeclaration, batch_size: int,
                 rng: BatchRNG) -> None:
        B = self.batch_size = int(batch_size)
        self.rng = rng
        self.scheme = modulation
        self.diverged = np.zeros(B, dtype=bool)
        self.episodes = np.zeros(B, dtype=np.int64)
        self.episode_return = np.zeros(B)
        self.modulation = np.zeros(B)
        self.stats = LearnerDiagnostics(B)
        self.config = config = typed("agent", cfg)
        self.sizes = [env.observation_dim, *config.hidden, 1]
        self.layers = [init_weights(rng, n_out, n_in, config.init)
                       for n_in, n_out in zip(self.sizes[:-1], self.sizes[1:], strict=False)]
        self.preprocessing = (tuple(np.asarray(v, dtype=np.float64) for v in env.preprocessing)
                              if config.preprocess else None)
        self.memory = EpisodeMemory(B, self.sizes)
        self.activations = [np.zeros((B, n)) for n in self.sizes]
        self._no_noise = np.zeros(B)

    def act(self, observation: np.ndarray, learning: np.ndarray) -> np.ndarray:
        """Propagate (sign hidden layers, logistic output + noise), record the sample for
        the learning seeds, and return the rounded actions (B,) int64."""
        learning = np.asarray(learning, dtype=bool) & ~self.diverged
        keys, counter = self.rng.next_counters()
        x = np.asarray(observation, dtype=np.float64)
        x = x.copy() if self.preprocessing is None else preprocess(x, *self.preprocessing)
        self.activations[0] = x
        noise = np.where(learning | self.config.eval_output_noise, self.config.output_noise, 0.0)
        for layer, weights in enumerate(self.layers):
            last = layer == len(self.layers) - 1
            out = self.activations[layer + 1]
            propagate_layer(weights, self.activations[layer], out, LOGISTIC if last else SIGN,
                            noise if last else self._no_noise, keys, counter)
        u = self.activations[-1]
        self.memory.record([*self.activations[:-1], centred(u)], learning)
        actions = output_to_action(u)
        actions[self.diverged] = 0
        return actions

    def observe(self, feedback: Feedback, learning: np.ndarray) -> None:
        """No real-time learning: only the episode's return is summed."""
        if feedback.reward is not None:
            self.episode_return += feedback.reward

    def end_episode(self, mask: np.ndarray | None = None) -> None:
        """Episode end of the masked seeds: R = return / 200 (eq. 5-7), the episodic
        modulation m (eq. 5-9 m = 1 - R, or a baseline form, see
        :mod:`hebbrun.modulation.episodic`), every recorded sample learned by the sign rule
        (sequentially or summed, ``agent.episode_update``) in the layers that learn; then
        clear the record."""
        mask = np.ones(self.batch_size, dtype=bool) if mask is None else np.asarray(mask, bool)
        m = self.scheme.end_episode(mask, self.episode_return)
        active = mask & ~self.diverged
        self.modulation = np.where(mask, m, 0.0)
        self.stats.add_modulation(m, active & (self.memory.count > 0))
        keys, config = self.rng.keys, self.config
        for layer, weights in enumerate(self.layers):
            if not config.learn_layers[layer]:
                continue
            counters = event_counter(self.episodes, layer)
            pre, post = self.memory.arrays[layer], self.memory.arrays[layer + 1]
            if config.episode_update == "sequential":
                sequential_sign_update(weights, pre, post, self.memory.count, self.modulation,
                                       active, config.learning_rate, config.weight_noise[layer],
                                       config.weight_cap, keys, counters)
            else:
                episode_hebbian_update(weights, pre, post, self.memory.count, self.modulation,
                                       active, config.learning_rate, config.weight_noise[layer],
                                       config.weight_cap, keys, counters, True, False)
        self.scheme.reset(mask)
        self.episode_return[mask] = 0.0
        self.episodes[mask] += 1
        self.memory.clear(mask)
        self.diverged |= ~finite_per_seed(*self.layers)

    def policy(self, index: int, deterministic: bool = True):
        """Seed ``index``'s current network as a function of N observations (learning off, no
        output noise), rounded to the action; only the deterministic policy exists."""
        if not deterministic:
            raise NotImplementedError(f"agent '{self.name}' has only a deterministic policy")
        layers = [w[index] for w in self.layers]
        preprocessing = self.preprocessing
        diverged = bool(self.diverged[index])

        # sign hidden layers, a logistic output (MSc thesis, sec. 5-2)
        activations = [SIGN] * (len(layers) - 1) + [LOGISTIC]

        def act(observations: np.ndarray) -> np.ndarray:
            x = np.asarray(observations, dtype=np.float64)
            if preprocessing is not None:
                x = preprocess(x, *preprocessing)
            x = propagate_frozen(layers, activations, x)
            return np.zeros(x.shape[0], dtype=np.int64) if diverged else output_to_action(x)

        return act

    def diagnostics(self) -> dict[str, np.ndarray | None]:
        """mean/sd of the episode modulations since the last reset, weight norms per layer."""
        mean, sd = self.stats.modulation_stats()
        out: dict[str, np.ndarray | None] = {"mean_modulation": mean, "sd_modulation": sd,
                                             "weight_norm_output": frobenius_norm(self.layers[-1])}
        for i, w in enumerate(self.layers[:-1]):
            out[f"weight_norm_hidden{i + 1}"] = frobenius_norm(w)
        return out

    def reset_diagnostics(self, mask: np.ndarray | None = None) -> None:
        self.stats.reset(mask)

    def state_dict(self) -> dict[str, np.ndarray]:
        state = {f"layer{i}": w.copy() for i, w in enumerate(self.layers)}
        return {**state, "diverged": self.diverged.copy()}

    def load_state_dict(self, state: Mapping[str, np.ndarray]) -> None:
        for i, w in enumerate(self.layers):
            value = np.asarray(state[f"layer{i}"])
            if value.shape != w.shape:
                raise ValueError(f"state layer{i}: shape {value.shape}, expected {w.shape}")
            np.copyto(w, value)
        self.diverged[:] = np.asarray(state["diverged"], dtype=bool)
