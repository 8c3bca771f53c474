"""Throughput of the seed-batched deep-RL cores (hebbrun.rl): PPO and SAC online loops.

For each algorithm and S in {1, 20, 100} seeds: a synthetic task with 11-dim observations and
``--action-dim`` continuous actions in [0, 1] (default 1, the car's steering; a few numpy
operations per tick, the cost of the algorithm is what is measured) drives ``act`` ->
``env_actions`` -> ``store`` -> ``update`` when due, with one torch thread. The timed ticks
follow a warm-up (PPO: one rollout and its update; SAC: the ``learning_starts`` ticks and a few
updates). Configurations:

- ``ppo``: the car's PPO (conf/agent/ppo_car.yaml): n_steps 512, batch 64, 10 epochs,
  [64, 64] tanh actor and critic;
- ``sac_64``: SAC with [64, 64] networks, batch 64, SB3's schedule (train_freq 1,
  gradient_steps 1: one gradient step per tick);
- ``sac_64_tf4``: the same with train_freq 4, gradient_steps 1 (one gradient step every 4
  ticks, a practical setting);
- ``sac_256``: SAC with SB3's defaults, [256, 256] networks, batch 256, one gradient step per
  tick.

Values are seed-ticks per second (S x ticks / seconds), by wall clock (``value``) and by the
process's CPU time (``cpu_value``: what the loop costs on a core of its own; on a shared machine
the wall clock also counts the time other processes hold the core). With ``--repeat R`` each
configuration runs R times and the rows give the median with the range and the load average
(``os.getloadavg``) at each run. The targets of the whole online loop (env included) at S = 20
are 40,000 seed-ticks/s for PPO and 10,000 for SAC; rows carry them as ``loop_target``. Prints a
table and writes ``results/bench/rl.json`` (a list of rows).

Usage: ``python benchmarks/bench_rl.py [--quick] [--repeat R] [--only NAME,...]
[--batches 1,20,100] [--action-dim A] [--out PATH]``
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from hebbrun.rl.ppo import BatchedPPO, PPOHyperparameters  # noqa: E402
from hebbrun.rl.sac import BatchedSAC, SACHyperparameters  # noqa: E402
from hebbrun.core.rng import BatchRNG  # noqa: E402

OBS_DIM = 11
ACTION_DIM = 1  # the car's steering; --action-dim changes it
BATCHES = (1, 20, 100)
#: seed-ticks/s of the whole online loop (env included) at S = 20
LOOP_TARGETS = {"ppo": 40_000.0, "sac_64": 10_000.0, "sac_64_tf4": 10_000.0,
                "sac_256": 10_000.0}
#: SAC configurations: name -> (net_arch, batch_size, train_freq, timed ticks by S)
SAC_CONFIGS = {
    "sac_64": ([64, 64], 64, 1, {1: 400, 20: 200, 100: 50}),
    "sac_64_tf4": ([64, 64], 64, 4, {1: 800, 20: 400, 100: 200}),
    "sac_256": ([256, 256], 256, 1, {1: 40, 20: 10, 100: 3}),
}


def space() -> gym.spaces.Box:
    return gym.spaces.Box(0.0, 1.0, (ACTION_DIM,), np.float32)


class SyntheticTask:
    """S independent noisy linear systems: obs' = 0.95 obs + 0.1 [a, 0...] + noise, reward
    -|obs|^2, episodes truncated every 500 ticks."""

    def __init__(self, batch: int) -> None:
        self.rng = np.random.default_rng(0)
        self.obs = self.rng.normal(size=(batch, 1, OBS_DIM)).astype(np.float32)
        self.t = 0

    def step(self, actions: np.ndarray):
        push = np.zeros_like(self.obs)
        push[..., :ACTION_DIM] = actions
        terminal = (0.95 * self.obs + 0.1 * push
                    + 0.1 * self.rng.standard_normal(self.obs.shape, np.float32))
        rewards = -(terminal ** 2).sum(-1)
        self.t += 1
        truncated = np.full(rewards.shape, self.t % 500 == 0)
        self.obs = terminal
        return self.obs, rewards, truncated, terminal


def keys(batch: int) -> np.ndarray:
    return np.arange(1, batch + 1, dtype=np.uint64) * np.uint64(104729)


def measure_ppo(batch: int, rollouts: int) -> dict:
    hp = PPOHyperparameters(n_steps=512, batch_size=64, n_epochs=10, learning_rate=3e-4,
                            log_std_init=-1.0)
    agent = BatchedPPO(OBS_DIM, space(), hp, BatchRNG(keys(batch)), list(range(batch)))
    task = SyntheticTask(batch)
    starts = np.ones((batch, 1), dtype=bool)
    act_seconds = update_seconds = 0.0

    def tick(timed: bool) -> None:
        nonlocal starts, act_seconds, update_seconds
        begin = time.perf_counter()
        obs = task.obs
        actions, values, log_probs = agent.act(obs)
        next_obs, rewards, truncated, terminal = task.step(agent.env_actions(actions))
        agent.store(obs, actions, rewards, starts, values, log_probs, truncated, terminal)
        starts = truncated
        middle = time.perf_counter()
        if agent.rollout_full:
            agent.update(next_obs, starts)
        if timed:
            act_seconds += middle - begin
            update_seconds += time.perf_counter() - middle

    for _ in range(hp.n_steps):  # warm-up: one rollout and its update
        tick(False)
    ticks = rollouts * hp.n_steps
    cpu = time.process_time()
    for _ in range(ticks):
        tick(True)
    return _row("ppo", batch, ticks, act_seconds, update_seconds, time.process_time() - cpu)


def measure_sac(name: str, net_arch: list[int], batch_size: int, train_freq: int, batch: int,
                ticks: int) -> dict:
    hp = SACHyperparameters(net_arch=net_arch, batch_size=batch_size, buffer_size=100_000,
                            learning_starts=batch_size, train_freq=train_freq)
    agent = BatchedSAC(OBS_DIM, space(), hp, BatchRNG(keys(batch)), list(range(batch)))
    task = SyntheticTask(batch)
    terminated = np.zeros((batch, 1), dtype=bool)
    act_seconds = update_seconds = 0.0

    def tick(timed: bool) -> None:
        nonlocal act_seconds, update_seconds
        begin = time.perf_counter()
        obs = task.obs
        actions = agent.act(obs)
        _, rewards, _, terminal = task.step(agent.env_actions(actions))
        agent.store(obs, actions, rewards, terminal, terminated)
        middle = time.perf_counter()
        if agent.update_due:
            agent.update()
        if timed:
            act_seconds += middle - begin
            update_seconds += time.perf_counter() - middle

    for _ in range(hp.learning_starts + 3 * train_freq):  # warm-up: a few updates
        tick(False)
    cpu = time.process_time()
    for _ in range(ticks):
        tick(True)
    return _row(name, batch, ticks, act_seconds, update_seconds, time.process_time() - cpu)


def _row(name: str, batch: int, ticks: int, act_seconds: float, update_seconds: float,
         cpu_seconds: float) -> dict:
    total = act_seconds + update_seconds
    return {"benchmark": f"rl_{name}", "algorithm": name, "batch": batch, "ticks": ticks,
            "action_dim": ACTION_DIM,
            "value": batch * ticks / total, "unit": "seed-ticks/s",
            "cpu_value": batch * ticks / cpu_seconds,
            "act_store_us_per_tick": 1e6 * act_seconds / ticks,
            "update_ms_per_tick": 1e3 * update_seconds / ticks,
            "load_average": os.getloadavg()[0],
            "loop_target": LOOP_TARGETS[name] if batch == 20 else None}


def _summary(runs: list[dict]) -> dict:
    """The median run of repetitions (by wall-clock value), with the ranges and loads."""
    runs = sorted(runs, key=lambda r: r["value"])
    row = dict(runs[len(runs) // 2])
    row["repeats"] = len(runs)
    row["value_range"] = [runs[0]["value"], runs[-1]["value"]]
    cpu = sorted(r["cpu_value"] for r in runs)
    row["cpu_value"] = cpu[len(cpu) // 2]
    row["cpu_value_range"] = [cpu[0], cpu[-1]]
    row["load_averages"] = [r["load_average"] for r in runs]
    return row


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; returns a process exit code."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer ticks (smoke run)")
    parser.add_argument("--repeat", type=int, default=1, help="runs per configuration")
    parser.add_argument("--only", default="ppo,sac_64,sac_64_tf4,sac_256",
                        help="comma-separated configurations")
    parser.add_argument("--batches", default=",".join(str(b) for b in BATCHES))
    parser.add_argument("--action-dim", type=int, default=ACTION_DIM)
    parser.add_argument("--out", default=str(ROOT / "results" / "bench" / "rl.json"))
    args = parser.parse_args(argv)
    globals()["ACTION_DIM"] = args.action_dim
    torch.set_num_threads(1)
    batches = [int(b) for b in args.batches.split(",")]
    rows = []
    for name in args.only.split(","):
        for batch in batches:
            runs = []
            for _ in range(args.repeat):
                if name == "ppo":
                    runs.append(measure_ppo(batch, rollouts=1 if args.quick else 2))
                else:
                    arch, batch_size, train_freq, ticks = SAC_CONFIGS[name]
                    n = max(2, ticks[batch] // 4) if args.quick else ticks[batch]
                    runs.append(measure_sac(name, arch, batch_size, train_freq, batch, n))
            rows.append(_summary(runs))
    print(f"seed-batched RL cores, one torch thread (torch {torch.__version__}), "
          f"{args.action_dim} action(s), load average {os.getloadavg()[0]:.2f} on "
          f"{os.cpu_count()} cores; medians of {args.repeat} run(s) [range]")
    print(f"{'algorithm':<10} {'S':>4} {'ticks':>6} {'seed-ticks/s (wall)':>26} "
          f"{'per CPU-second':>24} {'act+store us':>13} {'update ms':>10} {'loads':>16} "
          f"{'target':>7}")
    for r in rows:
        target = f"{r['loop_target']:,.0f}" if r["loop_target"] else "-"
        low, high = r["value_range"]
        cpu_low, cpu_high = r["cpu_value_range"]
        loads = "/".join(f"{load:.1f}" for load in r["load_averages"])
        print(f"{r['algorithm']:<10} {r['batch']:>4} {r['ticks']:>6} "
              f"{r['value']:>9,.0f} [{low:>6,.0f}-{high:>6,.0f}] "
              f"{r['cpu_value']:>9,.0f} [{cpu_low:>6,.0f}-{cpu_high:>6,.0f}] "
              f"{r['act_store_us_per_tick']:>13,.0f} {r['update_ms_per_tick']:>10.2f} "
              f"{loads:>16} {target:>7}")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(rows, indent=2) + "\n")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
