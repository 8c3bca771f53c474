"""Networks of S independent seeds in one set of tensors (a leading seed axis everywhere).

Layout. All parameters of one model (for PPO: actor, critic and log_std together, as SB3's
single optimizer sees them) live in one :class:`ParameterBank`: a (S, P) float32 tensor, one
contiguous row of P numbers per seed (SAC's twin critics: a bank of 2S rows, one per seed and
critic, so that both critics run as one batched network). Each named parameter is a view
of that row, shaped (S, *shape), and is what the forward pass uses; gradients are gathered
back into a (S, P) tensor, so Adam and the gradient-norm clipping are a handful of
operations on one tensor whatever the number of layers.

Linear layers store their weights transposed with respect to ``torch.nn.Linear``:
``weight`` is (S, in, out) and ``bias`` (S, out), so that ``y[s] = x[s] @ weight[s] + bias[s]``
for inputs x of shape (S, N, in) is one ``torch.baddbmm``.

Independence and batch-size invariance. Seed ``s``'s numbers must not depend on which seeds
share its batch (the runner promises byte-identical CSVs whatever the batch size). Every
operation here acts on each seed's slice alone, and the kernels are chosen so that the bits of
seed ``s`` do not depend on S either (checked by ``tests/test_rl_*.py`` with ``torch.equal``
with one torch thread, the setting the runner uses; with more threads torch may split a
kernel's work differently and that is not checked):

- ``baddbmm``/``bmm`` on CPU in float32 run one GEMM per seed with the same shapes whatever
  S, except for a one-column output (a value or Q head: a matrix-vector product), where
  S = 1 takes a different kernel than S > 1 and the last bits differ. :func:`batched_linear`
  therefore computes one-output layers as a multiply and a sum over the input axis, whose
  bits do not depend on S.
- reductions are taken over axes inside a seed (never over the seed axis); elementwise
  operations (tanh, exp, log, Adam's arithmetic) are per element.
- random numbers come from counter-based per-seed streams or per-seed generators
  (:class:`StreamBlock` draws them many uses at a time: a draw of the per-seed streams costs
  tens of microseconds of numpy calls whatever its size).

Adam. ``torch.optim.Adam`` is elementwise, so on batched tensors it is per seed as long as
every seed steps together; but its step count (for the bias corrections) is one per tensor.
PPO's ``target_kl`` stops seeds at different minibatches, after which a stopped seed must
neither move nor count steps, so :class:`BatchedAdam` makes each seed's row its own tensor
of torch's fused Adam (its own step count) and steps only the rows of the seeds in a mask.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import Literal

import numpy as np
import torch

from hebbrun.rng import BatchRNG

Activation = Literal["tanh", "relu"]

#: hidden-layer activations by name (SB3's ``activation_fn``: nn.Tanh / nn.ReLU)
ACTIVATIONS: dict[str, Callable[[torch.Tensor], torch.Tensor]] = {
    "tanh": torch.tanh,
    "relu": torch.relu,
}


def batched_linear(x: torch.Tensor, weight: torch.Tensor, bias: torch.Tensor) -> torch.Tensor:
    """``x[s] @ weight[s] + bias[s]`` for every seed s.

    Args:
        x: (S, N, in) inputs.
        weight: (S, in, out) weights (transposed ``nn.Linear`` weights).
        bias: (S, out) biases.

    Returns:
        (S, N, out) outputs.
    """
    if weight.shape[-1] == 1:
        # matrix-vector product: bmm's kernel for it differs between S = 1 and S > 1 in the
        # last bits; a multiply and a sum over the input axis does not depend on S
        return (x * weight.transpose(1, 2)).sum(-1, keepdim=True) + bias.unsqueeze(1)
    return torch.baddbmm(bias.unsqueeze(1), x, weight)


def mlp_shapes(prefix: str, sizes: Sequence[int]) -> dict[str, tuple[int, ...]]:
    """Parameter shapes (without the seed axis) of an MLP with layer widths ``sizes``
    (input, hidden..., output): ``{prefix}.{i}.weight`` (in, out) and ``{prefix}.{i}.bias``."""
    shapes: dict[str, tuple[int, ...]] = {}
    for i, (n_in, n_out) in enumerate(zip(sizes[:-1], sizes[1:])):
        shapes[f"{prefix}.{i}.weight"] = (int(n_in), int(n_out))
        shapes[f"{prefix}.{i}.bias"] = (int(n_out),)
    return shapes


class ParameterBank:
    """The parameters of S independent networks: one (S, P) float32 tensor, named views.

    Args:
        n_seeds: S.
        shapes: parameter name -> shape without the seed axis, in storage order.

    ``bank[name]`` is the (S, *shape) view of that parameter; the views are autograd leaves
    (``requires_grad``), so ``torch.autograd.grad(loss, bank.parameters)`` gives their
    gradients, which :meth:`flatten` gathers into a (S, P) tensor. Updates go to
    :attr:`flat` (in place, under ``torch.no_grad``) and show in every view.
    """

    def __init__(self, n_seeds: int, shapes: Mapping[str, tuple[int, ...]]) -> None:
        self.n_seeds = int(n_seeds)
        self.shapes = {name: tuple(int(d) for d in shape) for name, shape in shapes.items()}
        self.offsets: dict[str, tuple[int, int]] = {}
        start = 0
        for name, shape in self.shapes.items():
            size = int(np.prod(shape, dtype=np.int64))
            self.offsets[name] = (start, start + size)
            start += size
        self.size = start
        self.flat = torch.zeros(self.n_seeds, self.size, dtype=torch.float32)
        self._views: dict[str, torch.Tensor] = {}
        for name, (begin, end) in self.offsets.items():
            view = self.flat[:, begin:end].view(self.n_seeds, *self.shapes[name])
            self._views[name] = view.requires_grad_(True)

    def __getitem__(self, name: str) -> torch.Tensor:
        return self._views[name]

    def __contains__(self, name: str) -> bool:
        return name in self._views

    @property
    def names(self) -> list[str]:
        """Parameter names in storage order."""
        return list(self.shapes)

    @property
    def parameters(self) -> list[torch.Tensor]:
        """The (S, *shape) parameter views in storage order."""
        return list(self._views.values())

    def flatten(self, tensors: Sequence[torch.Tensor]) -> torch.Tensor:
        """Per-parameter tensors (S, *shape) in storage order -> one (S, P) tensor."""
        return torch.cat([t.reshape(self.n_seeds, -1) for t in tensors], dim=1)

    def split(self, flat: torch.Tensor) -> dict[str, torch.Tensor]:
        """A (S, P) tensor laid out like :attr:`flat` -> name -> (S, *shape) views."""
        return {name: flat[:, begin:end].reshape(self.n_seeds, *self.shapes[name])
                for name, (begin, end) in self.offsets.items()}

    @torch.no_grad()
    def set_linear(self, prefix: str, seed: int, weight: torch.Tensor,
                   bias: torch.Tensor) -> None:
        """Write an ``nn.Linear``-layout weight (out, in) and bias (out,) into seed ``seed``'s
        ``{prefix}.weight`` (stored transposed) and ``{prefix}.bias``."""
        self[f"{prefix}.weight"][seed].copy_(weight.detach().t())
        self[f"{prefix}.bias"][seed].copy_(bias.detach())

    @torch.no_grad()
    def copy_from(self, other: ParameterBank) -> None:
        """Copy another bank's numbers (same layout) into this one."""
        if other.shapes != self.shapes or other.n_seeds != self.n_seeds:
            raise ValueError("parameter banks differ in layout")
        self.flat.copy_(other.flat)

    def numpy_state(self, prefix: str = "") -> dict[str, np.ndarray]:
        """name -> (S, *shape) float32 array (a copy)."""
        return {prefix + name: view.detach().numpy().copy() for name, view in self._views.items()}

    @torch.no_grad()
    def load_numpy_state(self, state: Mapping[str, np.ndarray], prefix: str = "") -> None:
        """Inverse of :meth:`numpy_state` (every parameter must be present, same shapes)."""
        for name, view in self._views.items():
            value = np.asarray(state[prefix + name])
            if value.shape != tuple(view.shape):
                raise ValueError(f"{prefix}{name}: shape {value.shape}, expected "
                                 f"{tuple(view.shape)}")
            view.copy_(torch.from_numpy(value.astype(np.float32, copy=False)))


class BatchedMLP:
    """S multilayer perceptrons: linear layers with an activation between them, the layout of
    SB3's ``mlp_extractor`` net followed by its output head (``activate_output=False``) or of
    a latent net such as SAC's ``latent_pi`` (``activate_output=True``).

    Args:
        weights, biases: per layer, (S, in, out) and (S, out) tensors (views of a
            :class:`ParameterBank`, or detached copies).
        activation: hidden activation name (``tanh`` or ``relu``).
        activate_output: apply the activation after the last layer too.
    """

    def __init__(self, weights: Sequence[torch.Tensor], biases: Sequence[torch.Tensor],
                 activation: Activation, activate_output: bool = False) -> None:
        self.weights = list(weights)
        self.biases = list(biases)
        self.activation_name = activation
        self.activation = ACTIVATIONS[activation]
        self.activate_output = activate_output

    @classmethod
    def from_bank(cls, bank: ParameterBank, prefix: str, activation: Activation,
                  activate_output: bool = False) -> BatchedMLP:
        """The MLP whose layers are the bank's ``{prefix}.{i}.weight/bias``."""
        n_layers = 0
        while f"{prefix}.{n_layers}.weight" in bank:
            n_layers += 1
        return cls([bank[f"{prefix}.{i}.weight"] for i in range(n_layers)],
                   [bank[f"{prefix}.{i}.bias"] for i in range(n_layers)], activation,
                   activate_output)

    def __call__(self, x: torch.Tensor) -> torch.Tensor:
        """(S, N, in) -> (S, N, out)."""
        last = len(self.weights) - 1
        for i, (weight, bias) in enumerate(zip(self.weights, self.biases)):
            x = batched_linear(x, weight, bias)
            if i < last or self.activate_output:
                x = self.activation(x)
        return x

    def seed_copy(self, seed: int) -> BatchedMLP:
        """A detached copy of seed ``seed``'s network (S = 1), unaffected by later updates."""
        return BatchedMLP([w[seed:seed + 1].detach().clone() for w in self.weights],
                          [b[seed:seed + 1].detach().clone() for b in self.biases],
                          self.activation_name, self.activate_output)


class StreamBlock:
    """Draws of the seeds' streams made ``rows`` uses at a time.

    Args:
        rng: the seeds' streams (:class:`hebbrun.rng.BatchRNG`).
        kind: ``normal`` (``rng.normal``) or ``random`` (uniform [0, 1), ``rng.random``).
        row_shape: shape of one use, without the seed axis.
        rows: uses per block.
        dtype: dtype the draws are cast to.

    :meth:`next` returns the next (S, *row_shape) row; when the block is used up it draws a
    new one with one lockstep call ``rng.<kind>((rows, *row_shape))``. The call sequence of the
    streams therefore depends only on how many rows were used, the same for every seed.
    """

    def __init__(self, rng: BatchRNG, kind: Literal["normal", "random"],
                 row_shape: tuple[int, ...], rows: int, dtype: type = np.float32) -> None:
        if kind not in ("normal", "random"):
            raise ValueError(f"kind: normal or random, got {kind!r}")
        self.rng, self.kind, self.rows = rng, kind, int(rows)
        self.row_shape = tuple(int(d) for d in row_shape)
        self.block = np.zeros((rng.batch_size, self.rows, *self.row_shape), dtype=dtype)
        self.pos = self.rows  # used up: the first use draws

    def next(self) -> np.ndarray:
        """The next row, (S, *row_shape)."""
        if self.pos == self.rows:
            draw = self.rng.normal if self.kind == "normal" else self.rng.random
            self.block[...] = draw((self.rows, *self.row_shape))
            self.pos = 0
        row = self.block[:, self.pos]
        self.pos += 1
        return row

    def numpy_state(self, prefix: str) -> dict[str, np.ndarray]:
        """The block (S, rows, ...) and the position in it (S,), as arrays (copies)."""
        return {f"{prefix}block": self.block.copy(),
                f"{prefix}pos": np.full(self.block.shape[0], self.pos, dtype=np.int64)}

    def load_numpy_state(self, state: Mapping[str, np.ndarray], prefix: str) -> None:
        """Inverse of :meth:`numpy_state`."""
        block = np.asarray(state[prefix + "block"])
        if block.shape != self.block.shape:
            raise ValueError(f"{prefix}block: shape {block.shape}, expected {self.block.shape}")
        positions = np.unique(np.asarray(state[prefix + "pos"]))
        if positions.size != 1:
            raise ValueError(f"{prefix}pos: the seeds draw in lockstep, got {positions}")
        self.block[...] = block
        self.pos = int(positions[0])


def pytorch_default_linear(n_in: int, n_out: int,
                           generator: torch.Generator) -> tuple[torch.Tensor, torch.Tensor]:
    """``nn.Linear(n_in, n_out)``'s default initialisation drawn from ``generator``, in its
    order: weight (out, in) Kaiming-uniform with a = sqrt(5), then bias U(-1/sqrt(in),
    1/sqrt(in)). With a generator seeded like ``torch.manual_seed`` it reproduces the layers
    SB3 builds one after the other."""
    weight = torch.empty(n_out, n_in)
    torch.nn.init.kaiming_uniform_(weight, a=math.sqrt(5), generator=generator)
    bound = 1.0 / math.sqrt(n_in) if n_in > 0 else 0.0
    bias = torch.empty(n_out)
    torch.nn.init.uniform_(bias, -bound, bound, generator=generator)
    return weight, bias


def orthogonal_linear(n_in: int, n_out: int, gain: float,
                      generator: torch.Generator) -> tuple[torch.Tensor, torch.Tensor]:
    """SB3's ``init_weights`` for PPO (``ortho_init``): an orthogonal (out, in) weight scaled
    by ``gain`` (Saxe et al. 2014), drawn from ``generator``, and a zero bias."""
    weight = torch.empty(n_out, n_in)
    torch.nn.init.orthogonal_(weight, gain=gain, generator=generator)
    return weight, torch.zeros(n_out)


def clip_grad_norm_per_seed(grad: torch.Tensor, max_norm: float) -> torch.Tensor:
    """Scale each seed's gradient so that its global 2-norm is at most ``max_norm``, in place.

    The formula of ``torch.nn.utils.clip_grad_norm_`` applied to each seed's row alone:
    ``total_norm`` over all of the seed's parameters, ``clip_coef = max_norm / (total_norm +
    1e-6)`` clamped at 1, the gradient multiplied by it. (torch takes the norm of the
    per-parameter norms; this is the norm of the whole row: the same number up to rounding.)

    Args:
        grad: (S, P) gradients, one row per seed.
        max_norm: the largest norm a seed's gradient keeps.

    Returns:
        (S,) gradient norms before clipping.
    """
    total_norm = torch.linalg.vector_norm(grad, 2, dim=1)
    clip_coef = torch.clamp(max_norm / (total_norm + 1e-6), max=1.0)
    grad.mul_(clip_coef.unsqueeze(1))
    return total_norm


class BatchedAdam:
    """Adam (Kingma & Ba 2015) on a (S, P) parameter tensor, one step count per seed.

    Args:
        params: (S, P) tensor updated in place (a :attr:`ParameterBank.flat`).
        betas: (beta1, beta2).
        eps: added to the denominator (SB3's PPO uses 1e-5, torch's default is 1e-8).

    Each seed's row is one tensor of torch's fused Adam kernel (``torch._fused_adam_``, what
    ``torch.optim.Adam(fused=True)`` runs): one pass over the parameters for all seeds, with
    each row's own step count in its bias corrections. :meth:`step` passes only the rows of
    the seeds that step, so a seed outside the mask keeps its parameters, moments and step
    count. Per seed this is ``torch.optim.Adam(fused=True)`` on that seed alone, bit for bit;
    SB3's default (single-tensor) Adam computes the same formula with other roundings.
    """

    def __init__(self, params: torch.Tensor, betas: tuple[float, float] = (0.9, 0.999),
                 eps: float = 1e-8) -> None:
        if params.dim() != 2 or not params.is_contiguous():
            raise ValueError("params must be a contiguous (S, P) tensor")
        self.params = params
        self.beta1, self.beta2 = float(betas[0]), float(betas[1])
        self.eps = float(eps)
        self.exp_avg = torch.zeros_like(params)
        self.exp_avg_sq = torch.zeros_like(params)
        # per-seed rows (contiguous views) and step counts, as torch's optimizer state holds
        # them per parameter tensor (float32 step tensors)
        self._rows = (list(params.unbind(0)), list(self.exp_avg.unbind(0)),
                      list(self.exp_avg_sq.unbind(0)))
        self._steps = [torch.zeros((), dtype=torch.float32) for _ in range(params.shape[0])]

    @property
    def steps(self) -> np.ndarray:
        """(S,) step counts."""
        return np.array([int(step.item()) for step in self._steps], dtype=np.int64)

    @torch.no_grad()
    def step(self, grad: torch.Tensor, lr: float, active: np.ndarray | None = None) -> None:
        """One Adam step with gradient ``grad`` (S, P) for the seeds where ``active``."""
        if grad.shape != self.params.shape:
            raise ValueError(f"grad: shape {tuple(grad.shape)}, expected "
                             f"{tuple(self.params.shape)}")
        grads = list(grad.contiguous().unbind(0))
        params, exp_avgs, exp_avg_sqs = self._rows
        steps = self._steps
        if active is not None and not np.all(active):
            seeds = np.flatnonzero(active)
            if seeds.size == 0:
                return
            params, exp_avgs, exp_avg_sqs, steps, grads = (
                [rows[s] for s in seeds] for rows in (params, exp_avgs, exp_avg_sqs, steps, grads))
        torch._foreach_add_(steps, 1)
        torch._fused_adam_(params, grads, exp_avgs, exp_avg_sqs, [], steps, lr=float(lr),
                           beta1=self.beta1, beta2=self.beta2, weight_decay=0.0, eps=self.eps,
                           amsgrad=False, maximize=False)

    def numpy_state(self, prefix: str) -> dict[str, np.ndarray]:
        """Moments (S, P) and step counts (S,) as arrays (copies)."""
        return {f"{prefix}exp_avg": self.exp_avg.numpy().copy(),
                f"{prefix}exp_avg_sq": self.exp_avg_sq.numpy().copy(),
                f"{prefix}steps": self.steps}

    @torch.no_grad()
    def load_numpy_state(self, state: Mapping[str, np.ndarray], prefix: str) -> None:
        """Inverse of :meth:`numpy_state`."""
        for name in ("exp_avg", "exp_avg_sq"):
            value = np.asarray(state[prefix + name], dtype=np.float32)
            if value.shape != tuple(self.params.shape):
                raise ValueError(f"{prefix}{name}: shape {value.shape}, expected "
                                 f"{tuple(self.params.shape)}")
            getattr(self, name).copy_(torch.from_numpy(value))
        steps = np.asarray(state[prefix + "steps"], dtype=np.int64)
        if steps.shape != (len(self._steps),):
            raise ValueError(f"{prefix}steps: shape {steps.shape}, expected "
                             f"{(len(self._steps),)}")
        for tensor, value in zip(self._steps, steps):
            tensor.fill_(float(value))
