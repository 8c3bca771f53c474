"""Throughput of the seed-batched deep RL: the learners against stable-baselines3, and the cores.

Learners (``--suite learners``): for S in {1, 20, 100}, each batched learner and its SB3
reference measured one after the other in the same process, through the learner interface,
per CPU-second (the machine may be shared): PPO online on the car (conf/agent/ppo_car.yaml vs
ppo_car_sb3.yaml; the car protocols' CarDriver and crash_count's reward on the original map,
the sim's serial kernel), SAC online on the car (sac_car vs sac_car_sb3, at the preset's
schedule of one gradient step every 4 ticks and at SB3's default of one per tick,
``sac_car_online_train_freq_1``) and PPO training on the double pendulum (ppo vs
ppo_sb3: 8 envs per seed; the batched PPO trains all seeds at once, SB3 one after the other).
The batched row carries ``ratio`` (batched / SB3) and, at S = 20, the target.

Cores (``--suite cores``, hebbrun.rl on a synthetic task):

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
from omegaconf import OmegaConf

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from hebbrun.core.rng import BatchRNG  # noqa: E402
from hebbrun.rl.ppo import BatchedPPO, PPOHyperparameters  # noqa: E402
from hebbrun.rl.sac import BatchedSAC, SACHyperparameters  # noqa: E402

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


# --------------------------------------------------------------- the learners, batched vs SB3
#: (benchmark, batched agent, SB3 agent, overrides of both agents): the conf/agent files
#: compared side by side. SAC twice: the preset's schedule (conf/agent/sac_car.yaml: one
#: gradient step every 4 ticks) and SB3's default (one per tick).
LEARNER_PAIRS = [("ppo_car_online", "ppo_car", "ppo_car_sb3", {}),
                 ("sac_car_online", "sac_car", "sac_car_sb3", {}),
                 ("sac_car_online_train_freq_1", "sac_car", "sac_car_sb3", {"train_freq": 1}),
                 ("ppo_pendulum_training", "ppo", "ppo_sb3", {})]


def _ticks(bench: str, impl: str, batch: int, quick: bool) -> tuple[int, int]:
    """(warm-up, timed) ticks per seed of a learner benchmark (training: timed env steps per
    seed). PPO's timed ticks hold whole rollouts and their updates; SB3's sequential loops get
    fewer at large S (their cost per seed does not depend on S)."""
    if bench == "ppo_car_online":
        if quick:
            return 8, 64
        return (16, 1024) if impl == "batched" or batch == 1 else (16, 520)
    if bench.startswith("sac_car_online"):
        warmup = 112  # past learning_starts (100): training is on in every timed tick
        timed = {"batched": {1: 400, 20: 200, 100: 100}, "sb3": {1: 100, 20: 32, 100: 12}}
        by_batch = timed[impl]
        n = by_batch.get(batch, by_batch[min(by_batch, key=lambda b: abs(b - batch))])
        if not bench.endswith("train_freq_1"):
            n *= 2  # fewer gradient steps per tick: more ticks for the same timing accuracy
        return warmup, 4 * max(1, n // (32 if quick else 4))  # whole trainings (train_freq 4)
    return 0, 2048 if quick else 4096  # pendulum: one or two rollouts of 8 x 256 steps


def _learner(agent: str, env_cfg: dict, batch: int, walls=None, overrides=None):
    from hebbrun.core.config import validate_node
    from hebbrun.core.declarations import env_declaration
    from hebbrun.engine.assembly import build_learner
    from hebbrun.engine.cli import compose_group

    node = compose_group("agent", agent)
    for key, value in (overrides or {}).items():
        node[key] = value
    agent_cfg = validate_node("agent", node)
    none = validate_node("modulation", OmegaConf.create({"name": "none"}))
    env = env_declaration(OmegaConf.create(env_cfg))
    if walls is not None:
        env = env.with_data(walls=walls)
    return env, build_learner(agent_cfg, none, env, batch, BatchRNG(keys(batch)))


def measure_car(bench: str, agent: str, impl: str, batch: int, quick: bool,
                overrides=None) -> dict:
    """Seed-ticks/s of a learner online on the car (the car protocols' CarDriver, the
    protocol reward of crash_count, learning on, the original map). The sim runs its serial
    kernel: per CPU-second, the prange kernel (``env.parallel``, both cores from 16 cars on)
    also counts the second core's time and its hand-offs (about twice the CPU per car-tick on
    a loaded 2-core machine), which is not the learner's cost."""
    import warnings

    from hebbrun.envs.car_track import CarTrackSim
    from hebbrun.envs.tracks import load_track
    from hebbrun.protocols.car_session import CarDriver, CarReward, CarRewardConfig

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the reference map's zero-length walls
        track = load_track("raahn")
    sim = CarTrackSim(track, batch, 1, parallel=False)
    _, learner = _learner(agent, {"name": "car_track", "controls": 1}, batch, track.walls,
                          overrides)
    reward = CarReward(CarRewardConfig(crash_penalty=100.0, blocked_penalty=7.0), None, batch)
    driver = CarDriver(sim, learner, reward)
    learning = np.ones(batch, dtype=bool)
    warmup, ticks = _ticks(bench, impl, batch, quick)
    for _ in range(warmup):
        driver.tick(learning)
    wall, cpu = time.perf_counter(), time.process_time()
    for _ in range(ticks):
        driver.tick(learning)
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    return _learner_row(bench, agent, impl, batch, ticks, wall, cpu, "seed-ticks/s")


def measure_pendulum(bench: str, agent: str, impl: str, batch: int, quick: bool,
                     overrides=None) -> dict:
    """Training steps/s summed over the seeds on the double pendulum (conf/agent/ppo*.yaml:
    8 envs per seed, 256 steps per env and rollout): the batched PPO trains all seeds at once
    (``train_batch``), SB3's one seed after the other (``train``)."""
    env, learner = _learner(agent, {"name": "double_pendulum", "theta0": 0.05, "phi0": 0.05},
                            batch, overrides=overrides)
    _, steps = _ticks(bench, impl, batch, quick)
    seeds = [1000 + b for b in range(batch)]
    wall, cpu = time.perf_counter(), time.process_time()
    if impl == "batched":
        learner.train_batch(env.make_vector_env, seeds, steps)
    else:
        for b in range(batch):
            learner.train(b, env.make_env, seeds[b], steps)
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    return _learner_row(bench, agent, impl, batch, steps, wall, cpu, "steps/s")


def _learner_row(bench: str, agent: str, impl: str, batch: int, ticks: int, wall: float,
                 cpu: float, unit: str) -> dict:
    return {"benchmark": f"{bench}_{impl}", "suite": "learners", "agent": agent, "impl": impl,
            "batch": batch, "ticks": ticks, "value": batch * ticks / cpu,
            "wall_value": batch * ticks / wall, "unit": f"{unit} per CPU-second",
            "load_average": os.getloadavg()[0]}


#: targets at S = 20 (seed-ticks/s; pendulum: steps/s summed over >= 8 seeds)
LEARNER_TARGETS = {"ppo_car_online": 40_000.0, "sac_car_online": 10_000.0,
                   "sac_car_online_train_freq_1": 10_000.0, "ppo_pendulum_training": 50_000.0}


def run_learners(batches: list[int], quick: bool, only: list[str]) -> list[dict]:
    """Every learner pair at every S, batched and SB3 in the same process, with their ratio
    (batched / SB3, by CPU time) on the batched row."""
    rows = []
    for bench, batched, sb3, overrides in LEARNER_PAIRS:
        if only and bench not in only:
            continue
        measure = measure_pendulum if bench == "ppo_pendulum_training" else measure_car
        # an untimed smoke run first: numba compiles its kernels (GAE, the batched pendulum)
        # on first use, which must not land in the first timed row (S = 1 read 2-5x low)
        for agent, impl in ((batched, "batched"), (sb3, "sb3")):
            measure(bench, agent, impl, 1, True, overrides)
        for batch in batches:
            pair = [measure(bench, agent, impl, batch, quick, overrides)
                    for agent, impl in ((batched, "batched"), (sb3, "sb3"))]
            pair[0]["ratio"] = pair[0]["value"] / pair[1]["value"]
            pair[0]["target"] = LEARNER_TARGETS[bench] if batch == 20 else None
            rows.extend(pair)
            print(f"{bench:<22} S={batch:<4} batched {pair[0]['value']:>10,.0f}  sb3 "
                  f"{pair[1]['value']:>8,.0f}  ratio {pair[0]['ratio']:>6.1f}  "
                  f"{pair[0]['unit']}", flush=True)
    return rows


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; returns a process exit code."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer ticks (smoke run)")
    parser.add_argument("--repeat", type=int, default=1, help="runs per configuration")
    parser.add_argument("--only", default="ppo,sac_64,sac_64_tf4,sac_256",
                        help="comma-separated configurations of the cores")
    parser.add_argument("--suite", default="learners,cores",
                        help="learners (batched vs SB3 through the learner interface, on the "
                             "car and the pendulum) and/or cores (hebbrun.rl on a synthetic "
                             "task)")
    parser.add_argument("--learners", default="",
                        help="comma-separated learner benchmarks (default: all of "
                             + ", ".join(bench for bench, *_ in LEARNER_PAIRS) + ")")
    parser.add_argument("--batches", default=",".join(str(b) for b in BATCHES))
    parser.add_argument("--action-dim", type=int, default=ACTION_DIM)
    parser.add_argument("--out", default=str(ROOT / "results" / "bench" / "rl.json"))
    args = parser.parse_args(argv)
    globals()["ACTION_DIM"] = args.action_dim
    torch.set_num_threads(1)
    batches = [int(b) for b in args.batches.split(",")]
    suites = args.suite.split(",")
    rows = []
    if "learners" in suites:
        print("learners online on the car / training on the pendulum, batched vs "
              "stable-baselines3, per CPU-second (one torch thread)", flush=True)
        rows += run_learners(batches, args.quick, [b for b in args.learners.split(",") if b])
    cores = [] if "cores" not in suites else args.only.split(",")
    for name in cores:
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
        if r.get("suite") == "learners":
            continue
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
