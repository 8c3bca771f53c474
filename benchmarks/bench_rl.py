"""Throughput of the seed-batched deep-RL cores (hebbrun.rl): PPO and SAC online loops.

For each algorithm and S in {1, 20, 100} seeds: a synthetic task with 11-dim observations and
2 continuous actions in [0, 1] (a few numpy operations per tick, the cost of the algorithm is
what is measured) drives ``act`` -> ``env_actions`` -> ``store`` -> ``update`` when due, with
one torch thread. The timed ticks follow a warm-up (PPO: one rollout and its update; SAC: the
``learning_starts`` ticks and a few updates). Configurations:

- ``ppo``: the car's PPO (conf/agent/ppo_car.yaml): n_steps 512, batch 64, 10 epochs,
  [64, 64] tanh actor and critic;
- ``sac_64``: SAC with [64, 64] networks, batch 64, one gradient step per tick;
- ``sac_256``: SAC with SB3's defaults, [256, 256] networks, batch 256, one gradient step per
  tick.

Values are seed-ticks per second (S x ticks / seconds). The targets of the whole online loop
(env included) at S = 20 are 40,000 seed-ticks/s for PPO and 10,000 for SAC; rows carry them as
``loop_target``. Prints a table and writes ``results/bench/rl.json`` (a list of rows).

Usage: ``python benchmarks/bench_rl.py [--quick] [--out PATH]``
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
from hebbrun.rng import BatchRNG  # noqa: E402

OBS_DIM, ACTION_DIM = 11, 2
SPACE = gym.spaces.Box(0.0, 1.0, (ACTION_DIM,), np.float32)
BATCHES = (1, 20, 100)
#: seed-ticks/s of the whole online loop (env included) at S = 20
LOOP_TARGETS = {"ppo": 40_000.0, "sac_64": 10_000.0, "sac_256": 10_000.0}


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
    agent = BatchedPPO(OBS_DIM, SPACE, hp, BatchRNG(keys(batch)), list(range(batch)))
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
    for _ in range(ticks):
        tick(True)
    return _row("ppo", batch, ticks, act_seconds, update_seconds)


def measure_sac(name: str, net_arch: list[int], batch_size: int, batch: int,
                ticks: int) -> dict:
    hp = SACHyperparameters(net_arch=net_arch, batch_size=batch_size, buffer_size=100_000,
                            learning_starts=batch_size)
    agent = BatchedSAC(OBS_DIM, SPACE, hp, BatchRNG(keys(batch)), list(range(batch)))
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

    for _ in range(hp.learning_starts + 3):  # warm-up: past learning_starts, a few updates
        tick(False)
    for _ in range(ticks):
        tick(True)
    return _row(name, batch, ticks, act_seconds, update_seconds)


def _row(name: str, batch: int, ticks: int, act_seconds: float, update_seconds: float) -> dict:
    total = act_seconds + update_seconds
    return {"benchmark": f"rl_{name}", "algorithm": name, "batch": batch, "ticks": ticks,
            "value": batch * ticks / total, "unit": "seed-ticks/s",
            "act_store_us_per_tick": 1e6 * act_seconds / ticks,
            "update_ms_per_tick": 1e3 * update_seconds / ticks,
            "loop_target": LOOP_TARGETS[name] if batch == 20 else None}


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; returns a process exit code."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer ticks (smoke run)")
    parser.add_argument("--out", default=str(ROOT / "results" / "bench" / "rl.json"))
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    rows = []
    for batch in BATCHES:
        rows.append(measure_ppo(batch, rollouts=1 if args.quick else 2))
    for name, arch, batch_size, ticks in (("sac_64", [64, 64], 64, {1: 400, 20: 200, 100: 50}),
                                          ("sac_256", [256, 256], 256, {1: 40, 20: 10, 100: 3})):
        for batch in BATCHES:
            n = max(2, ticks[batch] // 4) if args.quick else ticks[batch]
            rows.append(measure_sac(name, arch, batch_size, batch, n))
    print(f"seed-batched RL cores, one torch thread (torch {torch.__version__}), "
          f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    print(f"{'algorithm':<9} {'S':>4} {'ticks':>6} {'seed-ticks/s':>13} {'act+store us':>13} "
          f"{'update ms':>10} {'loop target':>12}")
    for r in rows:
        target = f"{r['loop_target']:,.0f}" if r["loop_target"] else "-"
        print(f"{r['algorithm']:<9} {r['batch']:>4} {r['ticks']:>6} {r['value']:>13,.0f} "
              f"{r['act_store_us_per_tick']:>13,.0f} {r['update_ms_per_tick']:>10.2f} "
              f"{target:>12}")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(rows, indent=2) + "\n")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
