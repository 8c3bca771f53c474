"""The car structure: B seeds of a Hebbian car agent (hebbian, raahn, global_reward) on any
env it fits -- the car track (real time, continuous controls) or a discrete-action env such
as cart-pole (eq. 5-3 preprocessing, the logistic output rounded to the action; MSc thesis,
sec. 5-2).

:class:`CarStructureLearner` drives one :class:`~hebbrun.agents.hebbian_network.HebbianNetwork`
with a built :class:`~hebbrun.modulation.base.Modulation`, in this per-tick order
(docs/model.md, "One tick, in order"):

``act`` (tick k):

1. observe y_k (the rangefinders after the last move; on cart-pole the preprocessed state
   x_p = scale (.) x + offset of ``EnvDeclaration.preprocessing``, eq. 5-3);
2. propagate: features x_hat_k = s(W y_k) (eq. 2-6; raahn / global_reward only), outputs
   u_k = s(w x_k) + U(-0.1, 0.1) (x_k = x_hat_k, or y_k for the pure Hebbian agent; with
   ``agent.input_centring`` x_k - 1/2, with ``agent.bias_input`` a constant 1 appended:
   :func:`~hebbrun.agents.hebbian_network.presynaptic_input`; off in the thesis);
3. offer y_k to the novelty buffer (and, with an episodic modulation, record the sample);
4. the actions: u_k as the controls (a steering-only agent on a 2-control car keeps the
   acceleration at 0.5), or the rounded output (1 if u > 0.5) on a discrete env.

``observe`` (after the env step, with the signals at k and k+1):

5. the modulation's ``step`` gives the sample to learn and its m: wall_avoidance judges
   (x_k, u_k) by beta_k vs beta_{k+1}; global_reward computes r_k of the state observed at
   tick k, stores the sample and credits the sample of tick k-N with
   tanh(gamma (r_k - r_{k-N}) / N) (``credit: immediate``: the current sample with
   r_{k+1} after the move, as the thesis appendix code); episodic and none give no m;
6. Hebbian update of the output layer with that sample (eq. 2-12), and on every learning
   tick the weight noise xi, also when m = 0 or no sample is due (the first N ticks of an
   episode under delayed credit): the noise is part of every eq. 2-12 update, as in the
   thesis code (``agent.noise_when_unmodulated: false``: m = 0 or no sample, no update);
7. autoencoder update on 20 distinct buffer samples (eqs. 2-6 .. 2-11).

``end_episode`` (episode ends): with an episodic modulation, every recorded sample of the episode
is learned with its m (eq. 2-12 summed over the episode, eq. 5-9, one noise draw per weight
and episode, also when m = 0; none without ``noise_when_unmodulated``); pending samples and
the modulation memory are dropped; weights and the novelty buffer are kept.

Learning off (per seed) skips 6 and 7; the buffer offer and the modulation memory still
advance (so a seed can resume learning seamlessly), and the output noise stays unless the
agent config sets ``eval_output_noise: false``.

Randomness: three lockstep draws per tick from the batch's :class:`~hebbrun.core.rng.BatchRNG`
(output noise in ``act``; weight noise and autoencoder sample choice in ``observe``; every
seed consumes them whether it learns or not), so a seed's trajectory does not depend on its
batch-mates. Episodic updates draw from per-seed event counters.

Divergence: a seed with a non-finite weight or output is flagged in ``diverged``, stops
learning and acts neutrally (steering u = 0.5; action 0) from then on, so the simulation
stays finite for the others.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np

from hebbrun.agents.base import Learner
from hebbrun.agents.hebbian_network import EpisodeMemory, HebbianNetwork
from hebbrun.agents.networks import event_counter
from hebbrun.agents.rules import centred
from hebbrun.core.config import typed
from hebbrun.core.declarations import (
    EPISODIC,
    REAL_TIME,
    UNMODULATED,
    EnvDeclaration,
    Feedback,
    LearnerDeclaration,
)
from hebbrun.core.rng import BatchRNG
from hebbrun.modulation.base import Modulation

#: acceleration output used when a steering-only agent drives a controls=2 car (MSc thesis,
#: sec. 4-1:
#: "the acceleration control variable u_a is simply set to 0.5 (constant speed)")
CONSTANT_ACCELERATION = 0.5
#: the car network's rangefinders (the rewards read the front one, index 5)
CAR_OBSERVATION = 11


def output_to_action(u: np.ndarray) -> np.ndarray:
    """Round the logistic output (with noise) to the discrete action: 1 if u > 0.5 else 0
    (u = 0.5 exactly, probability zero, goes to 0 as Python's round does)."""
    return (u[:, 0] > 0.5).astype(np.int64)


def preprocess(x: np.ndarray, scale: np.ndarray, offset: np.ndarray,
               out: np.ndarray | None = None) -> np.ndarray:
    """Eq. 5-3-style affine preprocessing x_p = scale (.) x + offset, shape (B, n)."""
    out = np.multiply(x, scale[None, :], out=out)
    out += offset[None, :]
    return out


class CarStructureLearner(Learner):
    """The pure Hebbian car agent (``hebbian``): 11 rangefinders -> 1 steering output, or the
    eq. 5-3 cart-pole network 4 -> 1. Subclasses add the autoencoder (``raahn``) and a second
    output (``global_reward``)."""

    #: with the novelty-RAAHN autoencoder
    feature_layer: ClassVar[bool] = False
    #: Hebbian outputs (controls it drives)
    n_outputs: ClassVar[int] = 1
    #: how pairing messages describe its outputs
    role: ClassVar[str] = "steers (1 output)"
    has_frozen_policy: ClassVar[bool] = True

    @classmethod
    def declaration(cls, cfg: Any, env: EnvDeclaration) -> LearnerDeclaration | None:
        if env.action == "continuous":
            return LearnerDeclaration(
                observation_dims=(CAR_OBSERVATION,), action="continuous",
                action_dims=tuple(c for c in (1, 2) if c >= cls.n_outputs), learns="online",
                modulations=(REAL_TIME, UNMODULATED), role=cls.role)
        if cls.n_outputs != 1:
            return None
        # the eq. 5-3 network of MSc sec. 5-2 on whatever state the env preprocesses
        # (cart-pole's 4 variables, the double pendulum's 6)
        return LearnerDeclaration(
            observation_dims=None, action="discrete", action_dims=(2,),
            learns="online", modulations=(REAL_TIME, EPISODIC, UNMODULATED),
            env_features=("preprocessing",), role="rounds one logistic output to an action")

    @classmethod
    def sample_shape(cls, cfg: Any, env: EnvDeclaration) -> tuple[int, int]:
        n_in = cfg.features if cls.feature_layer else env.observation_dim
        return n_in + int(bool(cfg.bias_input)), cls.n_outputs

    def __init__(self, cfg: Any, modulation: Modulation, env: EnvDeclaration, batch_size: int,
                 rng: BatchRNG) -> None:
        """B seeds on ``env`` with the built ``modulation``; ``cfg`` is the validated agent
        node (or its schema instance: :func:`hebbrun.core.config.typed`)."""
        B = self.batch_size = int(batch_size)
        self.rng = rng
        self.config = config = typed("agent", cfg)
        self.network = HebbianNetwork(config, rng, B, env.observation_dim, self.n_outputs,
                                      self.feature_layer)
        self.scheme = modulation
        self.episodic = modulation.kind == EPISODIC
        self.continuous = env.action == "continuous"
        self.preprocessing = (None if env.preprocessing is None else
                              tuple(np.asarray(v, dtype=np.float64) for v in env.preprocessing))
        # eq. 2-12 per tick: the noise on every learning tick (not for an episodic scheme,
        # whose update is the episode's), or only with a due sample and m != 0
        self.noise_every_tick = config.noise_when_unmodulated and not self.episodic
        self.diverged = np.zeros(B, dtype=bool)
        self.episodes = np.zeros(B, dtype=np.int64)
        self.episode_return = np.zeros(B)
        self.modulation = np.zeros(B)  # m of the last learned sample (or episode)
        self._input = np.zeros((B, env.observation_dim))
        self._alive = np.ones(B, dtype=bool)
        self._pre = self._input
        self._actions = np.full((B, env.action_dim), CONSTANT_ACCELERATION)
        if self.episodic:
            self.memory = EpisodeMemory(B, [self.network.n_in, self.n_outputs])

    # ------------------------------------------------------------------ views for tests

    @property
    def output(self) -> np.ndarray:
        return self.network.output

    @property
    def encoder(self) -> np.ndarray | None:
        return self.network.encoder

    @property
    def novelty_buffer(self):
        return self.network.novelty_buffer

    # ------------------------------------------------------------------ the algorithm

    def act(self, observation: np.ndarray, learning: np.ndarray) -> np.ndarray:
        """Steps 1-4 of the module docstring; returns (B, controls) or (B,) int actions."""
        network = self.network
        np.logical_not(self.diverged, out=self._alive)
        alive = self._alive
        learning = np.asarray(learning, dtype=bool) & alive
        keys, noise_counter = self.rng.next_counters()
        x = self._input
        if self.preprocessing is None:
            np.copyto(x, observation)
        else:
            preprocess(observation, *self.preprocessing, out=x)
        self._pre = network.propagate(x, learning, keys, noise_counter)
        network.offer(x, alive)
        if self.episodic:
            self.memory.record([self._pre.copy(), centred(network.outputs)], learning)
        self.diverged |= ~np.isfinite(network.outputs).all(axis=1)  # weights went bad
        if self.continuous:
            self._actions[:, : self.n_outputs] = network.outputs
            self._actions[self.diverged, : self.n_outputs] = 0.5
            return self._actions
        actions = output_to_action(network.outputs)
        actions[self.diverged] = 0
        return actions

    def observe(self, feedback: Feedback, learning: np.ndarray) -> None:
        """Steps 5-7 of the module docstring, after the env step."""
        network = self.network
        learning = np.asarray(learning, dtype=bool) & ~self.diverged
        keys, weight_noise_counter = self.rng.next_counters()
        _, sample_counter = self.rng.next_counters()
        if feedback.reward is not None:
            self.episode_return += feedback.reward
        m, pre, post, has_sample = self.scheme.step(self._pre, network.outputs, feedback)
        self.modulation = np.where(has_sample, m, 0.0)
        network.stats.add_modulation(self.modulation, has_sample & self._alive)
        network.learn_sample(pre, post, self.modulation,
                             learning if self.noise_every_tick else learning & has_sample, keys,
                             weight_noise_counter)
        network.train_features(learning, keys, sample_counter)
        self.diverged |= ~network.finite()

    def end_episode(self, mask: np.ndarray | None = None) -> None:
        """Episode ends of the masked seeds (see the module docstring)."""
        mask = np.ones(self.batch_size, dtype=bool) if mask is None else np.asarray(mask, bool)
        if self.episodic:
            m = self.scheme.end_episode(mask, self.episode_return)
            active = mask & ~self.diverged
            self.modulation = np.where(mask, m, 0.0)
            self.network.stats.add_modulation(m, active & (self.memory.count > 0))
            self.network.learn_episode(self.memory, self.modulation, active, self.rng.keys,
                                       event_counter(self.episodes, 0))
            self.memory.clear(mask)
        self.scheme.reset(mask)
        self.episode_return[mask] = 0.0
        self.episodes[mask] += 1
        self.diverged |= ~self.network.finite()

    def policy(self, index: int, deterministic: bool = True):
        """Seed ``index``'s current network as a function of N observations (learning off,
        no output noise): the same propagation as :meth:`act`, without the noise, rounded to
        the action on a discrete env (the controls on the car). Only the deterministic
        policy exists (the output noise is drawn in lockstep with the batch)."""
        if not deterministic:
            raise NotImplementedError(f"agent '{self.name}' has only a deterministic policy")
        forward = self.network.frozen(index)
        preprocessing, continuous = self.preprocessing, self.continuous
        diverged = bool(self.diverged[index])
        controls = self._actions.shape[1]

        def act(observations: np.ndarray) -> np.ndarray:
            x = np.asarray(observations, dtype=np.float64)
            if preprocessing is not None:
                x = preprocess(x, *preprocessing)
            x = forward(x)
            n = x.shape[0]
            if continuous:
                actions = np.full((n, controls), CONSTANT_ACCELERATION)
                actions[:, :x.shape[1]] = 0.5 if diverged else x
                return actions
            return np.zeros(n, dtype=np.int64) if diverged else output_to_action(x)

        return act

    def frozen_policy(self):
        """Every seed's current network, batched (:meth:`Learner.frozen_policy`): the
        propagation of :meth:`act` on copies of the weights, without output noise, no buffer
        offer and no learning; diverged seeds act neutrally as in :meth:`act`."""
        forward = self.network.frozen_batch()
        preprocessing, continuous = self.preprocessing, self.continuous
        diverged = self.diverged.copy()
        controls = self._actions.shape[1]
        B = self.batch_size

        def act(observations: np.ndarray) -> np.ndarray:
            x = np.ascontiguousarray(observations, dtype=np.float64)
            if preprocessing is not None:
                x = preprocess(x, *preprocessing)
            x = forward(x)
            if continuous:
                actions = np.full((B, controls), CONSTANT_ACCELERATION)
                actions[:, :x.shape[1]] = x
                actions[diverged, :x.shape[1]] = 0.5
                return actions
            actions = output_to_action(x)
            actions[diverged] = 0
            return actions

        return act

    # ------------------------------------------------------------------ stats, state

    def diagnostics(self) -> dict[str, np.ndarray | None]:
        """See :meth:`HebbianNetwork.diagnostics`."""
        return self.network.diagnostics()

    def reset_diagnostics(self, mask: np.ndarray | None = None) -> None:
        self.network.stats.reset(mask)

    def state_dict(self) -> dict[str, np.ndarray]:
        return {**self.network.state_dict(), "diverged": self.diverged.copy()}

    def load_state_dict(self, state: Mapping[str, np.ndarray]) -> None:
        self.network.load_state_dict(state)
        self.diverged[:] = np.asarray(state["diverged"], dtype=bool)
