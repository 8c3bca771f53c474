"""PPO for S independent seeds at once: stable-baselines3's algorithm with a seed axis.

Proximal Policy Optimization, clipped surrogate objective (Schulman et al. 2017), with
Generalized Advantage Estimation (GAE, Schulman et al. 2016), computed as SB3's ``PPO``
computes it (``stable_baselines3/ppo/ppo.py``, ``common/buffers.py``,
``common/on_policy_algorithm.py``, ``common/policies.py``), for S seeds that step in lockstep:

- actor and critic: separate MLPs (``net_arch_pi``, ``net_arch_vf``, tanh or relu), SB3's
  orthogonal initialisation (or PyTorch's default), one ``torch.Generator`` per seed; when
  their hidden layers match they run as one batched MLP over 2S rows
  (:mod:`hebbrun.rl.actor_critic`);
- continuous actions: a diagonal Gaussian with a state-independent ``log_std`` per seed; the
  stored action and its log-probability are the unclipped sample, the env gets it clipped to
  the action box (:meth:`BatchedPPO.env_actions`); discrete actions: a categorical;
- rollout (S, n_steps, n_envs, ...); a truncated episode's last reward gets
  ``gamma * V(terminal observation)`` (SB3's ``TimeLimit.truncated`` bootstrap);
- update: ``n_epochs`` passes of minibatches, each seed with its own permutation; per-seed
  advantage normalisation, clipped surrogate, value loss (optionally clipped), entropy loss,
  ``loss = pg + ent_coef * ent + vf_coef * vf``, per-seed gradient clipping (``clip_grad``:
  one norm over all parameters as SB3, or the actor's and the critic's separately), Adam;
  ``target_kl`` stops a seed's update at its own minibatch (the seed's parameters, Adam moments
  and step count are frozen from then on, see :class:`~hebbrun.rl.batched_nets.BatchedAdam`).

Cost. No autograd: the networks' forward and backward passes are written by hand
(:class:`~hebbrun.rl.batched_nets.BackpropMLP`) and so is the gradient of the loss
(:meth:`BatchedPPO._loss_gradients`), so a minibatch step is about 75 torch calls for all seeds
(autograd's graph: about 300): per layer a ``baddbmm`` forward, two ``bmm`` and a sum
backward, then one ``cat`` of the gradients, the per-seed norm clipping and one fused Adam
call. Seeds that do not learn from a rollout (``update(frozen=...)``: paused, or already
stopped) cost no minibatch step: the update runs on a workspace of the others alone. The
statistics SB3 logs are computed once per update from a per-sample record. The
numbers are SB3's to float rounding (the tests compare losses, gradients and parameters at
1e-5).

A step of the online loop::

    actions, values, log_probs = agent.act(obs)            # (S, n_envs, ...) numpy
    next_obs, rewards, terminated, truncated, terminal_obs = env.step(agent.env_actions(actions))
    agent.store(obs, actions, rewards, episode_starts, values, log_probs, truncated, terminal_obs)
    episode_starts = terminated | truncated
    obs = next_obs
    if agent.rollout_full:
        stats = agent.update(obs, episode_starts)           # per-seed (S,) arrays

Randomness. Every draw comes from ``rng`` (:class:`hebbrun.core.rng.BatchRNG`, one counter-based
stream per seed, drawn for every seed in lockstep), in this order, so a seed's numbers never
depend on its batch-mates:

- :meth:`BatchedPPO.act` (``deterministic=False``) uses one row of a noise block: the
  Gaussian's standard-normal noise or the uniform of the categorical's inverse CDF. A block
  of n_steps rows is one ``rng.normal((n_steps, n_envs, action_dim))`` or
  ``rng.random((n_steps, n_envs))``, drawn when the previous block is used up (the first
  stochastic act, then every n_steps stochastic acts); deterministic acts draw nothing;
- :meth:`BatchedPPO.update`: one ``rng.random((n_epochs, n_steps * n_envs))``; epoch e's
  minibatch order of a seed is the stable argsort of its row e (samples indexed
  environment-major, ``env * n_steps + step``, as SB3's ``swap_and_flatten``).

The initial parameters of seed s come from ``torch.Generator().manual_seed(init_seeds[s])``,
drawn in SB3's construction order, so they equal those of SB3's ``PPO(..., seed=init_seeds[s])``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import gymnasium as gym
import numba
import numpy as np
import torch

from hebbrun.core.rng import BatchRNG
from hebbrun.rl.actor_critic import ActorCritic
from hebbrun.rl.batched_nets import (
    Activation,
    BatchedAdam,
    BatchedMLP,
    StreamBlock,
    clip_grad_norm_per_seed,
    orthogonal_linear,
    pytorch_default_linear,
    subset_workspace,
)

_LOG_SQRT_2PI = math.log(math.sqrt(2 * math.pi))


@dataclass
class PPOHyperparameters:
    """PPO's hyperparameters, under SB3's names and with SB3's defaults.

    Attributes:
        learning_rate: Adam's learning rate (at the start of a ``linear`` schedule).
        lr_schedule: ``constant``, or ``linear``: from ``learning_rate`` to ``learning_rate *
            lr_final_fraction`` over ``schedule_timesteps`` env steps per seed, then constant.
        n_steps: steps per env in a rollout (the rollout holds n_steps * n_envs samples).
        batch_size: minibatch size.
        n_epochs: passes over the rollout per update.
        gamma: discount factor.
        gae_lambda: GAE's lambda.
        clip_range: the surrogate's clipping epsilon.
        clip_range_vf: clipping of the value change (None: no value clipping).
        normalize_advantage: normalise advantages per minibatch (per seed).
        ent_coef, vf_coef: weights of the entropy and value losses.
        max_grad_norm: per-seed gradient-norm clipping.
        clip_grad: ``joint`` (SB3: one norm over all of a seed's parameters) or ``separate``
            (the actor's parameters and log_std, and the critic's, each clipped to
            ``max_grad_norm`` by its own norm: a large value loss no longer shrinks the
            actor's step).
        target_kl: stop a seed's update when its approximate KL exceeds 1.5 * target_kl.
        net_arch_pi, net_arch_vf: hidden layers of the actor and the critic.
        activation: hidden activation, ``tanh`` or ``relu``.
        ortho_init: SB3's orthogonal initialisation (False: PyTorch's default).
        log_std_init: initial log standard deviation (continuous actions).
        adam_eps: Adam's epsilon (SB3's PPO: 1e-5).
    """

    learning_rate: float = 3e-4
    n_steps: int = 2048
    batch_size: int = 64
    n_epochs: int = 10
    gamma: float = 0.99
    gae_lambda: float = 0.95
    clip_range: float = 0.2
    clip_range_vf: float | None = None
    normalize_advantage: bool = True
    ent_coef: float = 0.0
    vf_coef: float = 0.5
    max_grad_norm: float = 0.5
    clip_grad: Literal["joint", "separate"] = "joint"
    target_kl: float | None = None
    net_arch_pi: list[int] = field(default_factory=lambda: [64, 64])
    net_arch_vf: list[int] = field(default_factory=lambda: [64, 64])
    activation: Activation = "tanh"
    ortho_init: bool = True
    log_std_init: float = 0.0
    adam_eps: float = 1e-5
    lr_schedule: Literal["constant", "linear"] = "constant"
    lr_final_fraction: float = 0.0
    schedule_timesteps: int | None = None

    def __post_init__(self) -> None:
        if self.n_steps < 1 or self.batch_size < 1 or self.n_epochs < 1:
            raise ValueError("n_steps, batch_size and n_epochs must be >= 1")
        if self.normalize_advantage and self.batch_size < 2:
            raise ValueError("normalize_advantage needs batch_size > 1 (as SB3)")
        if self.clip_range_vf is not None and self.clip_range_vf <= 0:
            raise ValueError("clip_range_vf must be positive (None: no value clipping)")
        if self.activation not in ("tanh", "relu"):
            raise ValueError(f"activation: tanh or relu, got {self.activation!r}")
        if self.clip_grad not in ("joint", "separate"):
            raise ValueError(f"clip_grad: joint or separate, got {self.clip_grad!r}")
        if self.lr_schedule not in ("constant", "linear"):
            raise ValueError(f"lr_schedule: constant or linear, got {self.lr_schedule!r}")
        if self.lr_schedule == "linear" and not self.schedule_timesteps:
            raise ValueError("lr_schedule linear needs schedule_timesteps (env steps per seed)")


# --- action distributions (SB3's DiagGaussianDistribution / CategoricalDistribution) -----

def gaussian_log_prob(actions: torch.Tensor, mean: torch.Tensor,
                      log_std: torch.Tensor) -> torch.Tensor:
    """Log-density of a diagonal Gaussian, summed over the action axis.

    Args:
        actions, mean: (S, N, A).
        log_std: (S, A), state independent.

    Returns:
        (S, N) log-probabilities.
    """
    log_std = log_std.unsqueeze(1)
    var = torch.exp(log_std) ** 2
    log_prob = -((actions - mean) ** 2) / (2 * var) - log_std - _LOG_SQRT_2PI
    return log_prob.sum(-1)


def gaussian_entropy(log_std: torch.Tensor) -> torch.Tensor:
    """Entropy of a diagonal Gaussian with log standard deviations ``log_std`` (S, A) -> (S,)."""
    return (0.5 + 0.5 * math.log(2 * math.pi) + log_std).sum(-1)


def categorical_log_prob_entropy(logits: torch.Tensor,
                                 actions: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Log-probabilities of ``actions`` (S, N) int64 under the categoricals of ``logits``
    (S, N, n) and the categoricals' entropies, both (S, N)."""
    log_p = torch.log_softmax(logits, dim=-1)
    log_prob = log_p.gather(-1, actions.unsqueeze(-1)).squeeze(-1)
    entropy = -(log_p * torch.exp(log_p)).sum(-1)
    return log_prob, entropy


# --- Generalized Advantage Estimation (Schulman et al. 2016) -----------------------------

def compute_gae(rewards: np.ndarray, values: np.ndarray, episode_starts: np.ndarray,
                last_values: np.ndarray, last_dones: np.ndarray, gamma: float,
                gae_lambda: float) -> tuple[np.ndarray, np.ndarray]:
    """GAE(lambda) advantages and TD(lambda) returns, SB3's ``compute_returns_and_advantage``.

    ``delta_t = r_t + gamma * V_{t+1} * (1 - start_{t+1}) - V_t``,
    ``A_t = delta_t + gamma * lambda * (1 - start_{t+1}) * A_{t+1}``, ``R_t = A_t + V_t``,
    where after the last step ``V_{t+1}`` is ``last_values`` and ``start_{t+1}`` is
    ``last_dones``. Computed in float32 with SB3's operations in SB3's order (the Python
    floats gamma and gamma * lambda rounded to float32, as numpy does with them), one compiled
    loop over the steps (numba) instead of a few numpy calls per step.

    Args:
        rewards, values, episode_starts: (S, n_steps, n_envs); ``episode_starts[:, t]`` says
            that step t is the first of an episode.
        last_values: (S, n_envs) values of the observations after the rollout.
        last_dones: (S, n_envs) whether the rollout's last step ended an episode.
        gamma, gae_lambda: discount and GAE's lambda.

    Returns:
        (advantages, returns), both (S, n_steps, n_envs) float32.
    """
    rewards = np.ascontiguousarray(rewards, dtype=np.float32)
    values = np.ascontiguousarray(values, dtype=np.float32)
    episode_starts = np.ascontiguousarray(episode_starts, dtype=np.float32)
    last_values = np.ascontiguousarray(last_values, dtype=np.float32)
    last_dones = np.ascontiguousarray(np.asarray(last_dones).astype(np.float32))
    advantages = np.empty_like(rewards)
    _gae_kernel(rewards, values, episode_starts, last_values, last_dones,
                np.float32(gamma), np.float32(gamma * gae_lambda), advantages)
    return advantages, advantages + values


@numba.njit(cache=True)
def _gae_kernel(rewards, values, episode_starts, last_values, last_dones, gamma, gamma_lambda,
                advantages):  # pragma: no cover - compiled
    n_seeds, n_steps, n_envs = rewards.shape
    one = np.float32(1.0)
    for s in range(n_seeds):
        for e in range(n_envs):
            last_gae_lam = np.float32(0.0)
            for step in range(n_steps - 1, -1, -1):
                if step == n_steps - 1:
                    next_non_terminal = one - last_dones[s, e]
                    next_values = last_values[s, e]
                else:
                    next_non_terminal = one - episode_starts[s, step + 1, e]
                    next_values = values[s, step + 1, e]
                delta = (rewards[s, step, e] + gamma * next_values * next_non_terminal
                         - values[s, step, e])
                last_gae_lam = delta + gamma_lambda * next_non_terminal * last_gae_lam
                advantages[s, step, e] = last_gae_lam


def explained_variance(y_pred: np.ndarray, y_true: np.ndarray) -> np.ndarray:
    """SB3's ``explained_variance`` per seed: ``1 - Var[y_true - y_pred] / Var[y_true]`` over
    each row of (S, n) arrays; NaN where Var[y_true] is 0."""
    var_y = np.var(y_true, axis=1)
    var_residual = np.var(y_true - y_pred, axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        ev = 1.0 - var_residual.astype(np.float64) / var_y
    return np.where(var_y == 0, np.nan, ev)


@dataclass
class Rollout:
    """The rollout of S seeds: arrays (S, n_steps, n_envs, ...) filled step by step."""

    observations: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    episode_starts: np.ndarray
    values: np.ndarray
    log_probs: np.ndarray
    pos: int = 0

    @classmethod
    def empty(cls, n_seeds: int, n_steps: int, n_envs: int, observation_dim: int,
              action_dim: int, discrete: bool) -> Rollout:
        """Zeroed storage."""
        shape = (n_seeds, n_steps, n_envs)
        actions = (np.zeros(shape, dtype=np.int64) if discrete
                   else np.zeros((*shape, action_dim), dtype=np.float32))
        return cls(np.zeros((*shape, observation_dim), dtype=np.float32), actions,
                   np.zeros(shape, np.float32), np.zeros(shape, np.float32),
                   np.zeros(shape, np.float32), np.zeros(shape, np.float32))

    @property
    def full(self) -> bool:
        return self.pos == self.rewards.shape[1]

    ARRAYS = ("observations", "actions", "rewards", "episode_starts", "values", "log_probs")


@dataclass
class _Minibatch:
    """One minibatch of every seed (S, b, ...) and where its per-sample numbers are recorded."""

    size: int
    actions: torch.Tensor
    old_values: torch.Tensor
    old_log_probs: torch.Tensor
    advantages: torch.Tensor
    returns: torch.Tensor
    onehot: torch.Tensor | None
    log_ratio: torch.Tensor
    surrogate: torch.Tensor
    value_error: torch.Tensor
    entropy: torch.Tensor


@dataclass
class _UpdateRecord:
    """What an update's minibatches leave for its statistics (computed once at the end):
    per epoch e and sample, (E, S, N): the log-ratio, the clipped surrogate's min term, the
    value error; per minibatch k (K = E x minibatches per epoch), (K, S): the gradient norm,
    whether the seed's numbers count (``trained``: active before the target_kl check) and
    whether it stepped; the entropies (discrete, per sample) or the sums of log_std
    (continuous, per minibatch)."""

    log_ratio: torch.Tensor
    surrogate: torch.Tensor
    value_error: torch.Tensor
    entropy: torch.Tensor
    grad_norm: torch.Tensor
    trained: np.ndarray
    stepped: np.ndarray

    @classmethod
    def empty(cls, n_epochs: int, n_minibatches: int, n_seeds: int, n_samples: int,
              discrete: bool) -> _UpdateRecord:
        per_sample = (n_epochs, n_seeds, n_samples)
        per_step = (n_epochs * n_minibatches, n_seeds)
        return cls(torch.zeros(per_sample), torch.zeros(per_sample), torch.zeros(per_sample),
                   torch.zeros(per_sample if discrete else per_step), torch.zeros(per_step),
                   np.zeros(per_step, dtype=bool), np.zeros(per_step, dtype=bool))


#: the statistics of :meth:`BatchedPPO.update` that are NaN for a seed that did not learn
_UPDATE_STATISTICS = ("pg_loss", "value_loss", "entropy_loss", "clip_fraction", "approx_kl",
                      "loss", "grad_norm")


def _gather(samples: torch.Tensor, order: torch.Tensor) -> torch.Tensor:
    """``samples[s, order[s]]`` for every seed s: samples (S, N, ...), order (S, N)."""
    index = order.view(*order.shape, *([1] * (samples.dim() - 2))).expand(samples.shape)
    return torch.gather(samples, 1, index)


def clip_grad_norm_per_part(grad: torch.Tensor, max_norm: float, critic: slice,
                            norm_out: torch.Tensor | None = None) -> torch.Tensor:
    """Clip each seed's actor and critic gradients separately, in place: the critic's columns
    ``grad[:, critic]`` by their own 2-norm, the rest (the actor and log_std) by theirs, each
    with torch's ``clip_grad_norm_`` formula (``max_norm / (norm + 1e-6)`` clamped at 1).

    Args:
        grad: (S, P) gradients, one row per seed.
        max_norm: the largest norm each part keeps.
        critic: the critic's (contiguous) columns of a row.
        norm_out: optional (S,) tensor for the joint norms before clipping.

    Returns:
        (S,) joint gradient norms before clipping (as :func:`clip_grad_norm_per_seed`).
    """
    parts = (grad[:, :critic.start], grad[:, critic], grad[:, critic.stop:])
    head, critic_norm, tail = (torch.linalg.vector_norm(part, 2, dim=1) for part in parts)
    actor_norm = torch.hypot(head, tail)
    total_norm = torch.hypot(actor_norm, critic_norm, out=norm_out)
    for part, norm in ((parts[0], actor_norm), (parts[1], critic_norm), (parts[2], actor_norm)):
        part.mul_(torch.clamp_(max_norm / (norm + 1e-6), max=1.0).unsqueeze(1))
    return total_norm


def _critic_columns(params) -> slice:
    """The critic's columns of a parameter-bank row (its entries are stored together in
    either layout of :class:`~hebbrun.rl.actor_critic.ActorCritic`)."""
    spans = [span for name, span in params.offsets.items()
             if name.startswith(("critic.", "_critic."))]
    start, stop = min(s for s, _ in spans), max(e for _, e in spans)
    if sum(e - s for s, e in spans) != stop - start:
        raise ValueError("the critic's parameters are not contiguous in the bank")
    return slice(start, stop)


def _normalized(advantages: torch.Tensor) -> torch.Tensor:
    """Advantages normalised over the last axis (SB3: ``(A - mean) / (std + 1e-8)``, torch's
    unbiased std), per seed and minibatch."""
    std, mean = torch.std_mean(advantages, dim=-1, keepdim=True)
    return (advantages - mean).div_(std.add_(1e-8))


class BatchedPPO:
    """S independent PPO agents (SB3's ``PPO`` with ``MlpPolicy``) stepping in lockstep.

    Args:
        observation_dim: length of an observation vector.
        action_space: ``gym.spaces.Box`` (1-D, continuous) or ``gym.spaces.Discrete``.
        hyperparameters: :class:`PPOHyperparameters`.
        rng: the seeds' random streams (S = ``rng.batch_size``); see the module docstring for
            the draws. The caller owns it (and its counter, for checkpoints).
        init_seeds: one integer per seed for its initial parameters.
        n_envs: envs per seed.

    All arrays in and out have the seed axis first: observations (S, n_envs, obs_dim),
    actions (S, n_envs, action_dim) float32 or (S, n_envs) int64, values / log-probabilities /
    rewards / flags (S, n_envs). Every method acts on all seeds together.

    The networks (:class:`~hebbrun.rl.actor_critic.ActorCritic`) run forward and backward
    without autograd: the minibatch step computes the gradient of PPO's loss by hand (see
    :meth:`_loss_gradients`), a few dozen torch calls for every seed at once.
    """

    def __init__(self, observation_dim: int, action_space: gym.spaces.Space,
                 hyperparameters: PPOHyperparameters, rng: BatchRNG,
                 init_seeds: Sequence[int], n_envs: int = 1) -> None:
        hp = hyperparameters
        self.hp = hp
        self.rng = rng
        self.n_seeds = S = rng.batch_size
        if len(init_seeds) != S:
            raise ValueError(f"{len(init_seeds)} init_seeds for {S} seeds")
        self.n_envs = int(n_envs)
        self.observation_dim = int(observation_dim)
        if isinstance(action_space, gym.spaces.Discrete):
            self.discrete = True
            self.action_dim = int(action_space.n)
            self.action_low = self.action_high = None
        elif isinstance(action_space, gym.spaces.Box) and len(action_space.shape) == 1:
            self.discrete = False
            self.action_dim = int(action_space.shape[0])
            self.action_low = action_space.low.astype(np.float32)
            self.action_high = action_space.high.astype(np.float32)
        else:
            raise ValueError(f"action space must be Discrete or a 1-D Box, got {action_space}")

        self._build(S)
        pi_sizes = [self.observation_dim, *hp.net_arch_pi, self.action_dim]
        vf_sizes = [self.observation_dim, *hp.net_arch_vf, 1]
        self._initialise(pi_sizes, vf_sizes, [int(seed) for seed in init_seeds])
        self._workspace: BatchedPPO | None = None  # see _subset_workspace

        self.rollout = Rollout.empty(S, hp.n_steps, self.n_envs, self.observation_dim,
                                     self.action_dim, self.discrete)
        # sampling noise, drawn n_steps acts at a time
        if self.discrete:
            self.noise = StreamBlock(rng, "random", (self.n_envs,), hp.n_steps)
        else:
            self.noise = StreamBlock(rng, "normal", (self.n_envs, self.action_dim), hp.n_steps)
        self.num_timesteps = 0  # env steps per seed so far (n_envs per store)
        # epochs of updates per seed (SB3's _n_updates; fewer for a seed stopped by target_kl)
        self.n_updates = np.zeros(S, dtype=np.int64)

    def _build(self, S: int) -> None:
        """Networks, parameters and optimizer of S seeds (zeros; the layout every instance
        with these hyperparameters shares)."""
        hp = self.hp
        # Parameters: actor MLP (its last layer is SB3's action_net), critic MLP (its last
        # layer is value_net), log_std; one bank, as SB3 has one optimizer for all of them.
        self.nets = ActorCritic(S, self.observation_dim, self.action_dim, hp.net_arch_pi,
                                hp.net_arch_vf, hp.activation, log_std=not self.discrete)
        self.params = self.nets.params
        # reference networks on the same parameters (forward only): policy snapshots
        self.actor = BatchedMLP.from_bank(self.params, "actor", hp.activation)
        self.critic = BatchedMLP.from_bank(self.params, "critic", hp.activation)
        self.log_std = None if self.discrete else self.params["log_std"]
        self.optimizer = BatchedAdam(self.params.flat, eps=hp.adam_eps)

    def _subset_workspace(self, n: int) -> BatchedPPO:
        """A BatchedPPO of n seeds with this one's layout and hyperparameters, without
        streams, rollout or initial parameters: where the update of n of the seeds runs
        (:meth:`update`). The last one is kept for the next update of n seeds."""
        self._workspace = subset_workspace(self, self._workspace, n, (
            "hp", "observation_dim", "action_dim", "discrete"))
        return self._workspace

    @torch.no_grad()
    def _copy_seeds(self, workspace: BatchedPPO, seeds: np.ndarray, back: bool) -> None:
        """Seeds ``seeds``' parameters and Adam states into ``workspace`` (its seed i is
        ``seeds[i]``), or with ``back`` from it into their rows."""
        if back:
            self.params.flat[torch.from_numpy(seeds)] = workspace.params.flat
            self.optimizer.copy_rows(workspace.optimizer, rows=seeds)
        else:
            workspace.params.flat.copy_(self.params.flat[torch.from_numpy(seeds)])
            workspace.optimizer.copy_rows(self.optimizer, source_rows=seeds)

    def _sb3_layer_names(self) -> list[tuple[str, str, float]]:
        """(our layer, SB3's module, orthogonal gain) in SB3's construction order: the actor's
        hidden layers, the critic's, then the action head and the value head."""
        n_pi = len(self.hp.net_arch_pi)
        n_vf = len(self.hp.net_arch_vf)
        hidden_gain = math.sqrt(2)
        return ([(f"actor.{i}", f"mlp_extractor.policy_net.{2 * i}", hidden_gain)
                 for i in range(n_pi)]
                + [(f"critic.{i}", f"mlp_extractor.value_net.{2 * i}", hidden_gain)
                   for i in range(n_vf)]
                + [(f"actor.{n_pi}", "action_net", 0.01), (f"critic.{n_vf}", "value_net", 1.0)])

    def _initialise(self, pi_sizes: list[int], vf_sizes: list[int],
                    init_seeds: list[int]) -> None:
        """Each seed's parameters from its own generator, drawn as SB3 draws them: every
        ``nn.Linear`` gets PyTorch's default init when SB3 builds it (this consumes the
        generator even where the orthogonal init overwrites it), then, with ortho_init, the
        orthogonal init in the same order (gains sqrt(2) hidden, 0.01 policy head, 1 value)."""
        sizes = {"actor": pi_sizes, "critic": vf_sizes}

        def dims(layer: str) -> tuple[int, int]:
            net, index = layer.split(".")
            return sizes[net][int(index)], sizes[net][int(index) + 1]

        layers = self._sb3_layer_names()
        for seed, init_seed in enumerate(init_seeds):
            generator = torch.Generator().manual_seed(init_seed)
            drawn = {name: pytorch_default_linear(*dims(name), generator)
                     for name, _, _ in layers}
            if self.hp.ortho_init:
                drawn = {name: orthogonal_linear(*dims(name), gain, generator)
                         for name, _, gain in layers}
            for name, (weight, bias) in drawn.items():
                self.params.set_linear(name, seed, weight, bias)
        if self.log_std is not None:
            with torch.no_grad():
                self.log_std.fill_(self.hp.log_std_init)

    # --- acting ---------------------------------------------------------------------------

    def _forward(self, observations: np.ndarray) -> tuple[torch.Tensor, torch.Tensor]:
        """Actor output (S, n_envs, A) and values (S, n_envs) (inference buffers)."""
        obs = np.asarray(observations)
        if obs.shape != (self.n_seeds, self.n_envs, self.observation_dim):
            raise ValueError(f"observations: shape {obs.shape}, expected "
                             f"{(self.n_seeds, self.n_envs, self.observation_dim)}")
        return self.nets.forward(self.nets.input(obs), train=False)

    def act(self, observations: np.ndarray,
            deterministic: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Actions, values and log-probabilities of every seed's policy (SB3's policy
        ``forward``); the actions are what :meth:`store` takes (continuous: unclipped),
        :meth:`env_actions` makes them the env's.

        Args:
            observations: (S, n_envs, obs_dim).
            deterministic: the mode (mean / most probable action) instead of a sample; uses
                no noise.

        Returns:
            actions (S, n_envs, action_dim) float32 or (S, n_envs) int64; values and
            log-probabilities (S, n_envs) float32.
        """
        out, values_t = self._forward(observations)
        values = values_t.numpy().copy()
        if self.discrete:
            probs = torch.softmax(out, dim=-1)
            if deterministic:
                actions = torch.argmax(probs, dim=-1)
            else:
                # inverse CDF of the seed's uniform: the first action whose CDF reaches it
                uniform = torch.from_numpy(self.noise.next()).unsqueeze(-1)
                cdf = torch.cumsum(probs, dim=-1)
                actions = (cdf < uniform).sum(-1).clamp_(max=self.action_dim - 1)
            log_probs, _ = categorical_log_prob_entropy(out, actions)
            return actions.numpy(), values, log_probs.numpy()
        # diagonal Gaussian, in numpy on these few numbers (cheaper than torch calls)
        mean = out.numpy()
        log_std = self.log_std.numpy()[:, None, :]
        if deterministic:
            noise = np.zeros_like(mean)
            actions = mean.copy()
        else:
            noise = self.noise.next()
            actions = mean + noise * np.exp(log_std)  # SB3's rsample: loc + eps * scale
        # the density at the sample, from its standard-normal noise ((a - mean) / std)
        log_probs = (-0.5 * noise * noise - log_std - np.float32(_LOG_SQRT_2PI)).sum(-1)
        return actions, values, log_probs

    def env_actions(self, actions: np.ndarray) -> np.ndarray:
        """The actions the env gets: continuous ones clipped to the action box (as SB3's
        ``collect_rollouts`` clips them), discrete ones unchanged."""
        if self.discrete:
            return actions
        return np.clip(actions, self.action_low, self.action_high)

    def predict_values(self, observations: np.ndarray) -> np.ndarray:
        """The critic's values V(observations), (S, n_envs) float32."""
        return self._forward(observations)[1].numpy().copy()

    @torch.no_grad()
    def evaluate(self, observations: np.ndarray,
                 actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """SB3's ``evaluate_actions``: values, log-probabilities and entropies, (S, n_envs)
        each, of given actions."""
        out, values = self._forward(observations)
        log_probs, entropy = self._log_prob_entropy(out, self._actions(actions))
        if entropy.dim() == 1:
            entropy = entropy.unsqueeze(1).expand_as(log_probs)
        return values.numpy().copy(), log_probs.numpy(), entropy.numpy()

    def _actions(self, actions: np.ndarray) -> torch.Tensor:
        if self.discrete:
            return torch.from_numpy(np.ascontiguousarray(actions, dtype=np.int64))
        return torch.from_numpy(np.ascontiguousarray(actions, dtype=np.float32))

    def _log_prob_entropy(self, out: torch.Tensor,
                          actions: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(S, N) log-probabilities; entropies (S, N) (categorical) or (S,) (Gaussian)."""
        if self.discrete:
            return categorical_log_prob_entropy(out, actions)
        return gaussian_log_prob(actions, out, self.log_std), gaussian_entropy(self.log_std)

    # --- rollout --------------------------------------------------------------------------

    @property
    def rollout_full(self) -> bool:
        """The rollout holds n_steps steps: time for :meth:`update`."""
        return self.rollout.full

    def store(self, observations: np.ndarray, actions: np.ndarray, rewards: np.ndarray,
              episode_starts: np.ndarray, values: np.ndarray, log_probs: np.ndarray,
              truncated: np.ndarray | None = None,
              terminal_observations: np.ndarray | None = None) -> None:
        """Add one step of every seed to the rollout (SB3's ``RolloutBuffer.add``).

        Args:
            observations: (S, n_envs, obs_dim) the observations acted on.
            actions, values, log_probs: what :meth:`act` returned for them.
            rewards: (S, n_envs) the env's rewards.
            episode_starts: (S, n_envs) whether ``observations`` start an episode (SB3's
                ``_last_episode_starts``: True at the first step and after every done).
            truncated: (S, n_envs) whether the step ended its episode by truncation (time
                limit, the protocol's end) without a termination. As SB3 does for
                ``TimeLimit.truncated``, the reward then gets ``gamma * V(terminal obs)``.
            terminal_observations: (S, n_envs, obs_dim) the observations that ended the
                truncated episodes (other rows are ignored); needed when any is truncated.
        """
        rollout = self.rollout
        if rollout.full:
            raise RuntimeError("the rollout is full: call update() first")
        t = rollout.pos
        rollout.rewards[:, t] = rewards
        if truncated is not None and np.any(truncated):
            if terminal_observations is None:
                raise ValueError("truncated episodes need their terminal_observations")
            # the values of every seed's terminal row are computed (lockstep), only truncated
            # ones are used, so a seed's reward does not depend on its batch-mates
            terminal_values = self.predict_values(terminal_observations)
            bootstrapped = rollout.rewards[:, t] + np.float32(self.hp.gamma) * terminal_values
            np.copyto(rollout.rewards[:, t], bootstrapped, where=np.asarray(truncated, bool))
        rollout.observations[:, t] = observations
        rollout.actions[:, t] = actions
        rollout.episode_starts[:, t] = episode_starts
        rollout.values[:, t] = values
        rollout.log_probs[:, t] = log_probs
        rollout.pos += 1
        self.num_timesteps += self.n_envs

    # --- update ---------------------------------------------------------------------------

    def learning_rate_now(self) -> float:
        """The learning rate of the next update (constant, or the linear schedule at
        ``num_timesteps``)."""
        hp = self.hp
        if hp.lr_schedule == "constant":
            return float(hp.learning_rate)
        done = min(1.0, self.num_timesteps / float(hp.schedule_timesteps))
        final = hp.learning_rate * hp.lr_final_fraction
        return float(hp.learning_rate + (final - hp.learning_rate) * done)

    def _loss_gradients(self, minibatch: _Minibatch, out: torch.Tensor,
                        values: torch.Tensor) -> torch.Tensor:
        """The gradient of PPO's loss (SB3's ``train`` loop body) with respect to the actor's
        output, the values and log_std, written into the networks' gradient targets, by hand;
        the per-sample numbers of the statistics go to the minibatch's record slices.

        Per seed, over its b samples, with ``lp`` the log-probability of the stored action,
        ``r = exp(lp - lp_old)`` and A the (normalised) advantage:

        - ``pg_loss = -mean(min(A r, A clip(r, 1 - eps, 1 + eps)))``: where the unclipped
          term is the smaller (or both are equal: inside the clip range) the gradient is
          ``d pg / d lp = -A r / b``, elsewhere 0 (torch's min and clamp backward);
        - Gaussian: ``lp = sum_a -z_a^2 / 2 - log std_a - log sqrt(2 pi)`` with
          ``z = (action - mean) / std``: ``d lp / d mean = z / std``,
          ``d lp / d log_std = z^2 - 1``; the entropy loss ``-sum(log std) - const`` adds
          ``-ent_coef`` to d/d log_std;
        - categorical: ``d lp / d logits = onehot(action) - p``; the entropy loss
          ``-mean(H)`` adds ``ent_coef / b * p (log p + H)``;
        - ``value_loss = mean((R - v_pred)^2)`` (``v_pred`` the value, or the old value plus
          the change clipped to ``clip_range_vf``, whose gradient passes only inside the
          range): ``d / d v = 2 (v_pred - R) / b`` times ``vf_coef``.

        Returns:
            (S, b) the ratios r (for the target_kl check).
        """
        hp = self.hp
        b = minibatch.size
        d_out, d_values = self.nets.grad_targets(b)
        advantages = minibatch.advantages
        if self.discrete:
            log_p = torch.log_softmax(out, dim=-1)
            p = torch.exp(log_p)
            log_prob = log_p.gather(-1, minibatch.actions.unsqueeze(-1)).squeeze(-1)
            p_log_p = p * log_p
            entropy = torch.neg(p_log_p.sum(-1), out=minibatch.entropy)
        else:
            log_std = self.log_std
            std = torch.exp(log_std)
            z = (minibatch.actions - out).div_(std.unsqueeze(1))
            z2 = z * z
            log_prob = z2.sum(-1).mul_(-0.5).sub_(
                log_std.sum(-1, keepdim=True).add_(self.action_dim * _LOG_SQRT_2PI))
            torch.sum(log_std, -1, out=minibatch.entropy)  # the entropy up to a constant
        log_ratio = torch.sub(log_prob, minibatch.old_log_probs, out=minibatch.log_ratio)
        ratio = torch.exp(log_ratio)
        surrogate = advantages * ratio
        clipped = advantages * torch.clamp(ratio, 1 - hp.clip_range, 1 + hp.clip_range)
        torch.minimum(surrogate, clipped, out=minibatch.surrogate)
        # -b * d pg_loss / d lp
        g = surrogate.mul_(surrogate <= clipped)
        if self.discrete:
            d_logits = torch.sub(minibatch.onehot, p).mul_(g.unsqueeze(-1)).mul_(-1.0 / b)
            if hp.ent_coef:
                d_entropy = (log_p + entropy.unsqueeze(-1)).mul_(p).mul_(hp.ent_coef / b)
                d_logits.add_(d_entropy)
            d_out.copy_(d_logits)
        else:
            # -b * d pg_loss / d log_std = sum_b g (z^2 - 1); the entropy loss adds -ent_coef
            d_log_std = self.nets.d_log_std
            torch.sub(torch.mul(z2, g.unsqueeze(-1)).sum(1), g.sum(1, keepdim=True),
                      out=d_log_std)
            d_log_std.mul_(-1.0 / b).sub_(hp.ent_coef)
            # d pg_loss / d mean = -g z / (b std)
            torch.mul(z.mul_(g.unsqueeze(-1)), std.reciprocal().mul_(-1.0 / b).unsqueeze(1),
                      out=d_out)
        if hp.clip_range_vf is None:
            values_pred = values
            in_range = None
        else:
            change = values - minibatch.old_values
            clamped = torch.clamp(change, -hp.clip_range_vf, hp.clip_range_vf)
            values_pred = minibatch.old_values + clamped
            in_range = change == clamped
        error = torch.sub(values_pred, minibatch.returns, out=minibatch.value_error)
        torch.mul(error, 2.0 * hp.vf_coef / b, out=d_values)
        if in_range is not None:
            d_values.mul_(in_range)
        return ratio

    def update(self, last_observations: np.ndarray, last_dones: np.ndarray,
               frozen: np.ndarray | None = None) -> dict[str, np.ndarray]:
        """Returns and advantages of the full rollout, then PPO's update of every seed (SB3's
        ``compute_returns_and_advantage`` and ``train``); empties the rollout.

        Args:
            last_observations: (S, n_envs, obs_dim) the observations after the rollout's
                last step.
            last_dones: (S, n_envs) whether that step ended its episode.
            frozen: (S,) bool, seeds that do not learn from this rollout: their parameters,
                Adam moments and step counts stay, and they cost no minibatch step (the
                steps run on a workspace of the other seeds alone, with the same bits as in
                a batch of every seed). The draws are the same, so the others' numbers do not
                depend on it.

        Returns:
            Per-seed (S,) float64 statistics, SB3's logger values: ``pg_loss``,
            ``value_loss``, ``entropy_loss``, ``clip_fraction`` (means over the minibatches
            the seed trained on), ``approx_kl`` (mean over its last epoch), ``loss`` (its last
            minibatch), ``explained_variance``; and ``grad_norm`` (mean norm before clipping
            over the seed's steps), ``n_minibatch_steps`` (steps taken, fewer with
            ``target_kl``, 0 when frozen), ``learning_rate``. A frozen seed's losses,
            ``clip_fraction``, ``approx_kl`` and ``grad_norm`` are NaN.
        """
        hp = self.hp
        rollout = self.rollout
        if not rollout.full:
            raise RuntimeError(f"the rollout holds {rollout.pos} of {hp.n_steps} steps")
        S = self.n_seeds
        N = hp.n_steps * self.n_envs

        # 1. Generalized Advantage Estimation over the rollout (Schulman et al. 2016)
        last_values = self.predict_values(last_observations)
        advantages, returns = compute_gae(rollout.rewards, rollout.values,
                                          rollout.episode_starts, last_values, last_dones,
                                          hp.gamma, hp.gae_lambda)

        # 2. one sample axis per seed, environment-major (SB3's swap_and_flatten)
        def samples(array: np.ndarray) -> torch.Tensor:
            swapped = np.ascontiguousarray(array.swapaxes(1, 2))
            return torch.from_numpy(swapped.reshape(S, N, *array.shape[3:]))

        observations = samples(rollout.observations)
        data = [samples(rollout.actions), samples(rollout.values), samples(rollout.log_probs),
                samples(advantages), samples(returns)]
        # every epoch's minibatch order from one lockstep draw: always n_epochs orders, so
        # that the number of draws does not depend on early stops (target_kl) or frozen seeds
        orders = np.argsort(self.rng.random((hp.n_epochs, N)), axis=-1, kind="stable")
        lr = self.learning_rate_now()

        # 3. the minibatch steps of the seeds that learn; frozen ones cost nothing: the steps
        # run on a workspace of the others alone (the same bits, no computation mixes seeds)
        learning = (np.ones(S, dtype=bool) if frozen is None
                    else ~np.asarray(frozen, dtype=bool).reshape(S))
        seeds = np.flatnonzero(learning)
        stats = {name: np.full(S, np.nan) for name in _UPDATE_STATISTICS}
        stats["n_minibatch_steps"] = np.zeros(S)
        if seeds.size:
            worker = self
            if seeds.size < S:
                worker = self._subset_workspace(seeds.size)
                self._copy_seeds(worker, seeds, back=False)
                rows = torch.from_numpy(seeds)
                observations, data = observations[rows], [tensor[rows] for tensor in data]
                orders = orders[seeds]
            record, epochs = worker._train_epochs(observations, data, orders, lr)
            if worker is not self:
                self._copy_seeds(worker, seeds, back=True)
            self.n_updates[seeds] += epochs
            for name, value in worker._statistics(record, N).items():
                stats[name][seeds] = value
        stats["explained_variance"] = explained_variance(rollout.values.reshape(S, -1),
                                                         returns.reshape(S, -1))
        stats["learning_rate"] = np.full(S, lr)
        rollout.pos = 0
        return stats

    def _train_epochs(self, observations: torch.Tensor, data: list[torch.Tensor],
                      orders: np.ndarray, lr: float) -> tuple[_UpdateRecord, np.ndarray]:
        """SB3's ``train`` loop for every seed of this instance: ``n_epochs`` passes of
        minibatch steps over the samples (S, N, ...) (``data``: actions, values,
        log-probabilities, advantages, returns) in each seed's epoch orders (S, n_epochs, N);
        a seed stops at its own minibatch when ``target_kl`` is exceeded.

        Returns:
            The update's record and (S,) the epochs each seed took part in (SB3's
            ``_n_updates``).
        """
        hp = self.hp
        S = self.n_seeds
        N = observations.shape[1]
        B = hp.batch_size
        starts = list(range(0, N, B))
        n_minibatches = len(starts)
        record = _UpdateRecord.empty(hp.n_epochs, n_minibatches, S, N, self.discrete)
        critic = _critic_columns(self.params) if hp.clip_grad == "separate" else None
        # whole-epoch advantage normalisation when the minibatches tile the epoch
        normalize_by_epoch = hp.normalize_advantage and N % B == 0 and B > 1

        # `active`: seeds whose update goes on (target_kl)
        active = np.ones(S, dtype=bool)
        epochs = np.zeros(S, dtype=np.int64)
        for epoch in range(hp.n_epochs):
            in_epoch = active.copy()
            # each seed's samples in its epoch order; minibatches are slices of it
            order = torch.from_numpy(orders[:, epoch])
            inputs = self.nets.gather_input(observations, order)
            actions, old_values, old_log_probs, epoch_advantages, epoch_returns = (
                _gather(tensor, order) for tensor in data)
            if normalize_by_epoch:
                epoch_advantages = _normalized(epoch_advantages.view(S, n_minibatches, B)
                                               ).view(S, N)
            onehot = (torch.nn.functional.one_hot(actions, self.action_dim).float()
                      if self.discrete else None)
            # every minibatch's slices, one split per tensor
            pieces = {name: tensor.split(B, dim=1) for name, tensor in (
                ("inputs", inputs), ("actions", actions), ("old_values", old_values),
                ("old_log_probs", old_log_probs), ("advantages", epoch_advantages),
                ("returns", epoch_returns), ("log_ratio", record.log_ratio[epoch]),
                ("surrogate", record.surrogate[epoch]),
                ("value_error", record.value_error[epoch]))}
            if self.discrete:
                pieces["onehot"] = onehot.split(B, dim=1)
                pieces["entropy"] = record.entropy[epoch].split(B, dim=1)
            for j in range(n_minibatches):
                k = epoch * n_minibatches + j
                minibatch_advantages = pieces["advantages"][j]
                if (hp.normalize_advantage and not normalize_by_epoch
                        and minibatch_advantages.shape[1] > 1):
                    minibatch_advantages = _normalized(minibatch_advantages)
                minibatch = _Minibatch(
                    size=int(minibatch_advantages.shape[1]), actions=pieces["actions"][j],
                    old_values=pieces["old_values"][j],
                    old_log_probs=pieces["old_log_probs"][j], advantages=minibatch_advantages,
                    returns=pieces["returns"][j],
                    onehot=pieces["onehot"][j] if self.discrete else None,
                    log_ratio=pieces["log_ratio"][j], surrogate=pieces["surrogate"][j],
                    value_error=pieces["value_error"][j],
                    entropy=pieces["entropy"][j] if self.discrete else record.entropy[k])
                out, values = self.nets.forward(pieces["inputs"][j])
                ratio = self._loss_gradients(minibatch, out, values)
                # SB3 logs a minibatch's numbers before its target_kl check
                record.trained[k] = active
                if hp.target_kl is not None:
                    # the "k3" estimator of KL(old || new) (SB3's approx_kl), compared in
                    # float32 as SB3 compares its float32 approx_kl
                    approx_kl = (ratio - 1 - minibatch.log_ratio).mean(1).numpy()
                    active = active & ~(approx_kl > np.float32(1.5 * hp.target_kl))
                if not active.any():
                    break
                grad = self.nets.backward()
                if critic is None:
                    clip_grad_norm_per_seed(grad, hp.max_grad_norm, norm_out=record.grad_norm[k])
                else:
                    clip_grad_norm_per_part(grad, hp.max_grad_norm, critic,
                                            norm_out=record.grad_norm[k])
                self.optimizer.step(grad, lr, active)
                record.stepped[k] = active
            epochs[in_epoch] += 1
            if not active.any():
                break
        return record, epochs

    def _statistics(self, record: _UpdateRecord, n_samples: int) -> dict[str, np.ndarray]:
        """SB3's logged numbers from the per-sample record of an update, for the minibatches
        each seed trained on (see :meth:`update`)."""
        hp = self.hp
        E, S = record.log_ratio.shape[:2]
        B = hp.batch_size
        starts = list(range(0, n_samples, B))
        n_minibatches = len(starts)
        ratio = torch.exp(record.log_ratio)
        per_sample = {"pg_loss": record.surrogate, "value_loss": record.value_error ** 2,
                      "approx_kl": (ratio - 1) - record.log_ratio,
                      "clip_fraction": ((ratio - 1).abs() > hp.clip_range).float()}
        if self.discrete:
            per_sample["entropy"] = record.entropy

        def by_minibatch(tensor: torch.Tensor) -> torch.Tensor:
            """(E, S, N) -> (K, S) means over each minibatch's samples."""
            if n_samples % B == 0:
                means = tensor.view(E, S, n_minibatches, B).mean(-1)
            else:
                means = torch.stack([tensor[:, :, start:start + B].mean(-1)
                                     for start in starts], dim=2)
            return means.permute(0, 2, 1).reshape(E * n_minibatches, S)

        means = {name: by_minibatch(tensor) for name, tensor in per_sample.items()}
        means["pg_loss"] = -means["pg_loss"]
        if self.discrete:
            means["entropy_loss"] = -means.pop("entropy")
        else:
            means["entropy_loss"] = -(record.entropy
                                      + self.action_dim * (0.5 + 0.5 * math.log(2 * math.pi)))
        means["loss"] = (means["pg_loss"] + hp.ent_coef * means["entropy_loss"]
                         + hp.vf_coef * means["value_loss"])
        numbers = {name: value.numpy().astype(np.float64) for name, value in means.items()}
        trained, stepped = record.trained, record.stepped
        count = trained.sum(0)
        # a seed stopped by target_kl before its first step gets a NaN grad_norm, no warning
        with np.errstate(invalid="ignore", divide="ignore"):
            stats = {name: np.where(trained, numbers[name], 0.0).sum(0) / count
                     for name in ("pg_loss", "value_loss", "entropy_loss", "clip_fraction")}
        # approx_kl: mean over the seed's last epoch (the last one it trained in)
        by_epoch = trained.reshape(E, n_minibatches, S)
        last_epoch = E - 1 - np.argmax(by_epoch.any(1)[::-1], axis=0)
        in_last = np.zeros_like(by_epoch)
        in_last[last_epoch, :, np.arange(S)] = by_epoch[last_epoch, :, np.arange(S)]
        in_last = in_last.reshape(E * n_minibatches, S)
        with np.errstate(invalid="ignore", divide="ignore"):
            stats["approx_kl"] = (np.where(in_last, numbers["approx_kl"], 0.0).sum(0)
                                  / in_last.sum(0))
            grad_norm = record.grad_norm.numpy().astype(np.float64)
            stats["grad_norm"] = np.where(stepped, grad_norm, 0.0).sum(0) / stepped.sum(0)
        last = trained.shape[0] - 1 - np.argmax(trained[::-1], axis=0)
        stats["loss"] = numbers["loss"][last, np.arange(S)]
        stats["n_minibatch_steps"] = stepped.sum(0).astype(np.float64)
        return stats

    # --- policies and state ---------------------------------------------------------------

    def policy(self, seed_index: int) -> Callable[[np.ndarray], np.ndarray]:
        """Seed ``seed_index``'s deterministic policy as a numpy function: observation(s)
        (obs_dim,) or (N, obs_dim) -> the mean action clipped to the box (A,) / (N, A), or
        the most probable discrete action. A snapshot: later updates do not change it."""
        actor = self.actor.seed_copy(int(seed_index))
        discrete, low, high = self.discrete, self.action_low, self.action_high
        observation_dim = self.observation_dim

        def act(observation: np.ndarray) -> np.ndarray:
            obs = np.asarray(observation, dtype=np.float32)
            single = obs.ndim == 1
            x = torch.from_numpy(np.ascontiguousarray(obs.reshape(1, -1, observation_dim)))
            with torch.no_grad():
                out = actor(x)[0]
            if discrete:
                action = torch.argmax(torch.softmax(out, dim=-1), dim=-1).numpy()
            else:
                action = np.clip(out.numpy(), low, high)
            return action[0] if single else action

        return act

    def state_dict(self) -> dict[str, np.ndarray]:
        """Everything that continues training, as plain numpy arrays with the seed axis first:
        ``params.<name>`` (S, ...), ``adam.exp_avg`` / ``adam.exp_avg_sq`` (S, P),
        ``adam.steps`` (S,), ``rollout.<array>`` (S, n_steps, n_envs, ...), ``rollout.pos``,
        ``noise.block`` (the sampling noise drawn ahead), ``noise.pos``, ``num_timesteps``,
        ``n_updates`` (S,). The random streams belong to the caller (save its counter)."""
        S = self.n_seeds
        state = self.params.numpy_state("params.")
        state.update(self.optimizer.numpy_state("adam."))
        for name in Rollout.ARRAYS:
            state[f"rollout.{name}"] = getattr(self.rollout, name).copy()
        state["rollout.pos"] = np.full(S, self.rollout.pos, dtype=np.int64)
        state.update(self.noise.numpy_state("noise."))
        state["num_timesteps"] = np.full(S, self.num_timesteps, dtype=np.int64)
        state["n_updates"] = self.n_updates.copy()
        return state

    def load_state_dict(self, state: Mapping[str, np.ndarray]) -> None:
        """Inverse of :meth:`state_dict` (same seeds, architecture and n_envs)."""
        expected = set(self.state_dict())
        if set(state) != expected:
            raise ValueError(f"state keys differ: missing {sorted(expected - set(state))}, "
                             f"unexpected {sorted(set(state) - expected)}")
        self.params.load_numpy_state(state, "params.")
        self.optimizer.load_numpy_state(state, "adam.")
        for name in Rollout.ARRAYS:
            target = getattr(self.rollout, name)
            value = np.asarray(state[f"rollout.{name}"])
            if value.shape != target.shape:
                raise ValueError(f"rollout.{name}: shape {value.shape}, expected {target.shape}")
            target[...] = value
        self.rollout.pos = _lockstep(state["rollout.pos"], "rollout.pos")
        self.noise.load_numpy_state(state, "noise.")
        self.num_timesteps = _lockstep(state["num_timesteps"], "num_timesteps")
        n_updates = np.asarray(state["n_updates"], dtype=np.int64)
        if n_updates.shape != self.n_updates.shape:
            raise ValueError(f"n_updates: shape {n_updates.shape}, expected {self.n_updates.shape}")
        self.n_updates = n_updates.copy()

    # --- stable-baselines3 interchange ----------------------------------------------------

    def load_sb3(self, models: Sequence[Any]) -> None:
        """Copy the policy parameters of SB3 ``PPO`` models into the seeds (seed s <-
        ``models[s]``; same architecture). Adam's state is not copied."""
        if len(models) != self.n_seeds:
            raise ValueError(f"{len(models)} models for {self.n_seeds} seeds")
        for seed, model in enumerate(models):
            sb3 = model.policy.state_dict()
            for name, module, _ in self._sb3_layer_names():
                self.params.set_linear(name, seed, sb3[f"{module}.weight"], sb3[f"{module}.bias"])
            if self.log_std is not None:
                with torch.no_grad():
                    self.log_std[seed].copy_(sb3["log_std"])

    def sb3_policy_state(self, seed_index: int) -> dict[str, torch.Tensor]:
        """Seed ``seed_index``'s parameters as SB3's ``model.policy.state_dict()``."""
        state: dict[str, torch.Tensor] = {}
        for name, module, _ in self._sb3_layer_names():
            state[f"{module}.weight"] = self.params[f"{name}.weight"][seed_index].detach().t()
            state[f"{module}.bias"] = self.params[f"{name}.bias"][seed_index].detach()
        if self.log_std is not None:
            state["log_std"] = self.log_std[seed_index].detach()
        return {key: value.clone() for key, value in state.items()}

    def to_sb3(self, seed_index: int, model: Any) -> None:
        """Write seed ``seed_index``'s parameters into an SB3 ``PPO`` model (same
        architecture), e.g. to save it as SB3's zip."""
        model.policy.load_state_dict(self.sb3_policy_state(seed_index), strict=True)


def _lockstep(values: np.ndarray, name: str) -> int:
    """The one value every seed shares (counters of lockstep seeds)."""
    unique = np.unique(np.asarray(values))
    if unique.size != 1:
        raise ValueError(f"{name}: seeds step in lockstep, got different values {unique}")
    return int(unique[0])
