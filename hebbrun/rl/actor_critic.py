"""PPO's actor and critic for S seeds: parameter layout, forward and hand-written backward.

SB3's ``ActorCriticPolicy`` with ``MlpPolicy`` has two MLPs that both read the observation: the
actor (``mlp_extractor.policy_net`` and ``action_net``: the Gaussian's mean or the categorical's
logits) and the critic (``mlp_extractor.value_net`` and ``value_net``: V(s)), plus a
state-independent ``log_std`` for continuous actions. One optimizer steps all of them, so they
live in one :class:`~hebbrun.rl.batched_nets.ParameterBank` row per seed.

Two layouts, chosen by the architecture:

- **fused** (``net_arch_pi == net_arch_vf``, SB3's default and the car's): each seed's row is two
  equal blocks, the actor's then the critic's, so that the bank viewed as 2S rows holds every
  layer of both networks as one (2S, in, out) tensor and the two networks run as *one* batched
  MLP (row 2s: actor of seed s, row 2s + 1: its critic), a ``baddbmm`` per layer for both.
  The critic's head is padded to the actor's head width A (its value is column 0; the other
  columns have zero weights, zero biases and zero gradients, so Adam leaves them at zero) and
  ``log_std`` has a zero padding twin in the critic's block. The input is the observation
  repeated for the two rows of each seed.
- **separate** (different hidden layers): the actor's entries, the critic's, then ``log_std``;
  two batched MLPs over S rows.

Gradients: the loss code writes d(loss)/d(actor output) and d(loss)/d(value) into the targets of
:meth:`ActorCritic.grad_targets` and d(loss)/d(log_std) into :attr:`ActorCritic.d_log_std`;
:meth:`ActorCritic.backward` runs the networks' backward passes and gathers every gradient into
one (S, P) tensor laid out like the bank (one ``torch.cat``).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch

from hebbrun.rl.batched_nets import (
    ADAM_ALIGN,
    Activation,
    BackpropMLP,
    ParameterBank,
    mlp_shapes,
)


class ActorCritic:
    """Actor and critic networks of S seeds over one parameter bank.

    Args:
        n_seeds: S.
        observation_dim: observation length.
        action_dim: the actor's output width A (continuous: action dimensions; discrete: the
            number of actions).
        net_arch_pi, net_arch_vf: hidden layers of the actor and of the critic.
        activation: hidden activation.
        log_std: continuous actions: a ``log_std`` parameter (A,) per seed.

    Attributes:
        params: the :class:`ParameterBank` (``actor.{i}.weight/bias``, ``critic.{i}.weight/bias``
            in SB3's layout transposed, ``log_std``).
        fused: the fused layout (see the module docstring).
        grad: (S, P) gradient of the last :meth:`backward`, laid out like ``params.flat``.
        d_log_std: (S, A) target for d(loss)/d(log_std), read by :meth:`backward`.
    """

    def __init__(self, n_seeds: int, observation_dim: int, action_dim: int,
                 net_arch_pi: Sequence[int], net_arch_vf: Sequence[int], activation: Activation,
                 log_std: bool) -> None:
        S, A = int(n_seeds), int(action_dim)
        self.n_seeds, self.action_dim, self.observation_dim = S, A, int(observation_dim)
        pi_sizes = [self.observation_dim, *net_arch_pi, A]
        vf_sizes = [self.observation_dim, *net_arch_vf, 1]
        self.fused = list(net_arch_pi) == list(net_arch_vf) and len(net_arch_pi) > 0
        if self.fused:
            last = len(net_arch_pi)
            hidden = net_arch_pi[-1]
            actor = {**mlp_shapes("actor", pi_sizes)}
            critic = {**mlp_shapes("critic", vf_sizes[:-1]),
                      f"_critic.{last}.weight": (hidden, A), f"_critic.{last}.bias": (A,)}
            if log_std:
                actor["log_std"] = (A,)
                critic["_critic.pad"] = (A,)
            aliases = {f"critic.{last}.weight": (f"_critic.{last}.weight",
                                                 (slice(None), slice(0, 1))),
                       f"critic.{last}.bias": (f"_critic.{last}.bias", (slice(0, 1),))}
            # blocks of a multiple of ADAM_ALIGN / 2 floats: rows of a multiple of ADAM_ALIGN
            member = sum(int(np.prod(shape)) for shape in actor.values())
            self._pad = -member % (ADAM_ALIGN // 2)
            if self._pad:
                actor["_actor.align"] = critic["_critic.align"] = (self._pad,)
            self.params = ParameterBank(S, {**actor, **critic}, aliases)
            rows = self.params.rows(2)  # (2S, M): row 2s actor, 2s + 1 critic of seed s
            weights, biases = [], []
            for i, (n_in, n_out) in enumerate(zip(pi_sizes[:-1], pi_sizes[1:])):
                start = self.params.offset(f"actor.{i}.weight")
                weights.append(rows[:, start:start + n_in * n_out].view(2 * S, n_in, n_out))
                start = self.params.offset(f"actor.{i}.bias")
                biases.append(rows[:, start:start + n_out])
            self.net = BackpropMLP(weights, biases, activation)
            self._grad_rows_shape = (2 * S, rows.shape[1])
            # log_std's gradient in the actor rows, zero in the critic's padding rows
            self._extra = torch.zeros(2 * S, A) if log_std else None
            self.d_log_std = self._extra.view(S, 2, A)[:, 0] if log_std else None
        else:
            shapes = {**mlp_shapes("actor", pi_sizes), **mlp_shapes("critic", vf_sizes)}
            if log_std:
                shapes["log_std"] = (A,)
            self.params = ParameterBank(S, shapes, align=ADAM_ALIGN)
            self._pad = self.params.entry_shapes.get("_align", (0,))[0]
            self.actor = BackpropMLP(
                [self.params[f"actor.{i}.weight"] for i in range(len(pi_sizes) - 1)],
                [self.params[f"actor.{i}.bias"] for i in range(len(pi_sizes) - 1)], activation)
            self.critic = BackpropMLP(
                [self.params[f"critic.{i}.weight"] for i in range(len(vf_sizes) - 1)],
                [self.params[f"critic.{i}.bias"] for i in range(len(vf_sizes) - 1)], activation)
            self._grad_rows_shape = (S, self.params.size)
            self.d_log_std = torch.zeros(S, A) if log_std else None
        self.grad = torch.zeros(S, self.params.size)
        self._zeros = torch.zeros(self._grad_rows_shape[0], self._pad)  # the padding's gradient
        self._targets: dict[int, tuple[torch.Tensor, ...]] = {}
        self._inputs: dict[int, tuple[torch.Tensor, np.ndarray, torch.Tensor]] = {}
        self._outputs: dict[tuple[int, bool], tuple[torch.Tensor, torch.Tensor]] = {}
        self._n: int | None = None

    # --- inputs ---------------------------------------------------------------------------

    def input(self, observations: torch.Tensor | np.ndarray) -> torch.Tensor:
        """The networks' input for observations (S, N, obs_dim), torch or numpy (copied into
        a buffer reused per N; fused: each seed's observations for its two rows)."""
        n = int(observations.shape[1])
        buffers = self._inputs.get(n)
        if buffers is None:
            S = self.n_seeds
            shape = (S, 2, n, self.observation_dim) if self.fused else (S, n, self.observation_dim)
            tensor = torch.zeros(shape)
            net_input = tensor.view(-1, n, self.observation_dim)
            buffers = self._inputs[n] = (tensor, tensor.numpy(), net_input)
        tensor, array, net_input = buffers
        if isinstance(observations, np.ndarray):
            source = observations[:, None] if self.fused else observations
            np.copyto(array, source, casting="same_kind")
        else:
            tensor.copy_(observations.unsqueeze(1) if self.fused else observations)
        return net_input

    def gather_input(self, observations: torch.Tensor, order: torch.Tensor) -> torch.Tensor:
        """The networks' input for ``observations[s, order[s]]`` of every seed s
        (observations (S, N, obs_dim), order (S, N) int64); minibatches are ``[:, a:b]``."""
        S, n = order.shape
        index = order.unsqueeze(-1).expand(S, n, self.observation_dim)
        if not self.fused:
            return torch.gather(observations, 1, index)
        gathered = torch.empty(S, 2, n, self.observation_dim)
        torch.gather(observations, 1, index, out=gathered[:, 0])
        gathered[:, 1].copy_(gathered[:, 0])
        return gathered.view(2 * S, n, self.observation_dim)

    # --- passes ---------------------------------------------------------------------------

    def forward(self, x: torch.Tensor, train: bool = True) -> tuple[torch.Tensor, torch.Tensor]:
        """The actor's output (S, N, A) (mean or logits) and the values (S, N) for an input of
        :meth:`input` / :meth:`gather_input` (views of buffers reused per (N, train))."""
        n = int(x.shape[1])
        outputs = self._outputs.get((n, train))
        if outputs is None:
            outputs = self._outputs[(n, train)] = self._output_views(n, train)
        if self.fused:
            self.net.forward(x, train)
        else:
            self.actor.forward(x, train)
            self.critic.forward(x, train)
        return outputs

    def _output_views(self, n: int, train: bool) -> tuple[torch.Tensor, torch.Tensor]:
        S = self.n_seeds
        if self.fused:
            by_seed = self.net.plan(n, train).output.view(S, 2, n, self.action_dim)
            return by_seed[:, 0], by_seed[:, 1, :, 0]
        return (self.actor.plan(n, train).output,
                self.critic.plan(n, train).output[..., 0])

    def grad_targets(self, n: int) -> tuple[torch.Tensor, torch.Tensor]:
        """Where the loss code writes d(loss)/d(actor output) (S, n, A) and d(loss)/d(value)
        (S, n) for the next :meth:`backward` (buffers reused per n)."""
        targets = self._targets.get(n)
        if targets is None:
            S, A = self.n_seeds, self.action_dim
            if self.fused:
                # the critic rows' padding columns stay zero
                d_out = torch.zeros(2 * S, n, A)
                by_seed = d_out.view(S, 2, n, A)
                targets = (by_seed[:, 0], by_seed[:, 1, :, 0], d_out)
            else:
                d_policy, d_value = torch.zeros(S, n, A), torch.zeros(S, n, 1)
                targets = (d_policy, d_value[..., 0], d_policy, d_value)
            self._targets[n] = targets
        self._n = n
        return targets[0], targets[1]

    def backward(self) -> torch.Tensor:
        """Backward passes of the last training :meth:`forward` from the gradients written
        into :meth:`grad_targets` and :attr:`d_log_std`; returns :attr:`grad` (S, P)."""
        targets = self._targets[self._n]
        if self.fused:
            self.net.backward(targets[2])
            pieces = self.net.grad_pieces()
            if self._extra is not None:
                pieces.append(self._extra)
            if self._pad:
                pieces.append(self._zeros)
        else:
            self.actor.backward(targets[2])
            self.critic.backward(targets[3])
            pieces = self.actor.grad_pieces() + self.critic.grad_pieces()
            if self.d_log_std is not None:
                pieces.append(self.d_log_std)
            if self._pad:
                pieces.append(self._zeros)
        torch.cat(pieces, dim=1, out=self.grad.view(self._grad_rows_shape))
        return self.grad
