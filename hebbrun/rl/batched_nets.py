"""Networks of S independent seeds in one set of tensors (a leading seed axis everywhere).

Layout. All parameters of one model (for PPO: actor, critic and log_std together, as SB3's
single optimizer sees them) live in one :class:`ParameterBank`: a (S, P) float32 tensor, one
contiguous row of P numbers per seed. Each named parameter is a view of that row, shaped
(S, *shape). Networks that run as one batched network over several rows per seed (SAC's twin
critics; PPO's actor and critic when their hidden layers have the same sizes) lay each seed's
row out as equal blocks, one per member, so that the bank viewed as (k S, P / k) rows gives
every layer as one (k S, in, out) tensor (row k s + m = member m of seed s); padding entries
(names starting with ``_``) keep the blocks equal and are not parameters.

Forward and backward passes are written by hand (:class:`BackpropMLP`, no autograd): a layer is
one ``baddbmm``, its backward two ``bmm`` and a sum; the gradients land in contiguous buffers
that one ``torch.cat`` gathers into a (S, P) tensor laid out like the bank, so Adam and the
gradient-norm clipping are a handful of operations on one tensor whatever the number of layers.

Linear layers store their weights transposed with respect to ``torch.nn.Linear``:
``weight`` is (S, in, out) and ``bias`` (S, out), so that ``y[s] = x[s] @ weight[s] + bias[s]``
for inputs x of shape (S, N, in) is one ``torch.baddbmm``.

Independence and batch-size invariance. Seed ``s``'s numbers must not depend on which seeds
share its batch (the runner promises byte-identical CSVs whatever the batch size). Every
operation here acts on each seed's slice alone, and the kernels are chosen so that the bits of
seed ``s`` do not depend on S either (checked by ``tests/test_rl_*.py`` with ``torch.equal``
with one torch thread, the setting the runner uses; with more threads torch may split a
kernel's work differently and that is not checked):

- ``bmm``/``baddbmm`` on CPU in float32 (MKL) compute each matrix of a batch of two or more
  with the same kernel whatever the batch size; a batch of one matrix whose result has a
  single row or column (a value or Q head, a matrix-vector product) takes another kernel and
  the last bits differ. Every matrix product here therefore runs on at least two matrices: a
  single one is expanded to two (a stride-0 view, :func:`batch_of_two`) and the first result
  kept.
- reductions are taken over axes inside a seed (never over the seed axis); elementwise
  operations (tanh, exp, log, Adam's arithmetic; torch computes tanh, exp and log with MKL's
  vector library, whose result for an element does not depend on the array's length) are per
  element. ``sigmoid`` and ``softplus`` are avoided: their vectorised and scalar (array tail)
  code paths round differently.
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
from typing import Any, Literal, TypeVar

import numpy as np
import torch

from hebbrun.core.rng import BatchRNG

Activation = Literal["tanh", "relu"]

#: hidden-layer activations by name (SB3's ``activation_fn``: nn.Tanh / nn.ReLU)
ACTIVATIONS: dict[str, Callable[[torch.Tensor], torch.Tensor]] = {
    "tanh": torch.tanh,
    "relu": torch.relu,
}


def batch_of_two(tensor: torch.Tensor) -> torch.Tensor:
    """``tensor`` with a leading axis of one expanded to two (a stride-0 view; longer axes
    unchanged): ``bmm`` on one matrix takes another kernel than on a batch (see the module
    docstring), so a single matrix is multiplied as a batch of two equal ones."""
    if tensor.shape[0] == 1:
        return tensor.expand(2, *tensor.shape[1:])
    return tensor


def batched_linear(x: torch.Tensor, weight: torch.Tensor, bias: torch.Tensor) -> torch.Tensor:
    """``x[s] @ weight[s] + bias[s]`` for every seed s (one ``baddbmm``; a single seed is
    computed as a batch of two, :func:`batch_of_two`, so that its bits do not depend on S).

    Args:
        x: (S, N, in) inputs.
        weight: (S, in, out) weights (transposed ``nn.Linear`` weights).
        bias: (S, out) biases.

    Returns:
        (S, N, out) outputs.
    """
    rows = x.shape[0]
    return torch.baddbmm(batch_of_two(bias.unsqueeze(1)), batch_of_two(x),
                         batch_of_two(weight))[:rows]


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
        shapes: entry name -> shape without the seed axis, in storage order. Entries whose
            name starts with ``_`` are padding (storage only, not parameters).
        align: rows padded (entry ``_align``) to a multiple of this many floats (see
            :class:`BatchedAdam`).
        aliases: name -> (entry, index): a parameter that is part of an entry, the view
            ``entry_view[(slice(None), *index)]`` (e.g. the first column of a padded head).

    ``bank[name]`` is the (S, *shape) view of that parameter. Updates go to :attr:`flat` (in
    place) or to the views and show in both.
    """

    def __init__(self, n_seeds: int, shapes: Mapping[str, tuple[int, ...]],
                 aliases: Mapping[str, tuple[str, tuple[slice, ...]]] | None = None,
                 align: int = 1) -> None:
        self.n_seeds = int(n_seeds)
        self.entry_shapes = {name: tuple(int(d) for d in shape) for name, shape in shapes.items()}
        pad = -sum(int(np.prod(shape, dtype=np.int64)) for shape in self.entry_shapes.values())
        if pad % align:
            self.entry_shapes["_align"] = (pad % align,)
        self.offsets: dict[str, tuple[int, int]] = {}
        start = 0
        for name, shape in self.entry_shapes.items():
            size = int(np.prod(shape, dtype=np.int64))
            self.offsets[name] = (start, start + size)
            start += size
        self.size = start
        self.aliases = dict(aliases or {})
        self.flat = torch.zeros(self.n_seeds, self.size, dtype=torch.float32)
        self._views = self.split(self.flat)
        self.shapes = {name: tuple(view.shape[1:]) for name, view in self._views.items()}

    def __getitem__(self, name: str) -> torch.Tensor:
        return self._views[name]

    def __contains__(self, name: str) -> bool:
        return name in self._views

    @property
    def names(self) -> list[str]:
        """Parameter names (storage order, then aliases)."""
        return list(self._views)

    @property
    def parameters(self) -> list[torch.Tensor]:
        """The (S, *shape) parameter views (order of :attr:`names`)."""
        return list(self._views.values())

    def rows(self, members: int) -> torch.Tensor:
        """:attr:`flat` as (members S, P / members): each seed's row cut into equal blocks."""
        if self.size % members:
            raise ValueError(f"a row of {self.size} does not split into {members} blocks")
        return self.flat.view(self.n_seeds * members, self.size // members)

    def split(self, flat: torch.Tensor) -> dict[str, torch.Tensor]:
        """A (S, P) tensor laid out like :attr:`flat` (parameters, gradients, moments) ->
        parameter name -> (S, *shape) view."""
        entries = {name: flat[:, begin:end].view(flat.shape[0], *self.entry_shapes[name])
                   for name, (begin, end) in self.offsets.items()}
        views = {name: view for name, view in entries.items() if not name.startswith("_")}
        for name, (entry, index) in self.aliases.items():
            views[name] = entries[entry][(slice(None), *index)]
        return views

    def offset(self, name: str) -> int:
        """Where entry ``name`` starts in a row."""
        return self.offsets[name][0]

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
        if other.entry_shapes != self.entry_shapes or other.n_seeds != self.n_seeds:
            raise ValueError("parameter banks differ in layout")
        self.flat.copy_(other.flat)

    def numpy_state(self, prefix: str = "") -> dict[str, np.ndarray]:
        """name -> (S, *shape) float32 array (a copy)."""
        return {prefix + name: view.numpy().copy() for name, view in self._views.items()}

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


_TANH_BACKWARD = torch.ops.aten.tanh_backward.grad_input
_THRESHOLD_BACKWARD = torch.ops.aten.threshold_backward.grad_input


class BackpropMLP:
    """R multilayer perceptrons (rows of a bank: one per seed, or one per seed and member) with
    a hand-written backward pass: autograd's numbers without its graph.

    Args:
        weights, biases: per layer, (R, in, out) and (R, out) views of a parameter bank (any
            strides with contiguous last axes); updates of the bank show in the network.
        activation: hidden activation name (``tanh`` or ``relu``).
        activate_output: apply the activation after the last layer too.

    :meth:`forward` keeps what :meth:`backward` needs (inputs and activations) in buffers that
    are allocated once per number of samples N and reused, with every view the passes use
    (a pass is then only its compute calls); outputs and gradients are such buffers too,
    valid until the next call with the same N. Products run on at least two matrices
    (:func:`batch_of_two`): with R = 1 each product is computed twice, as a batch of two
    equal matrices, so that a row's bits do not depend on R. Per layer, forward: one
    ``baddbmm`` and the activation; backward: the activation's backward (torch's
    ``tanh_backward`` / ``threshold_backward``, what autograd runs), ``bmm`` for the weight
    gradient (for a one-output layer, ``d^T @ h``: MKL's batched matrix-vector product the
    other way round is several times slower), a sum for the bias gradient, ``bmm`` for the
    input gradient (one-output layer: a broadcast product, the outer product it is).
    """

    def __init__(self, weights: Sequence[torch.Tensor], biases: Sequence[torch.Tensor],
                 activation: Activation, activate_output: bool = False) -> None:
        if activation not in ACTIVATIONS:
            raise ValueError(f"activation: tanh or relu, got {activation!r}")
        self.rows = int(weights[0].shape[0])
        self.mm_rows = max(self.rows, 2)
        self.sizes = [int(weights[0].shape[1])] + [int(w.shape[2]) for w in weights]
        n_layers = len(weights)
        self.activation = activation
        self.activated = [i < n_layers - 1 or activate_output for i in range(n_layers)]
        self._weights = [batch_of_two(w) for w in weights]
        self._weights_t = [w.transpose(1, 2) for w in self._weights]
        self._biases = [batch_of_two(b.unsqueeze(1)) for b in biases]
        #: per layer, the weight gradient (mm_rows, in, out) and bias gradient (R, out) of the
        #: last backward (contiguous)
        self.weight_grads = [torch.zeros(self.mm_rows, n_in, n_out)
                             for n_in, n_out in zip(self.sizes[:-1], self.sizes[1:])]
        self.bias_grads = [torch.zeros(self.rows, n_out) for n_out in self.sizes[1:]]
        self._plans: dict[tuple[int, bool], _Plan] = {}
        self._input: torch.Tensor | None = None
        self._plan: _Plan | None = None

    def plan(self, n: int, train: bool) -> _Plan:
        """The buffers and views of passes over n samples (made once per (n, train))."""
        key = (n, train)
        plan = self._plans.get(key)
        if plan is None:
            plan = self._plans[key] = _Plan(self, n, train)
        return plan

    def forward(self, x: torch.Tensor, train: bool = True) -> torch.Tensor:
        """(R, N, in) -> (R, N, out). With ``train``, keeps what :meth:`backward` needs (the
        inference buffers are separate, so acting between a forward and its backward is
        safe)."""
        plan = self.plan(int(x.shape[1]), train)
        h = x.expand(2, *x.shape[1:]) if self.rows == 1 else x
        if train:
            self._input, self._plan = h, plan
        tanh = self.activation == "tanh"
        for bias, weight, out, activated in plan.forward_layers:
            torch.baddbmm(bias, h, weight, out=out)
            if activated:
                if tanh:
                    torch.tanh(out, out=out)
                else:
                    torch.relu_(out)
            h = out
        return plan.output

    def backward(self, d_out: torch.Tensor, weight_grads: bool = True,
                 input_grad: bool = False) -> torch.Tensor | None:
        """Gradients of a loss with respect to the parameters (into :attr:`weight_grads`,
        :attr:`bias_grads`) and, with ``input_grad``, to the input of the last training
        :meth:`forward`, given its gradient ``d_out`` (R, N, out) with respect to the output.

        Returns:
            The input gradient (R, N, in) (a buffer), or None.
        """
        plan = self._plan
        if plan is None:
            raise RuntimeError("backward() needs a forward(train=True) first")
        d = d_out.expand(2, *d_out.shape[1:]) if self.rows == 1 else d_out
        tanh = self.activation == "tanh"
        last = len(plan.backward_layers) - 1
        for i, layer in enumerate(plan.backward_layers):
            out, dz_buffer, h, weight_grad, bias_grad, dx, weight_t, one_output = layer
            if dz_buffer is None:
                dz = d
            elif tanh:
                dz = _TANH_BACKWARD(d, out, grad_input=dz_buffer)
            else:
                dz = _THRESHOLD_BACKWARD(d, out, 0, grad_input=dz_buffer)
            if h is None:
                h = self._input
            if weight_grads:
                if one_output:  # (1 x N) @ (N x in)
                    torch.bmm(dz.transpose(1, 2), h, out=weight_grad)
                else:
                    torch.bmm(h.transpose(1, 2), dz, out=weight_grad)
                torch.sum(dz if self.rows > 1 else dz[:1], 1, out=bias_grad)
            if i < last or input_grad:
                if one_output:
                    d = torch.mul(dz, weight_t, out=dx)
                else:
                    d = torch.bmm(dz, weight_t, out=dx)
        return d[:self.rows] if input_grad else None

    def grad_pieces(self) -> list[torch.Tensor]:
        """The parameter gradients as (R, k) tensors, layer by layer (weight, bias): a bank
        row's order when the layers are stored in sequence."""
        pieces = []
        for weight, bias in zip(self.weight_grads, self.bias_grads):
            pieces += [weight[:self.rows].view(self.rows, -1), bias]
        return pieces


class _Plan:
    """Buffers and views of a :class:`BackpropMLP`'s passes over n samples."""

    def __init__(self, net: BackpropMLP, n: int, train: bool) -> None:
        rows = net.mm_rows
        outputs = [torch.empty(rows, n, k) for k in net.sizes[1:]]
        self.forward_layers = list(zip(net._biases, net._weights, outputs, net.activated))
        self.output = outputs[-1][:net.rows]
        self.backward_layers = []
        if not train:
            return
        n_layers = len(outputs)
        for i in reversed(range(n_layers)):
            n_in, n_out = net.sizes[i], net.sizes[i + 1]
            # the activation's backward overwrites the input gradient of the layer above (a
            # buffer of ours; the top layer's is the caller's d_out: a buffer of its own)
            if not net.activated[i]:
                dz = None
            elif i == n_layers - 1:
                dz = torch.empty(rows, n, n_out)
            else:
                dz = self.backward_layers[-1][5]
            weight_grad = net.weight_grads[i]
            if n_out == 1:
                weight_grad = weight_grad.view(rows, 1, n_in)
            self.backward_layers.append((
                outputs[i], dz, outputs[i - 1] if i > 0 else None, weight_grad, net.bias_grads[i],
                torch.empty(rows, n, n_in), net._weights_t[i], n_out == 1))


class StreamBlock:
    """Draws of the seeds' streams made ``rows`` uses at a time.

    Args:
        rng: the seeds' streams (:class:`hebbrun.core.rng.BatchRNG`).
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


def clip_grad_norm_per_seed(grad: torch.Tensor, max_norm: float,
                            norm_out: torch.Tensor | None = None) -> torch.Tensor:
    """Scale each seed's gradient so that its global 2-norm is at most ``max_norm``, in place.

    The formula of ``torch.nn.utils.clip_grad_norm_`` applied to each seed's row alone:
    ``total_norm`` over all of the seed's parameters, ``clip_coef = max_norm / (total_norm +
    1e-6)`` clamped at 1, the gradient multiplied by it. (torch takes the norm of the
    per-parameter norms; this is the norm of the whole row: the same number up to rounding.)

    Args:
        grad: (S, P) gradients, one row per seed.
        max_norm: the largest norm a seed's gradient keeps.
        norm_out: optional (S,) tensor for the norms.

    Returns:
        (S,) gradient norms before clipping.
    """
    total_norm = torch.linalg.vector_norm(grad, 2, dim=1, out=norm_out)
    clip_coef = torch.clamp_(max_norm / (total_norm + 1e-6), max=1.0)
    grad.mul_(clip_coef.unsqueeze(1))
    return total_norm


#: rows of a multiple of this many floats let one fused Adam call over all seeds give each
#: seed the bits of a call on its row alone (no row ends in the kernel's scalar tail loop)
ADAM_ALIGN = 64


_Learner = TypeVar("_Learner")


def subset_workspace(owner: _Learner, cached: _Learner | None, n: int,
                     shared: Sequence[str]) -> _Learner:
    """An instance of ``owner``'s class for n seeds, where the update of n of owner's seeds
    runs: the attributes ``shared`` are owner's (hyperparameters, dimensions), the rest is
    made by the class's ``_build(n)`` (networks, parameter banks, optimizers, buffers; no
    streams, data or initial parameters). Returns ``cached`` when it has n seeds already."""
    if cached is not None and cached.n_seeds == n:
        return cached
    workspace: Any = object.__new__(type(owner))
    for name in shared:
        setattr(workspace, name, getattr(owner, name))
    workspace.n_seeds = n
    workspace._build(n)
    return workspace


class BatchedAdam:
    """Adam (Kingma & Ba 2015) on a (S, P) parameter tensor, one step count per seed.

    Args:
        params: (S, P) tensor updated in place (a :attr:`ParameterBank.flat`).
        betas: (beta1, beta2).
        eps: added to the denominator (SB3's PPO uses 1e-5, torch's default is 1e-8).

    Torch's fused Adam kernel (``torch._fused_adam_``, what ``torch.optim.Adam(fused=True)``
    runs) does the arithmetic. Per seed this is ``torch.optim.Adam(fused=True)`` on that seed
    alone, bit for bit; SB3's default (single-tensor) Adam computes the same formula with
    other roundings. Two ways, with the same bits:

    - every seed steps and all step counts are equal (always, unless PPO's target_kl stopped
      some seeds) and P is a multiple of :data:`ADAM_ALIGN`: one kernel call on the whole
      (S, P) tensor with the shared step count (the kernel's vector loop then covers every
      element exactly as in a call on one row: rows start and end on its chunk boundaries);
    - otherwise each seed's row is its own tensor of the kernel, with its own step count in
      its bias corrections, and only the rows of the seeds that step are passed, so a seed
      outside the mask keeps its parameters, moments and step count.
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
        self._counts = np.zeros(params.shape[0], dtype=np.int64)
        self._steps = [torch.zeros((), dtype=torch.float32) for _ in range(params.shape[0])]
        self._shared_step = torch.zeros((), dtype=torch.float32)
        self._whole = params.shape[1] % ADAM_ALIGN == 0
        self._grad_rows: tuple[torch.Tensor, list[torch.Tensor]] | None = None

    @property
    def steps(self) -> np.ndarray:
        """(S,) step counts."""
        return self._counts.copy()

    def _kernel(self, params: list[torch.Tensor], grads: list[torch.Tensor],
                exp_avgs: list[torch.Tensor], exp_avg_sqs: list[torch.Tensor],
                steps: list[torch.Tensor], lr: float) -> None:
        torch._fused_adam_(params, grads, exp_avgs, exp_avg_sqs, [], steps, lr=float(lr),
                           beta1=self.beta1, beta2=self.beta2, weight_decay=0.0, eps=self.eps,
                           amsgrad=False, maximize=False)

    def step(self, grad: torch.Tensor, lr: float, active: np.ndarray | None = None) -> None:
        """One Adam step with gradient ``grad`` (S, P) for the seeds where ``active`` (no
        autograd anywhere: parameters and gradients are plain tensors)."""
        if grad.shape != self.params.shape:
            raise ValueError(f"grad: shape {tuple(grad.shape)}, expected "
                             f"{tuple(self.params.shape)}")
        counts = self._counts
        everyone = active is None or bool(np.all(active))
        if everyone and self._whole and counts.min() == counts.max():
            counts += 1
            self._shared_step.fill_(float(counts[0]))
            self._kernel([self.params], [grad.contiguous()], [self.exp_avg], [self.exp_avg_sq],
                         [self._shared_step], lr)
            return
        if self._grad_rows is not None and self._grad_rows[0] is grad:
            grads = self._grad_rows[1]  # the rows of a gradient buffer stepped with before
        else:
            grads = list(grad.contiguous().unbind(0))
            if grad.is_contiguous():
                self._grad_rows = (grad, grads)
        params, exp_avgs, exp_avg_sqs = self._rows
        seeds = np.arange(len(counts)) if everyone else np.flatnonzero(active)
        if seeds.size == 0:
            return
        counts[seeds] += 1
        steps = [self._steps[s].fill_(float(counts[s])) for s in seeds]
        if not everyone:
            params, exp_avgs, exp_avg_sqs, grads = (
                [rows[s] for s in seeds] for rows in (params, exp_avgs, exp_avg_sqs, grads))
        self._kernel(params, grads, exp_avgs, exp_avg_sqs, steps, lr)

    @torch.no_grad()
    def copy_rows(self, source: BatchedAdam, rows: np.ndarray | None = None,
                  source_rows: np.ndarray | None = None) -> None:
        """Moments and step counts of ``source``'s rows ``source_rows`` into this optimizer's
        rows ``rows`` (None: all rows; same row length)."""
        for name in ("exp_avg", "exp_avg_sq"):
            values = getattr(source, name)
            if source_rows is not None:
                values = values[torch.from_numpy(source_rows)]
            target = getattr(self, name)
            if rows is None:
                target.copy_(values)
            else:
                target[torch.from_numpy(rows)] = values
        counts = source._counts if source_rows is None else source._counts[source_rows]
        if rows is None:
            self._counts[:] = counts
        else:
            self._counts[rows] = counts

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
        if steps.shape != self._counts.shape:
            raise ValueError(f"{prefix}steps: shape {steps.shape}, expected "
                             f"{self._counts.shape}")
        self._counts[:] = steps
