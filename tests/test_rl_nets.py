"""The hand-written batched MLP (hebbrun.rl.batched_nets.BackpropMLP): autograd's gradients,
and bits of a row that do not depend on how many rows share its batch."""

from __future__ import annotations

import pytest
import torch

from hebbrun.rl.actor_critic import ActorCritic
from hebbrun.rl.batched_nets import (
    ADAM_ALIGN,
    BackpropMLP,
    ParameterBank,
    batched_linear,
    mlp_shapes,
)

pytestmark = pytest.mark.usefixtures("one_torch_thread")


def random_mlp(rows: int, sizes: list[int], activation: str, activate_output: bool,
               seed: int = 0, align: int = 1) -> tuple[BackpropMLP, ParameterBank]:
    bank = ParameterBank(rows, mlp_shapes("net", sizes), align=align)
    generator = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        bank.flat.copy_(0.5 * torch.randn(bank.flat.shape, generator=generator))
    n = len(sizes) - 1
    net = BackpropMLP([bank[f"net.{i}.weight"] for i in range(n)],
                      [bank[f"net.{i}.bias"] for i in range(n)], activation, activate_output)
    return net, bank


def autograd_reference(bank: ParameterBank, n_layers: int, x: torch.Tensor, d_out: torch.Tensor,
                       activation: str, activate_output: bool):
    params = [bank[f"net.{i}.{kind}"].detach().clone().requires_grad_(True)
              for i in range(n_layers) for kind in ("weight", "bias")]
    x = x.clone().requires_grad_(True)
    h = x
    for i in range(n_layers):
        h = batched_linear(h, params[2 * i], params[2 * i + 1])
        if i < n_layers - 1 or activate_output:
            h = torch.tanh(h) if activation == "tanh" else torch.relu(h)
    grads = torch.autograd.grad((h * d_out).sum(), [*params, x])
    return h.detach(), grads


@pytest.mark.parametrize("rows", [1, 3])
@pytest.mark.parametrize("activation, activate_output", [("tanh", False), ("relu", True),
                                                        ("tanh", True)])
def test_backward_equals_autograd(rows, activation, activate_output):
    sizes = [5, 16, 8, 2]
    net, bank = random_mlp(rows, sizes, activation, activate_output)
    generator = torch.Generator().manual_seed(1)
    x = torch.randn(rows, 12, 5, generator=generator)
    d_out = torch.randn(rows, 12, 2, generator=generator)
    out = net.forward(x)
    d_x = net.backward(d_out, input_grad=True)
    reference, grads = autograd_reference(bank, 3, x, d_out, activation, activate_output)
    torch.testing.assert_close(out, reference, rtol=1e-6, atol=1e-6)
    ours = []
    for weight, bias in zip(net.weight_grads, net.bias_grads):
        ours += [weight[:rows], bias]
    for a, b in zip([*ours, d_x], grads):
        torch.testing.assert_close(a, b, rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("sizes, n", [([11, 64, 64, 1], 64), ([11, 64, 64, 2], 1),
                                      ([13, 32, 1], 12), ([1, 16, 3], 7), ([3, 1, 4], 5),
                                      ([4, 16, 16, 1], 1)])
@pytest.mark.parametrize("activation", ["tanh", "relu"])
def test_row_bits_do_not_depend_on_rows(sizes, n, activation):
    """Forward, parameter and input gradients of row r: the same bits alone (R = 1), among
    2 and among 7 rows, for banks whose rows are aligned as every learner's bank is
    (ADAM_ALIGN floats; test_every_learner_network_has_aligned_rows). With unaligned rows a
    CPU's BLAS may sum a one-sample product in an order that depends on the matrix's address
    (seen on an AMD EPYC at n = 1: 21-30 differing pieces), and a row's bits on its place."""
    generator = torch.Generator().manual_seed(sum(sizes) + n)
    full_x = torch.randn(7, n, sizes[0], generator=generator)
    full_d = torch.randn(7, n, sizes[-1], generator=generator)
    _, full_bank = random_mlp(7, sizes, activation, False, seed=3, align=ADAM_ALIGN)

    def run(rows: slice):
        count = len(range(7)[rows])
        net, bank = random_mlp(count, sizes, activation, False, align=ADAM_ALIGN)
        with torch.no_grad():
            bank.flat.copy_(full_bank.flat[rows])
        out = net.forward(full_x[rows].clone()).clone()
        d_x = net.backward(full_d[rows].clone(), input_grad=True).clone()
        return [out, d_x, *[piece.clone() for piece in net.grad_pieces()]]

    everything = run(slice(0, 7))
    for r in (0, 3, 6):
        for rows in (slice(r, r + 1), slice(min(r, 5), min(r, 5) + 2)):
            part = run(rows)
            for a, b in zip(everything, part):
                assert torch.equal(a[r], b[r - rows.start])


def _networks(learner) -> list[BackpropMLP]:
    return [value for value in vars(learner).values() if isinstance(value, BackpropMLP)]


@pytest.mark.parametrize("pi, vf", [([64, 64], [64, 64]), ([64, 64], [32])])
def test_every_learner_network_has_aligned_rows(pi, vf):
    """The learners' networks (PPO's actor and critic, fused or not; SAC's actor, critics and
    target critics) read their parameters from rows a multiple of 4 floats (16 bytes) apart:
    then every matrix sits at the same address modulo 16 in every row and at every number of
    rows (torch allocates at 64 bytes), the condition under which a row's bits do not depend
    on its batch-mates (test_row_bits_do_not_depend_on_rows)."""
    import gymnasium as gym
    import numpy as np

    from hebbrun.core.rng import BatchRNG
    from hebbrun.rl.sac import BatchedSAC, SACHyperparameters

    space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)
    sac = BatchedSAC(11, space, SACHyperparameters(), BatchRNG(np.arange(6, dtype=np.uint64)
                                                              .reshape(3, 2)), [0, 1, 2])
    networks = _networks(ActorCritic(3, 11, 2, pi, vf, "tanh", False)) + _networks(sac)
    assert len(networks) >= 4
    for net in networks:
        for weight in net._weights + net._biases:
            assert weight.stride(0) % 4 == 0
