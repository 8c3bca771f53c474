"""SAC for S independent seeds at once: stable-baselines3's algorithm with a seed axis.

Soft Actor-Critic (Haarnoja et al. 2018, "Soft Actor-Critic: Off-Policy Maximum Entropy Deep
Reinforcement Learning with a Stochastic Actor", and "Soft Actor-Critic Algorithms and
Applications" for the automatic entropy tuning), computed as SB3's ``SAC`` computes it
(``stable_baselines3/sac/sac.py``, ``sac/policies.py``, ``common/policies.py``,
``common/distributions.py``, ``common/buffers.py``), for S seeds that step in lockstep:

- actor: an MLP latent (``net_arch``, activation after every layer) with two linear heads
  (one layer here), the Gaussian's mean and its log standard deviation (clamped to
  [-20, 2]); actions
  ``tanh(mean + std * noise)`` in [-1, 1] with the tanh log-probability correction
  ``log pi(a|s) = log N(u) - sum log(1 - tanh(u)^2 + 1e-6)``; the env gets them rescaled to
  the action box (:meth:`BatchedSAC.env_actions`);
- twin Q critics on (observation, action) and their Polyak-averaged targets (``tau``); the
  two critics of every seed run as one batched MLP (2S rows);
- entropy coefficient: fixed, or ``auto`` (log alpha per seed, target entropy
  -action_dim by default) learned with its own Adam;
- replay buffer per seed (S, buffer_size, n_envs, ...) as numpy arrays, sampled with each
  seed's own indices; ``learning_starts`` steps of uniform random actions first;
  ``train_freq`` / ``gradient_steps`` as SB3 (:attr:`BatchedSAC.update_due`).

Only SB3's defaults for what is not listed (``use_sde=False``, no action noise, one-step
returns, ``n_critics=2``, separate feature extractors, constant learning rate).

Cost. The forward and backward passes and the gradients of the three losses are written by
hand (:meth:`BatchedSAC.gradient_step`, :class:`~hebbrun.rl.batched_nets.BackpropMLP`), about
150 torch calls per gradient step for all seeds. What remains is arithmetic: a gradient step
is, per seed, the actor at the observations and the next observations, the target critics,
the critics forward and backward, the critics again at the actor's actions with their input
gradient, the actor backward: about ``4.9e6`` multiply-adds with ``net_arch`` [64, 64] and
batch 64 (11 observations), about ``2.8e8`` with SB3's defaults ([256, 256], batch 256).
SB3's default schedule (``train_freq`` 1, ``gradient_steps`` 1) makes that one step per env
step, so one core (some 50-100 GFLOP/s on these small batched products) trains at most about
5,000-10,000 seed-ticks/s at [64, 64] / batch 64 and about 100-200 at SB3's default sizes,
whatever S. ``train_freq`` / ``gradient_steps`` (SB3's names and semantics) trade gradient
steps for throughput: ``train_freq=4`` is 4 times fewer steps (``benchmarks/bench_rl.py``
reports both).

A step of the online loop::

    actions = agent.act(obs)                                  # (S, n_envs, A) in [-1, 1]
    next_obs, rewards, terminated, truncated, terminal_obs = env.step(agent.env_actions(actions))
    done = terminated | truncated
    agent.store(obs, actions, rewards, np.where(done[..., None], terminal_obs, next_obs),
                terminated)                                   # a truncation is not a "done"
    if agent.update_due:
        stats = agent.update()                                # per-seed (S,) arrays
    obs = next_obs

Randomness. Every draw comes from ``rng`` (:class:`hebbrun.core.rng.BatchRNG`, one counter-based
stream per seed, drawn for every seed in lockstep) through blocks of
:data:`BatchedSAC.BLOCK_ROWS` uses (:class:`~hebbrun.rl.batched_nets.StreamBlock`), so a
seed's numbers never depend on its batch-mates:

- :meth:`BatchedSAC.act` before ``learning_starts`` steps: one row of a uniform block
  ``rng.random((BLOCK_ROWS, n_envs, A))`` (the action ``2u - 1``); after: one row of a
  normal block ``rng.normal((BLOCK_ROWS, n_envs, A))``; deterministic acts draw nothing;
- every gradient step: one row of ``rng.random((BLOCK_ROWS, batch_size))`` (float64: the
  replay indices ``floor(u * filled * n_envs)``, position-major, env-minor) and one row of
  ``rng.normal((BLOCK_ROWS, 2, batch_size, A))`` (the actor's noise at the observations, then
  at the next observations).

The initial parameters of seed s come from ``torch.Generator().manual_seed(init_seeds[s])``,
drawn in SB3's construction order, so they equal those of SB3's ``SAC(..., seed=init_seeds[s])``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np
import torch

from hebbrun.core.rng import BatchRNG
from hebbrun.rl.batched_nets import (
    ADAM_ALIGN,
    Activation,
    BackpropMLP,
    BatchedAdam,
    BatchedMLP,
    ParameterBank,
    StreamBlock,
    mlp_shapes,
    pytorch_default_linear,
    subset_workspace,
)

_LOG_SQRT_2PI = math.log(math.sqrt(2 * math.pi))
#: SB3's caps of the actor's log standard deviation
LOG_STD_MIN, LOG_STD_MAX = -20.0, 2.0
#: SB3's epsilon in the tanh log-probability correction
TANH_EPSILON = 1e-6


@dataclass
class SACHyperparameters:
    """SAC's hyperparameters, under SB3's names and with SB3's defaults.

    Attributes:
        learning_rate: Adam's learning rate (actor, critics and entropy coefficient).
        buffer_size: replay capacity per env (per seed).
        learning_starts: env steps of uniform random actions before learning.
        batch_size: replay minibatch size.
        tau: Polyak coefficient of the target critics.
        gamma: discount factor.
        train_freq: env steps (per env) between trainings.
        gradient_steps: gradient steps per training; -1: as many as env steps collected.
        ent_coef: a float, ``auto`` (learned from 1) or ``auto_<initial value>``.
        target_update_interval: gradient steps between target updates.
        target_entropy: ``auto`` (-action_dim) or a float.
        net_arch: hidden layers of the actor and of each critic.
        activation: hidden activation, ``relu`` (SB3's SAC default) or ``tanh``.
        adam_eps: Adam's epsilon of the actor and the critics (SB3: torch's 1e-8).
        use_sde: must be False (generalised state-dependent exploration is not supported).
    """

    learning_rate: float = 3e-4
    buffer_size: int = 1_000_000
    learning_starts: int = 100
    batch_size: int = 256
    tau: float = 0.005
    gamma: float = 0.99
    train_freq: int = 1
    gradient_steps: int = 1
    ent_coef: str | float = "auto"
    target_update_interval: int = 1
    target_entropy: str | float = "auto"
    net_arch: list[int] = field(default_factory=lambda: [256, 256])
    activation: Activation = "relu"
    adam_eps: float = 1e-8
    use_sde: bool = False

    def __post_init__(self) -> None:
        if self.use_sde:
            raise ValueError("use_sde=True is not supported (only SB3's default exploration)")
        if self.buffer_size < 1 or self.batch_size < 1 or self.train_freq < 1:
            raise ValueError("buffer_size, batch_size and train_freq must be >= 1")
        if self.gradient_steps < -1:
            raise ValueError("gradient_steps must be >= -1")
        if self.activation not in ("tanh", "relu"):
            raise ValueError(f"activation: tanh or relu, got {self.activation!r}")
        if isinstance(self.ent_coef, str):
            if self.ent_coef != "auto" and not self.ent_coef.startswith("auto_"):
                raise ValueError(f"ent_coef: a float, auto or auto_<value>, got "
                                 f"{self.ent_coef!r}")
            if self.ent_coef.startswith("auto_") and float(self.ent_coef[5:]) <= 0:
                raise ValueError("the initial value of ent_coef must be positive")


def squashed_gaussian(mean: torch.Tensor, log_std: torch.Tensor,
                      noise: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """A tanh-squashed Gaussian sample and its log-probability (SB3's
    ``SquashedDiagGaussianDistribution.log_prob_from_params``), reparameterised.

    Args:
        mean, log_std, noise: (S, N, A); ``noise`` standard normal.

    Returns:
        actions ``tanh(mean + exp(log_std) * noise)`` (S, N, A) and log-probabilities (S, N):
        the Gaussian's log-density at the pre-tanh sample minus ``sum log(1 - a^2 + 1e-6)``.
    """
    std = torch.exp(log_std)
    gaussian = mean + noise * std  # SB3's rsample: loc + eps * scale
    actions = torch.tanh(gaussian)
    log_prob = (-((gaussian - mean) ** 2) / (2 * std ** 2) - log_std - _LOG_SQRT_2PI).sum(-1)
    log_prob = log_prob - torch.log(1 - actions ** 2 + TANH_EPSILON).sum(-1)
    return actions, log_prob


@dataclass
class ReplayBuffer:
    """S seeds' replay buffers: numpy arrays (S, buffer_size, n_envs, ...), one shared write
    position (the seeds store in lockstep)."""

    observations: np.ndarray
    next_observations: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    dones: np.ndarray
    pos: int = 0
    full: bool = False

    ARRAYS = ("observations", "next_observations", "actions", "rewards", "dones")

    @classmethod
    def empty(cls, n_seeds: int, buffer_size: int, n_envs: int, observation_dim: int,
              action_dim: int) -> ReplayBuffer:
        """Zeroed storage (np.zeros: pages are committed only when written)."""
        shape = (n_seeds, buffer_size, n_envs)
        return cls(np.zeros((*shape, observation_dim), np.float32),
                   np.zeros((*shape, observation_dim), np.float32),
                   np.zeros((*shape, action_dim), np.float32),
                   np.zeros(shape, np.float32), np.zeros(shape, np.float32))

    @property
    def size(self) -> int:
        """Filled positions (per env)."""
        return self.rewards.shape[1] if self.full else self.pos


class BatchedSAC:
    """S independent SAC agents (SB3's ``SAC`` with ``MlpPolicy``) stepping in lockstep.

    Args:
        observation_dim: length of an observation vector.
        action_space: a 1-D ``gym.spaces.Box`` with finite bounds.
        hyperparameters: :class:`SACHyperparameters`.
        rng: the seeds' random streams (S = ``rng.batch_size``); see the module docstring for
            the draws. The caller owns it (and its counter, for checkpoints).
        init_seeds: one integer per seed for its initial parameters.
        n_envs: envs per seed.

    All arrays in and out have the seed axis first: observations (S, n_envs, obs_dim),
    actions (S, n_envs, A) in [-1, 1] (the policy's squashed actions, what the replay buffer
    keeps), rewards / flags (S, n_envs).
    """

    #: uses per block of stream draws (see the module docstring)
    BLOCK_ROWS = 64

    def __init__(self, observation_dim: int, action_space: gym.spaces.Box,
                 hyperparameters: SACHyperparameters, rng: BatchRNG,
                 init_seeds: Sequence[int], n_envs: int = 1) -> None:
        hp = hyperparameters
        self.hp = hp
        self.rng = rng
        self.n_seeds = S = rng.batch_size
        if len(init_seeds) != S:
            raise ValueError(f"{len(init_seeds)} init_seeds for {S} seeds")
        if not (isinstance(action_space, gym.spaces.Box) and len(action_space.shape) == 1
                and np.all(np.isfinite(action_space.low))
                and np.all(np.isfinite(action_space.high))):
            raise ValueError(f"action space must be a bounded 1-D Box, got {action_space}")
        self.n_envs = int(n_envs)
        self.observation_dim = int(observation_dim)
        self.action_dim = A = int(action_space.shape[0])
        self.action_low = action_space.low.astype(np.float32)
        self.action_high = action_space.high.astype(np.float32)

        # Entropy coefficient: log alpha per seed (torch's default Adam eps, as SB3) or fixed
        self.target_entropy = (float(-A) if hp.target_entropy == "auto"
                               else float(hp.target_entropy))
        self.learn_ent_coef = isinstance(hp.ent_coef, str)
        self._build(S)
        latent = hp.net_arch[-1] if hp.net_arch else self.observation_dim
        q_sizes = [self.observation_dim + A, *hp.net_arch, 1]
        self._layer_dims = {f"latent.{i}": (n_in, n_out) for i, (n_in, n_out) in
                            enumerate(zip([self.observation_dim, *hp.net_arch], hp.net_arch))}
        self._layer_dims["head.0"] = (latent, A)  # per head
        self._layer_dims.update({f"q.{i}": (n_in, n_out) for i, (n_in, n_out) in
                                 enumerate(zip(q_sizes[:-1], q_sizes[1:]))})
        self._initialise([int(seed) for seed in init_seeds])
        self.target_params.copy_from(self.critic_params)
        if self.learn_ent_coef:
            initial = float(hp.ent_coef[5:]) if hp.ent_coef.startswith("auto_") else 1.0
            self.ent_params["log_ent_coef"].fill_(math.log(initial))
        #: where the gradient steps of a subset of the seeds run (:meth:`update`)
        self._workspace: BatchedSAC | None = None

        self.replay = ReplayBuffer.empty(S, hp.buffer_size, self.n_envs, self.observation_dim,
                                         A)
        rows = self.BLOCK_ROWS
        self.warmup_noise = StreamBlock(rng, "random", (self.n_envs, A), rows)
        self.action_noise = StreamBlock(rng, "normal", (self.n_envs, A), rows)
        self.batch_uniforms = StreamBlock(rng, "random", (hp.batch_size,), rows, np.float64)
        self.batch_noise = StreamBlock(rng, "normal", (2, hp.batch_size, A), rows)
        self.num_timesteps = 0  # env steps per seed (n_envs per store)
        self.n_stores = 0  # store() calls (SB3's vec-env steps, for train_freq)
        #: rewards (S, B) -> the rewards a minibatch trains on (reward normalisation,
        #: :mod:`hebbrun.rl.normalize`); None: the stored rewards
        self.reward_scale: Callable[[np.ndarray], np.ndarray] | None = None
        self.n_updates = 0  # gradient steps so far (SB3's _n_updates)

    def _build(self, S: int) -> None:
        """Parameters, passes, gradient buffers and optimizers of S seeds (zeros; the
        layout every instance with these hyperparameters shares)."""
        hp, A = self.hp, self.action_dim
        # Actor: latent MLP (activation after every layer) and one linear layer for both
        # heads, the mean (columns :A) and the log std (A:). Critics: both Q nets of every
        # seed as rows of one bank, row 2s + q = critic q of seed s, so that the twin critics
        # run as one batched MLP over 2S rows; their targets in a bank of the same layout.
        latent = hp.net_arch[-1] if hp.net_arch else self.observation_dim
        actor_shapes = {**mlp_shapes("latent", [self.observation_dim, *hp.net_arch]),
                        **mlp_shapes("head", [latent, 2 * A])}
        q_sizes = [self.observation_dim + A, *hp.net_arch, 1]
        # rows of a multiple of ADAM_ALIGN floats: one Adam kernel call for all seeds
        self.actor_params = ParameterBank(S, actor_shapes, align=ADAM_ALIGN)
        self.critic_params = ParameterBank(2 * S, mlp_shapes("q", q_sizes), align=ADAM_ALIGN)
        self.target_params = ParameterBank(2 * S, mlp_shapes("q", q_sizes), align=ADAM_ALIGN)
        # the passes (hand-written backward): the actor as one MLP, latent then both heads
        n_latent = len(hp.net_arch)
        self.actor_net = BackpropMLP(
            [self.actor_params[f"latent.{i}.weight"] for i in range(n_latent)]
            + [self.actor_params["head.0.weight"]],
            [self.actor_params[f"latent.{i}.bias"] for i in range(n_latent)]
            + [self.actor_params["head.0.bias"]], hp.activation)
        self.critic_net, self.target_net = (
            BackpropMLP([bank[f"q.{i}.weight"] for i in range(n_latent + 1)],
                        [bank[f"q.{i}.bias"] for i in range(n_latent + 1)], hp.activation)
            for bank in (self.critic_params, self.target_params))
        # reference forwards on the same parameters (tests, _q_values)
        self.latent = BatchedMLP.from_bank(self.actor_params, "latent", hp.activation,
                                           activate_output=True)
        self.critic = BatchedMLP.from_bank(self.critic_params, "q", hp.activation)
        self.critic_target = BatchedMLP.from_bank(self.target_params, "q", hp.activation)
        # gradients laid out like the banks: the networks' pieces, zeros for the padding
        self._actor_grad = torch.zeros_like(self.actor_params.flat)
        self._critic_grad = torch.zeros_like(self.critic_params.flat)
        self._actor_pieces = self.actor_net.grad_pieces() + _padding(self.actor_params)
        self._critic_pieces = self.critic_net.grad_pieces() + _padding(self.critic_params)
        self._step_buffers: dict[int, _StepViews] = {}
        self._ones_cache: dict[torch.Size, torch.Tensor] = {}
        self.actor_optimizer = BatchedAdam(self.actor_params.flat, eps=hp.adam_eps)
        self.critic_optimizer = BatchedAdam(self.critic_params.flat, eps=hp.adam_eps)
        if self.learn_ent_coef:
            self.ent_params = ParameterBank(S, {"log_ent_coef": (1,)}, align=ADAM_ALIGN)
            self.ent_optimizer = BatchedAdam(self.ent_params.flat)
            self._ent_grad = torch.zeros_like(self.ent_params.flat)
        else:
            self.ent_coef_value = float(hp.ent_coef)
            self._fixed_ent_coef = torch.full((S, 1), self.ent_coef_value)

    def _subset_workspace(self, n: int) -> BatchedSAC:
        """A BatchedSAC of n seeds with this one's layout and hyperparameters, without
        streams, replay or initial parameters: where the gradient steps of n of the seeds run
        (:meth:`update`). The last one is kept for the next update of n seeds."""
        self._workspace = subset_workspace(self, self._workspace, n, (
            "hp", "observation_dim", "action_dim", "target_entropy", "learn_ent_coef"))
        return self._workspace

    @torch.no_grad()
    def _copy_seeds(self, workspace: BatchedSAC, seeds: np.ndarray, back: bool) -> None:
        """What a gradient step changes of seeds ``seeds`` (actor, critics at rows 2s and
        2s + 1, target critics, entropy coefficient, their Adam states) into ``workspace``
        (its seed i is ``seeds[i]``), or with ``back`` from it into their rows."""
        pairs = np.stack([2 * seeds, 2 * seeds + 1], axis=1).reshape(-1)
        groups = [(self.actor_params, workspace.actor_params, self.actor_optimizer,
                   workspace.actor_optimizer, seeds),
                  (self.critic_params, workspace.critic_params, self.critic_optimizer,
                   workspace.critic_optimizer, pairs),
                  (self.target_params, workspace.target_params, None, None, pairs)]
        if self.learn_ent_coef:
            groups.append((self.ent_params, workspace.ent_params, self.ent_optimizer,
                           workspace.ent_optimizer, seeds))
        for mine, theirs, my_adam, their_adam, rows in groups:
            index = torch.from_numpy(rows)
            if back:
                mine.flat[index] = theirs.flat
                if my_adam is not None and their_adam is not None:
                    my_adam.copy_rows(their_adam, rows=rows)
            else:
                theirs.flat.copy_(mine.flat[index])
                if my_adam is not None and their_adam is not None:
                    their_adam.copy_rows(my_adam, source_rows=rows)

    def _sb3_layout(self) -> list[_Sb3Layer]:
        """Where SB3's linear layers live here, in SB3's construction order: the actor's
        latent layers, mu, log_std, critic qf0's and qf1's layers (then the targets')."""
        A = self.action_dim
        n_hidden = len(self.hp.net_arch)
        layout = [_Sb3Layer(f"actor.latent_pi.{2 * i}", "actor", f"latent.{i}")
                  for i in range(n_hidden)]
        layout += [_Sb3Layer("actor.mu", "actor", "head.0", columns=slice(0, A)),
                   _Sb3Layer("actor.log_std", "actor", "head.0", columns=slice(A, 2 * A))]
        for bank in ("critic", "critic_target"):
            layout += [_Sb3Layer(f"{bank}.qf{q}.{2 * i}", bank, f"q.{i}", member=q)
                       for q in range(2) for i in range(n_hidden + 1)]
        return layout

    def _bank(self, name: str) -> ParameterBank:
        return {"actor": self.actor_params, "critic": self.critic_params,
                "critic_target": self.target_params}[name]

    @torch.no_grad()
    def _write_linear(self, layer: _Sb3Layer, seed: int, weight: torch.Tensor,
                      bias: torch.Tensor) -> None:
        """Write an ``nn.Linear``-layout weight (out, in) and bias into seed ``seed``."""
        bank = self._bank(layer.bank)
        row = layer.row(seed)
        bank[f"{layer.layer}.weight"][row][:, layer.columns].copy_(weight.detach().t())
        bank[f"{layer.layer}.bias"][row][layer.columns].copy_(bias.detach())

    def sb3_named(self, bank: str, flat: torch.Tensor, seed_index: int
                  ) -> dict[str, torch.Tensor]:
        """A tensor laid out like bank ``bank``'s ``flat`` (``actor``, ``critic`` or
        ``critic_target``; parameters, gradients, Adam moments) -> seed ``seed_index``'s part
        under SB3's parameter names (``nn.Linear`` layouts)."""
        parts = self._bank(bank).split(flat)
        named = {}
        for layer in self._sb3_layout():
            if layer.bank == bank:
                row = layer.row(seed_index)
                weight = parts[f"{layer.layer}.weight"][row][:, layer.columns]
                named[f"{layer.module}.weight"] = weight.t()
                named[f"{layer.module}.bias"] = parts[f"{layer.layer}.bias"][row][layer.columns]
        return named

    def _initialise(self, init_seeds: list[int]) -> None:
        """Each seed's parameters from its own generator, with PyTorch's default
        ``nn.Linear`` init in SB3's construction order (SAC has no orthogonal init)."""
        for seed, init_seed in enumerate(init_seeds):
            generator = torch.Generator().manual_seed(init_seed)
            for layer in self._sb3_layout():
                if layer.bank != "critic_target":  # SB3 copies the targets from the critics
                    weight, bias = pytorch_default_linear(*self._layer_dims[layer.layer],
                                                          generator)
                    self._write_linear(layer, seed, weight, bias)

    # --- networks -------------------------------------------------------------------------

    def _actor(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """The Gaussian's mean and clamped log standard deviation, (S, N, A) each (the
        inference pass: buffers reused per N)."""
        heads = self.actor_net.forward(obs, train=False)
        A = self.action_dim
        return heads[..., :A], torch.clamp(heads[..., A:], LOG_STD_MIN, LOG_STD_MAX)

    def _q_values(self, critic: BatchedMLP, obs: torch.Tensor,
                  actions: torch.Tensor) -> torch.Tensor:
        """Both critics' Q(obs, actions), (S, 2, N): each seed's input goes to its two rows
        (reference forward of ``self.critic`` / ``self.critic_target``)."""
        x = torch.cat([obs, actions], dim=-1)
        S, N, n_in = x.shape
        x = x.unsqueeze(1).expand(S, 2, N, n_in).reshape(2 * S, N, n_in)
        return critic(x).view(S, 2, N)

    def ent_coef(self) -> torch.Tensor:
        """(S, 1) entropy coefficients alpha (detached)."""
        if self.learn_ent_coef:
            return torch.exp(self.ent_params["log_ent_coef"])
        return self._fixed_ent_coef

    def _views(self, n: int) -> _StepViews:
        """The buffers of a gradient step over n samples, with their views (made once)."""
        views = self._step_buffers.get(n)
        if views is None:
            views = self._step_buffers[n] = _StepViews(self, n)
        return views

    def _squashed_sample(self, mean: torch.Tensor, raw_log_std: torch.Tensor,
                         noise: torch.Tensor) -> tuple[torch.Tensor, ...]:
        """SB3's reparameterised squashed Gaussian (``actions_from_params`` with
        ``log_prob``) from the actor's heads (S, N, A) each and standard-normal noise
        (S, N, A): actions ``a = tanh(mean + std * noise)``, log-probabilities ``sum -noise^2 /
        2 - log std - log sqrt(2 pi) - log(1 - a^2 + 1e-6)`` (S, N), and what the actor's
        gradient needs: log std (clamped), std, ``1 - a^2``."""
        log_std = torch.clamp(raw_log_std, LOG_STD_MIN, LOG_STD_MAX)
        std = torch.exp(log_std)
        actions = torch.tanh(torch.addcmul(mean, noise, std))
        one_minus_a2 = torch.addcmul(self._ones(actions), actions, actions, value=-1.0)
        log_prob = (torch.addcmul(log_std, noise, noise, value=0.5).add_(_LOG_SQRT_2PI)
                    .add_(torch.log(one_minus_a2 + TANH_EPSILON))).sum(-1).neg_()
        return actions, log_prob, log_std, std, one_minus_a2

    def _ones(self, like: torch.Tensor) -> torch.Tensor:
        ones = self._ones_cache.get(like.shape)
        if ones is None:
            ones = self._ones_cache[like.shape] = torch.ones(like.shape)
        return ones

    # --- acting ---------------------------------------------------------------------------

    def _observations(self, observations: np.ndarray) -> torch.Tensor:
        obs = np.ascontiguousarray(observations, dtype=np.float32)
        if obs.shape != (self.n_seeds, self.n_envs, self.observation_dim):
            raise ValueError(f"observations: shape {obs.shape}, expected "
                             f"{(self.n_seeds, self.n_envs, self.observation_dim)}")
        return torch.from_numpy(obs)

    def act(self, observations: np.ndarray, deterministic: bool = False) -> np.ndarray:
        """Every seed's action in [-1, 1] (what :meth:`store` takes; :meth:`env_actions`
        makes it the env's): before ``learning_starts`` env steps a uniform random action
        (unless deterministic), then a sample of the squashed Gaussian, or ``tanh(mean)`` when
        deterministic.

        Args:
            observations: (S, n_envs, obs_dim).
            deterministic: the policy's mode; uses no noise.

        Returns:
            (S, n_envs, A) float32 actions.
        """
        obs = self._observations(observations)
        if not deterministic and self.num_timesteps < self.hp.learning_starts:
            return 2.0 * self.warmup_noise.next() - 1.0
        mean, log_std = self._actor(obs)
        if deterministic:
            return torch.tanh(mean).numpy()
        noise = torch.from_numpy(self.action_noise.next())
        return torch.tanh(torch.addcmul(mean, noise, torch.exp(log_std))).numpy()

    def env_actions(self, actions: np.ndarray) -> np.ndarray:
        """Actions in [-1, 1] rescaled to the action box (SB3's ``unscale_action``)."""
        low, high = self.action_low, self.action_high
        return low + (0.5 * (np.asarray(actions, dtype=np.float32) + 1.0) * (high - low))

    def policy(self, seed_index: int) -> Callable[[np.ndarray], np.ndarray]:
        """Seed ``seed_index``'s deterministic policy as a numpy function: observation(s)
        (obs_dim,) or (N, obs_dim) -> ``tanh(mean)`` rescaled to the box, (A,) / (N, A). A
        snapshot: later updates do not change it."""
        seed = int(seed_index)
        # the actor's layers of this seed (copies), run as act runs them
        net = self.actor_net
        weights = [w[seed:seed + 1].clone() for w in net._weights]
        biases = [b[seed:seed + 1, 0].clone() for b in net._biases]
        snapshot = BackpropMLP(weights, biases, self.hp.activation)
        observation_dim, A = self.observation_dim, self.action_dim

        def act(observation: np.ndarray) -> np.ndarray:
            obs = np.asarray(observation, dtype=np.float32)
            single = obs.ndim == 1
            x = torch.from_numpy(np.ascontiguousarray(obs.reshape(1, -1, observation_dim)))
            with torch.no_grad():
                mean = snapshot.forward(x, train=False)[0, :, :A]
            action = self.env_actions(torch.tanh(mean).numpy())
            return action[0] if single else action

        return act

    # --- replay and update ----------------------------------------------------------------

    def store(self, observations: np.ndarray, actions: np.ndarray, rewards: np.ndarray,
              next_observations: np.ndarray, terminated: np.ndarray) -> None:
        """Add one transition of every seed and env to the replay buffers (SB3's
        ``_store_transition`` + ``ReplayBuffer.add``).

        Args:
            observations: (S, n_envs, obs_dim) the observations acted on.
            actions: (S, n_envs, A) what :meth:`act` returned (in [-1, 1]).
            rewards: (S, n_envs).
            next_observations: (S, n_envs, obs_dim) the observations after the step: where an
                episode ended, its terminal observation (not the reset one).
            terminated: (S, n_envs) whether the episode terminated; a truncation (time limit)
                is not a termination, so its target still bootstraps (SB3's
                ``handle_timeout_termination``).
        """
        replay = self.replay
        t = replay.pos
        replay.observations[:, t] = observations
        replay.next_observations[:, t] = next_observations
        replay.actions[:, t] = actions
        replay.rewards[:, t] = rewards
        replay.dones[:, t] = terminated
        replay.pos += 1
        if replay.pos == self.hp.buffer_size:
            replay.full = True
            replay.pos = 0
        self.num_timesteps += self.n_envs
        self.n_stores += 1

    @property
    def update_due(self) -> bool:
        """Time for :meth:`update`: ``train_freq`` steps since the last training and more
        than ``learning_starts`` env steps (SB3's ``learn`` loop)."""
        return (self.n_stores % self.hp.train_freq == 0
                and self.num_timesteps > self.hp.learning_starts)

    def _sample(self) -> list[torch.Tensor]:
        """A replay minibatch of every seed, its own indices: observations, actions,
        next observations, dones, rewards, (S, batch_size, ...) each."""
        replay = self.replay
        n_slots = replay.size * self.n_envs
        slots = np.minimum((self.batch_uniforms.next() * n_slots).astype(np.int64), n_slots - 1)
        positions, envs = np.divmod(slots, self.n_envs)
        seeds = np.arange(self.n_seeds)[:, None]
        batch = [getattr(replay, name)[seeds, positions, envs]
                 for name in ("observations", "actions", "next_observations", "dones",
                              "rewards")]
        if self.reward_scale is not None:  # SB3's ReplayBuffer.sample(env=VecNormalize)
            batch[4] = self.reward_scale(batch[4]).astype(np.float32)
        return [torch.from_numpy(array) for array in batch]

    def update(self, gradient_steps: int | None = None,
               learning: np.ndarray | None = None) -> dict[str, np.ndarray]:
        """SB3's ``SAC.train``: ``gradient_steps`` (default: the hyperparameter's) gradient
        steps of every seed on its own replay minibatches.

        Each step, as SB3 and in its order: the entropy coefficient's loss and Adam step
        (with alpha taken before it), the soft TD target from the target critics at the next
        observations, the critics' loss ``0.5 * sum_i MSE(Q_i, target)`` and Adam step, the
        actor's loss ``mean(alpha log pi - min_i Q_i)`` with the updated critics and Adam
        step, the targets' Polyak update every ``target_update_interval`` steps.

        Args:
            gradient_steps: steps of this update; None: the hyperparameter's.
            learning: (S,) bool, the seeds that learn (None: all). The others keep their
                parameters, targets, entropy coefficient and Adam states, and cost nothing:
                the steps run on a workspace of the learning seeds alone (the same bits as in
                a batch of every seed, since no computation mixes seeds). Streams and
                counters advance for every seed (lockstep).

        Returns:
            Per-seed (S,) float64 means over the steps: ``critic_loss``, ``actor_loss``,
            ``ent_coef`` and (with a learned coefficient) ``ent_coef_loss``; NaN for the
            seeds outside ``learning``.
        """
        hp = self.hp
        if gradient_steps is None:
            gradient_steps = (hp.gradient_steps if hp.gradient_steps >= 0
                              else hp.train_freq * self.n_envs)
        if self.replay.size == 0:
            raise RuntimeError("the replay buffers are empty")
        S = self.n_seeds
        learning = (np.ones(S, dtype=bool) if learning is None
                    else np.asarray(learning, dtype=bool).reshape(S))
        seeds = np.flatnonzero(learning)
        everyone = seeds.size == S
        worker = self
        if not everyone and seeds.size:
            worker = self._subset_workspace(seeds.size)
            self._copy_seeds(worker, seeds, back=False)
        sums = {name: np.zeros(S) for name in ("critic_loss", "actor_loss", "ent_coef",
                                                "ent_coef_loss")}
        for step in range(gradient_steps):
            batch = self._sample()
            noise = torch.from_numpy(self.batch_noise.next())
            if not seeds.size:
                continue  # the draws above keep every stream in lockstep
            if not everyone:
                rows = torch.from_numpy(seeds)
                batch, noise = [part[rows] for part in batch], noise[rows]
            obs, actions, next_obs, dones, rewards = batch
            losses = worker.gradient_step(obs, actions, next_obs, dones, rewards, noise[:, 0],
                                          noise[:, 1], update_target=step
                                          % hp.target_update_interval == 0)
            for name, value in losses.items():
                sums[name][seeds] += value
        if not everyone and seeds.size:
            self._copy_seeds(worker, seeds, back=True)
        self.n_updates += gradient_steps
        stats = {name: np.where(learning, value / max(gradient_steps, 1), np.nan)
                 for name, value in sums.items()}
        if not self.learn_ent_coef:
            del stats["ent_coef_loss"]
        return stats

    def gradient_step(self, obs: torch.Tensor, actions: torch.Tensor, next_obs: torch.Tensor,
                      dones: torch.Tensor, rewards: torch.Tensor, noise: torch.Tensor,
                      next_noise: torch.Tensor, update_target: bool = True
                      ) -> dict[str, np.ndarray]:
        """One SAC gradient step of every seed on a given minibatch (see :meth:`update`),
        forward and backward passes by hand (:class:`~hebbrun.rl.batched_nets.BackpropMLP`).

        Gradients, per seed over its B samples (alpha the entropy coefficient before its
        step, Q_i the critics, a = tanh(u), u = mean + std * noise):

        - critics: ``d critic_loss / d Q_i = (Q_i - target) / B``;
        - actor, ``actor_loss = mean(alpha log pi - min_i Q_i)`` with the updated critics:
          the min passes its gradient to the smaller critic (the first on ties, as torch's
          ``min``), whose backward pass gives ``d Q / d a``; with
          ``g = 2 a (1 - a^2) / (1 - a^2 + 1e-6)`` (the tanh correction's derivative) and
          ``h = (alpha g + (d Q_min / d a)(-1) (1 - a^2)) / B`` (d loss / d u):
          ``d / d mean = h``, ``d / d log_std = h std noise - alpha / B`` where the clamp
          to [-20, 2] passes the gradient, 0 elsewhere;
        - log alpha: ``d ent_coef_loss / d log alpha = -mean(log pi + target_entropy)``.

        Args:
            obs, next_obs: (S, B, obs_dim); actions: (S, B, A) in [-1, 1];
                dones, rewards: (S, B).
            noise, next_noise: (S, B, A) standard normals of the actor's samples at ``obs``
                and at ``next_obs``.
            update_target: Polyak-average the target critics after the step.

        Returns:
            Per-seed (S,) float64 ``critic_loss``, ``actor_loss``, ``ent_coef`` and
            ``ent_coef_loss`` (0 with a fixed coefficient).
        """
        hp = self.hp
        lr = float(hp.learning_rate)
        S, D = self.n_seeds, self.observation_dim
        B = int(obs.shape[1])
        v = self._views(B)
        # the actor's sample at the observations (its activations kept for the actor's
        # gradient) and at the next observations
        self.actor_net.forward(obs)
        actions_pi, log_prob, log_std, std, one_minus_a2 = self._squashed_sample(
            v.mean, v.raw_log_std, noise)
        self.actor_net.forward(next_obs, train=False)
        next_actions, next_log_prob = self._squashed_sample(
            v.next_mean, v.next_raw_log_std, next_noise)[:2]

        # entropy coefficient (Haarnoja et al. 2018b): alpha before its step is used below
        ent_coef = self.ent_coef()
        if self.learn_ent_coef:
            shifted = (log_prob + self.target_entropy).mean(1, keepdim=True)
            torch.neg(shifted, out=self._ent_grad[:, :1])
            torch.mul(self.ent_params["log_ent_coef"], shifted, out=v.ent_coef_loss).neg_()
            self.ent_optimizer.step(self._ent_grad, lr)

        # soft TD target from the target critics at the next observations
        v.target_obs.copy_(next_obs.unsqueeze(1))
        v.target_actions.copy_(next_actions.unsqueeze(1))
        self.target_net.forward(v.target_in, train=False)
        next_q = torch.minimum(v.next_q0, v.next_q1).sub_(ent_coef * next_log_prob)
        target_q = torch.addcmul(rewards, 1 - dones, next_q, value=hp.gamma)

        # critics: 0.5 * sum of the two MSEs, per seed
        v.critic_obs.copy_(obs.unsqueeze(1))
        v.critic_actions.copy_(actions.unsqueeze(1))
        self.critic_net.forward(v.critic_in)
        error = torch.sub(v.q, target_q.unsqueeze(1), out=v.d_q_by_seed)
        torch.sum((error * error).mean(-1), -1, out=v.losses[0]).mul_(0.5)
        error.div_(B)  # d critic_loss / d Q_i
        self.critic_net.backward(v.d_q)
        torch.cat(self._critic_pieces, dim=1, out=self._critic_grad)
        self.critic_optimizer.step(self._critic_grad, lr)

        # actor: with the updated critics, d(loss)/d(action) from the critics' backward pass
        v.critic_actions.copy_(actions_pi.unsqueeze(1))
        self.critic_net.forward(v.critic_in)
        first = v.q0 <= v.q1
        torch.mean(torch.sub(ent_coef * log_prob, torch.minimum(v.q0, v.q1)), 1,
                   out=v.losses[1])
        torch.mul(first, -1.0 / B, out=v.d_q0)
        torch.mul(torch.logical_not(first), -1.0 / B, out=v.d_q1)
        d_input = self.critic_net.backward(v.d_q, weight_grads=False,
                                           input_grad=True).view(S, 2, B, -1)
        d_action = torch.add(d_input[:, 0, :, D:], d_input[:, 1, :, D:])
        # d loss / d u = (alpha g - (d min Q / d a)(1 - a^2)) / B, g the tanh correction's
        # derivative 2 a (1 - a^2) / (1 - a^2 + eps) (autograd's order of operations)
        g = (2.0 * actions_pi).div_(one_minus_a2 + TANH_EPSILON).mul_(one_minus_a2)
        alpha = ent_coef.unsqueeze(-1)
        d_u = torch.addcmul(d_action.mul_(one_minus_a2), g, alpha, value=1.0 / B,
                            out=v.d_mean)
        # d loss / d log_std = d_u std noise - alpha / B, where the clamp passes it
        torch.mul(torch.addcmul(-alpha / B, d_u, noise * std), log_std == v.raw_log_std,
                  out=v.d_log_std)
        self.actor_net.backward(v.d_actor)
        torch.cat(self._actor_pieces, dim=1, out=self._actor_grad)
        self.actor_optimizer.step(self._actor_grad, lr)

        if update_target:
            # Polyak averaging (SB3's polyak_update): target += tau (critic - target)
            self.target_params.flat.lerp_(self.critic_params.flat, hp.tau)
        v.losses[2].copy_(ent_coef[:, 0])
        values = v.losses.numpy().astype(np.float64)
        return dict(zip(("critic_loss", "actor_loss", "ent_coef", "ent_coef_loss"), values))

    # --- state ----------------------------------------------------------------------------

    def state_dict(self, include_replay: bool = True) -> dict[str, np.ndarray]:
        """Everything that continues training, as plain numpy arrays with the seed axis first:
        ``actor.*`` parameters (S, ...), ``critic.*`` and ``critic_target.*`` parameters
        (S, 2, ...: the seed's two critics), ``log_ent_coef`` (S, 1),
        Adam states (``*_adam.exp_avg`` ...), the stream blocks, counters (S,), and with
        ``include_replay`` the filled part of the replay buffers ``replay.<array>`` (S, size,
        n_envs, ...) with ``replay.pos`` / ``replay.full``. The random streams belong to the
        caller (save its counter)."""
        S = self.n_seeds
        state = self.actor_params.numpy_state("actor.")
        state.update(self.actor_optimizer.numpy_state("actor_adam."))
        # critic rows 2s + q -> a member axis after the seed axis: (S, 2, ...)
        for prefix, bank in (("critic.", self.critic_params),
                             ("critic_target.", self.target_params)):
            state.update({name: _by_seed(value) for name, value
                          in bank.numpy_state(prefix).items()})
        state.update({name: _by_seed(value) for name, value
                      in self.critic_optimizer.numpy_state("critic_adam.").items()})
        if self.learn_ent_coef:
            state.update(self.ent_params.numpy_state())
            state.update(self.ent_optimizer.numpy_state("ent_coef_adam."))
        for name, block in self._blocks().items():
            state.update(block.numpy_state(f"{name}."))
        for name in ("num_timesteps", "n_stores", "n_updates"):
            state[name] = np.full(S, getattr(self, name), dtype=np.int64)
        if include_replay:
            size = self.replay.size
            for name in ReplayBuffer.ARRAYS:
                state[f"replay.{name}"] = getattr(self.replay, name)[:, :size].copy()
            state["replay.pos"] = np.full(S, self.replay.pos, dtype=np.int64)
            state["replay.full"] = np.full(S, self.replay.full)
        return state

    def load_state_dict(self, state: Mapping[str, np.ndarray]) -> None:
        """Inverse of :meth:`state_dict` (same seeds, architecture, buffer size, n_envs);
        without replay arrays the replay buffers are emptied."""
        with_replay = "replay.pos" in state
        expected = set(self.state_dict(include_replay=with_replay))
        if set(state) != expected:
            raise ValueError(f"state keys differ: missing {sorted(expected - set(state))}, "
                             f"unexpected {sorted(set(state) - expected)}")
        self.actor_params.load_numpy_state(state, "actor.")
        self.actor_optimizer.load_numpy_state(state, "actor_adam.")
        rows = {name: _by_row(np.asarray(value)) for name, value in state.items()
                if name.startswith(("critic.", "critic_target.", "critic_adam."))}
        self.critic_params.load_numpy_state(rows, "critic.")
        self.target_params.load_numpy_state(rows, "critic_target.")
        self.critic_optimizer.load_numpy_state(rows, "critic_adam.")
        if self.learn_ent_coef:
            self.ent_params.load_numpy_state(state)
            self.ent_optimizer.load_numpy_state(state, "ent_coef_adam.")
        for name, block in self._blocks().items():
            block.load_numpy_state(state, f"{name}.")
        for name in ("num_timesteps", "n_stores", "n_updates"):
            setattr(self, name, _lockstep(state[name], name))
        replay = self.replay
        if with_replay:
            replay.pos = _lockstep(state["replay.pos"], "replay.pos")
            replay.full = bool(_lockstep(state["replay.full"], "replay.full"))
            size = replay.size
            for name in ReplayBuffer.ARRAYS:
                target = getattr(replay, name)
                value = np.asarray(state[f"replay.{name}"])
                if value.shape != (target.shape[0], size, *target.shape[2:]):
                    raise ValueError(f"replay.{name}: shape {value.shape} does not match the "
                                     f"buffer {target.shape} filled to {size}")
                target[:, :size] = value
        else:
            replay.pos, replay.full = 0, False

    def _blocks(self) -> dict[str, StreamBlock]:
        return {"warmup_noise": self.warmup_noise, "action_noise": self.action_noise,
                "batch_uniforms": self.batch_uniforms, "batch_noise": self.batch_noise}

    # --- stable-baselines3 interchange ----------------------------------------------------

    def load_sb3(self, models: Sequence[Any]) -> None:
        """Copy the parameters of SB3 ``SAC`` models into the seeds (seed s <- ``models[s]``;
        same architecture): actor, critics, target critics and the entropy coefficient.
        Adam's state is not copied."""
        if len(models) != self.n_seeds:
            raise ValueError(f"{len(models)} models for {self.n_seeds} seeds")
        for seed, model in enumerate(models):
            sb3 = model.policy.state_dict()
            for layer in self._sb3_layout():
                self._write_linear(layer, seed, sb3[f"{layer.module}.weight"],
                                   sb3[f"{layer.module}.bias"])
            if self.learn_ent_coef:
                with torch.no_grad():
                    self.ent_params["log_ent_coef"][seed].copy_(model.log_ent_coef.detach())

    def sb3_policy_state(self, seed_index: int) -> dict[str, torch.Tensor]:
        """Seed ``seed_index``'s parameters as SB3's ``model.policy.state_dict()``."""
        state: dict[str, torch.Tensor] = {}
        for bank in ("actor", "critic", "critic_target"):
            state.update(self.sb3_named(bank, self._bank(bank).flat, seed_index))
        return {key: value.detach().clone() for key, value in state.items()}

    def to_sb3(self, seed_index: int, model: Any) -> None:
        """Write seed ``seed_index``'s parameters (and entropy coefficient) into an SB3
        ``SAC`` model of the same architecture, e.g. to save it as SB3's zip."""
        model.policy.load_state_dict(self.sb3_policy_state(seed_index), strict=True)
        if self.learn_ent_coef:
            with torch.no_grad():
                model.log_ent_coef.copy_(self.ent_params["log_ent_coef"][seed_index].detach())


@dataclass(frozen=True)
class _Sb3Layer:
    """An SB3 ``nn.Linear`` (``module``) and where it lives here: bank, layer name, the
    critic member (rows 2s + member) and the columns (the actor's two heads)."""

    module: str
    bank: str
    layer: str
    member: int | None = None
    columns: slice = field(default_factory=lambda: slice(None))

    def row(self, seed: int) -> int:
        return seed if self.member is None else 2 * seed + self.member


class _StepViews:
    """The buffers of a SAC gradient step over n samples and the views of them it uses: the
    critics' inputs (S, 2, n, obs_dim + A) (each seed's input for its two rows, as (2S, n, in)
    for the networks), the networks' outputs by seed and head, the gradient targets."""

    def __init__(self, agent: BatchedSAC, n: int) -> None:
        S, A, D = agent.n_seeds, agent.action_dim, agent.observation_dim

        def critic_input() -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
            buffer = torch.zeros(S, 2, n, D + A)
            return buffer[..., :D], buffer[..., D:], buffer.view(2 * S, n, D + A)

        self.critic_obs, self.critic_actions, self.critic_in = critic_input()
        self.target_obs, self.target_actions, self.target_in = critic_input()
        heads = agent.actor_net.plan(n, True).output
        self.mean, self.raw_log_std = heads[..., :A], heads[..., A:]
        heads = agent.actor_net.plan(n, False).output
        self.next_mean, self.next_raw_log_std = heads[..., :A], heads[..., A:]
        self.q = agent.critic_net.plan(n, True).output.view(S, 2, n)
        self.q0, self.q1 = self.q[:, 0], self.q[:, 1]
        next_q = agent.target_net.plan(n, False).output.view(S, 2, n)
        self.next_q0, self.next_q1 = next_q[:, 0], next_q[:, 1]
        self.d_q = torch.zeros(2 * S, n, 1)
        self.d_q_by_seed = self.d_q.view(S, 2, n)
        self.d_q0, self.d_q1 = self.d_q_by_seed[:, 0], self.d_q_by_seed[:, 1]
        self.d_actor = torch.zeros(S, n, 2 * A)
        self.d_mean, self.d_log_std = self.d_actor[..., :A], self.d_actor[..., A:]
        #: critic_loss, actor_loss, ent_coef, ent_coef_loss (S,) each
        self.losses = torch.zeros(4, S)
        self.ent_coef_loss = self.losses[3:4].view(S, 1)


def _padding(bank: ParameterBank) -> list[torch.Tensor]:
    """The zero gradient of a bank's row padding, as a list of at most one (rows, k) piece."""
    if "_align" not in bank.entry_shapes:
        return []
    return [torch.zeros(bank.flat.shape[0], bank.entry_shapes["_align"][0])]


def _by_seed(rows: np.ndarray) -> np.ndarray:
    """(2S, ...) critic rows -> (S, 2, ...)."""
    return rows.reshape(rows.shape[0] // 2, 2, *rows.shape[1:])


def _by_row(by_seed: np.ndarray) -> np.ndarray:
    """(S, 2, ...) -> (2S, ...) critic rows."""
    return by_seed.reshape(by_seed.shape[0] * 2, *by_seed.shape[2:])


def _lockstep(values: np.ndarray, name: str) -> int:
    """The one value every seed shares (counters of lockstep seeds)."""
    unique = np.unique(np.asarray(values))
    if unique.size != 1:
        raise ValueError(f"{name}: seeds step in lockstep, got different values {unique}")
    return int(unique[0])
