"""Double pendulum throughput: env steps/s (single gymnasium env, its native vector env) per
integration setting, and PPO training steps/s (tuned preset and thesis preset, 1 thread).

    .venv/bin/python benchmarks/bench_pendulum.py [--quick]

Prints a table and writes results/bench/pendulum.json (rows {"benchmark", "batch",
"value", "unit"}). Measurements only, never asserted.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "results" / "bench" / "pendulum.json"


def single_env_rate(substeps: int, steps: int) -> float:
    from hebbrun.envs.double_pendulum import DoublePendulumCartEnv

    env = DoublePendulumCartEnv(substeps=substeps, theta0=0.05, phi0=0.05)
    env.reset(seed=0)
    env.step(0)  # untimed warm-up, as in batch_rate
    env.reset(seed=0)
    start = time.perf_counter()
    for i in range(steps):
        _, _, terminated, truncated, _ = env.step(i % 2)
        if terminated or truncated:
            env.reset()
    return steps / (time.perf_counter() - start)


def batch_rate(batch_size: int, substeps: int, steps: int) -> float:
    from hebbrun.envs.double_pendulum import DoublePendulumVectorEnv

    batch = DoublePendulumVectorEnv(batch_size, substeps=substeps, theta0=0.05, phi0=0.05,
                                    autoreset_mode="SameStep")
    batch.reset(seed=0)
    actions = np.arange(batch_size) % 2
    batch.step(actions)  # untimed: the first step loads or compiles the numba kernel
    start = time.perf_counter()
    for _ in range(steps):
        batch.step(actions)
    return steps * batch_size / (time.perf_counter() - start)


def ppo_rate(preset: str, steps: int) -> float:
    from hebbrun.agents.ppo_sb3 import PPOTrainer
    from hebbrun.core.config import validate_node
    from hebbrun.core.declarations import env_declaration
    from hebbrun.engine.cli import compose_group

    cfg = validate_node("agent", compose_group("agent", preset))
    env = env_declaration({"name": "double_pendulum", "theta0": 0.05, "phi0": 0.05})
    trainer = PPOTrainer(env.make_env, cfg, 0, vector_factory=env.make_vector_env)
    start = time.perf_counter()
    trainer.learn(steps)
    return trainer.steps / (time.perf_counter() - start)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer steps")
    args = parser.parse_args()
    scale = 0.1 if args.quick else 1.0
    rows = []
    for substeps in (1, 2, 4):
        rows.append({"benchmark": f"env step, single (rk4 x{substeps})", "batch": 1,
                     "value": single_env_rate(substeps, int(50_000 * scale)), "unit": "steps/s"})
    for batch_size in (2, 8, 100):
        rows.append({"benchmark": "env step, vector env (rk4 x4)", "batch": batch_size,
                     "value": batch_rate(batch_size, 4, int(5_000 * scale)), "unit": "steps/s"})
    rows.append({"benchmark": "PPO training, tuned preset (ppo_sb3)", "batch": 8,
                 "value": ppo_rate("ppo_sb3", int(100_000 * scale)), "unit": "steps/s"})
    rows.append({"benchmark": "PPO training, thesis preset (ppo_seed)", "batch": 1,
                 "value": ppo_rate("ppo_seed", int(10_000 * scale)), "unit": "steps/s"})
    width = max(len(r["benchmark"]) for r in rows)
    print(f"{'benchmark':<{width}}  {'batch':>5}  {'steps/s':>10}")
    for r in rows:
        print(f"{r['benchmark']:<{width}}  {r['batch']:>5}  {r['value']:>10,.0f}")
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps(rows, indent=1) + "\n")
    print(f"wrote {OUT.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
