"""The arithmetic floor of the seed-batched RL updates: how fast a learner could be at best.

For each throughput target of the batched deep RL (``benchmarks/bench_rl.py``), this times the
network passes of its update with the learner's own shapes and kernels
(:class:`~hebbrun.rl.batched_nets.BackpropMLP`), float32, one torch thread: per layer the
forward ``baddbmm`` and tanh, the backward's tanh derivative, weight-gradient product, bias
sum and input-gradient product (the first layer's only where the loss needs it: SAC's actor
loss through the critics' action input). Nothing else is counted: no
loss, no gradient clipping, no Adam, no rollout or replay bookkeeping, no acting, no
environment. So the value is an upper bound on the whole online loop's seed-ticks per
CPU-second (pendulum: env steps per CPU-second summed over the seeds), at S seeds:

- PPO (on-policy): every collected sample is trained on ``n_epochs`` times in minibatches of
  ``batch_size``, so a tick costs ``n_epochs / batch_size`` minibatch steps of all S seeds,
  each the actor and the critic forward and backward, fused as the learner fuses them (one
  MLP over 2S rows, the critic's one output padded to the actor's outputs:
  ``hebbrun/rl/actor_critic.py``); floor = ``S * batch_size / (n_epochs * t_step)``;
- SAC (off-policy): ``gradient_steps`` per ``train_freq`` ticks, a step being the actor at
  the observations and the next observations, the target critics at the next, the critics
  forward and backward, the critics at the actor's actions (input gradient only) and the
  actor backward, the twin critics of all seeds one MLP over 2S rows as in the learner
  (``hebbrun/rl/sac.py``); floor = ``S * train_freq / (gradient_steps * t_step)``.

Shapes are those of the benchmarked learners: ``ppo_car_online`` conf/agent/ppo_car.yaml
(11 inputs, [64, 64] tanh actor with one output and critic, batch 64, 10 epochs);
``sac_car_online`` conf/agent/sac_car.yaml ([64, 64] ReLU, batch 64, one step per 4 ticks),
``sac_car_online_train_freq_1`` (one per tick) and ``sac_car_tuned_online``
conf/agent/sac_car_tuned.yaml (versus_car's SAC arm: [256, 256], batch 256, one step per tick;
no throughput target was set for it, its floor bounds the preset's wall time);
``ppo_pendulum_training`` conf/agent/ppo.yaml
(6 inputs, two logits, batch 256, 10 epochs). A row whose floor lies below its target says
that no implementation of this algorithm at these settings with torch's batched products on
this CPU reaches the target: only fewer epochs or gradient steps, smaller batches of work or
another kernel would.

Usage: ``python benchmarks/bench_rl_floor.py [--quick] [--batches 1,20,100] [--out PATH]``
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import torch

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from hebbrun.rl.batched_nets import BackpropMLP  # noqa: E402

BATCHES = (1, 20, 100)
#: the learner benchmarks' targets at S = 20 (benchmarks/bench_rl.py)
TARGETS = {"ppo_car_online": 40_000.0, "sac_car_online": 10_000.0,
           "sac_car_online_train_freq_1": 10_000.0, "ppo_pendulum_training": 50_000.0,
           "sac_car_tuned_online": None}


class Passes:
    """S MLPs' forward and backward passes over b samples each, with hebbrun's own kernels
    (:class:`~hebbrun.rl.batched_nets.BackpropMLP`: preallocated buffers, at least two
    matrices per product, the one-output layer's cheaper products)."""

    def __init__(self, n_seeds: int, samples: int, sizes: list[int],
                 activation: str = "tanh") -> None:
        weights = [torch.randn(n_seeds, n_in, n_out) * 0.1
                   for n_in, n_out in zip(sizes[:-1], sizes[1:], strict=True)]
        biases = [torch.zeros(n_seeds, n_out) for n_out in sizes[1:]]
        self.net = BackpropMLP(weights, biases, activation)
        self.x = torch.rand(n_seeds, samples, sizes[0])
        self.grad_out = torch.randn(n_seeds, samples, sizes[-1])

    def forward(self) -> None:
        """The training forward pass (keeps what backward needs)."""
        self.net.forward(self.x)

    def backward(self, weight_grads: bool = True, input_grad: bool = False) -> None:
        """Weight and bias gradients and/or the input gradient of the last forward."""
        self.net.backward(self.grad_out, weight_grads=weight_grads, input_grad=input_grad)


@dataclass(frozen=True)
class Floor:
    """One learner benchmark's update: its networks and how often it steps per tick."""

    name: str
    step: Callable[[int], Callable[[], None]]  # S -> one update step of all S seeds
    ticks_per_step: float  # ticks (pendulum: env steps per seed) one step pays for


def ppo_step(n_inputs: int, n_actions: int, batch: int) -> Callable[[int], Callable[[], None]]:
    def make(S: int) -> Callable[[], None]:
        actor_critic = Passes(2 * S, batch, [n_inputs, 64, 64, n_actions])  # rows 2s, 2s + 1

        def step() -> None:
            actor_critic.forward()
            actor_critic.backward()
        return step
    return make


def sac_step(n_inputs: int, n_actions: int, batch: int,
             hidden: tuple[int, ...] = (64, 64)) -> Callable[[int], Callable[[], None]]:
    def make(S: int) -> Callable[[], None]:
        # SAC's networks are ReLU MLPs (SB3's default, conf/agent/sac_car.yaml)
        actor = Passes(S, batch, [n_inputs, *hidden, 2 * n_actions], "relu")  # mean, log-std
        critics = Passes(2 * S, batch, [n_inputs + n_actions, *hidden, 1], "relu")  # twin

        def step() -> None:
            actor.forward()  # at the next observations, for the targets
            critics.forward()  # the target critics
            critics.forward()  # the critics' loss
            critics.backward()
            actor.forward()  # at the observations, for the actor's loss
            critics.forward()  # through the critics to the action
            critics.backward(weight_grads=False, input_grad=True)
            actor.backward()
        return step
    return make


FLOORS = [
    Floor("ppo_car_online", ppo_step(11, 1, 64), ticks_per_step=64 / 10),
    Floor("sac_car_online", sac_step(11, 1, 64), ticks_per_step=4.0),
    Floor("sac_car_online_train_freq_1", sac_step(11, 1, 64), ticks_per_step=1.0),
    # versus_car's SAC arm (conf/agent/sac_car_tuned.yaml): SB3's sizes, a step every tick
    Floor("sac_car_tuned_online", sac_step(11, 1, 256, (256, 256)), ticks_per_step=1.0),
    Floor("ppo_pendulum_training", ppo_step(6, 2, 256), ticks_per_step=256 / 10),
]


def seconds_per_call(call: Callable[[], None], min_seconds: float) -> float:
    """CPU seconds per call, after a warm-up, over at least ``min_seconds``."""
    for _ in range(5):
        call()
    calls, start = 0, time.process_time()
    while True:
        for _ in range(10):
            call()
        calls += 10
        elapsed = time.process_time() - start
        if elapsed >= min_seconds:
            return elapsed / calls


def main(argv: list[str] | None = None) -> int:
    """Measure every floor at every S; returns a process exit code."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="shorter timings (smoke run)")
    parser.add_argument("--batches", default=",".join(str(b) for b in BATCHES))
    parser.add_argument("--out", default=str(ROOT / "results" / "bench" / "rl_floor.json"))
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    rows = []
    print("the update's arithmetic alone: an upper bound on the online loop, per CPU-second "
          "(one torch thread)", flush=True)
    for floor in FLOORS:
        for S in (int(b) for b in args.batches.split(",")):
            seconds = seconds_per_call(floor.step(S), 0.05 if args.quick else 0.5)
            value = S * floor.ticks_per_step / seconds
            target = TARGETS[floor.name] if S == 20 else None  # None: no target was set
            rows.append({"benchmark": f"floor_{floor.name}", "batch": S, "value": value,
                         "unit": "seed-ticks/s per CPU-second, upper bound",
                         "step_ms": seconds * 1e3, "target": target,
                         "load_average": os.getloadavg()[0]})
            verdict = "" if target is None else (
                f"  target {target:,.0f}: " + ("reachable" if value > target else
                                               "beyond the floor"))
            print(f"{floor.name:<28} S={S:<4} step {seconds * 1e3:8.3f} ms  floor "
                  f"{value:>10,.0f}{verdict}", flush=True)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(rows, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
