"""Full-tick throughput of the Hebbian car learners (sense, act, modulate, train).

For each agent (hebbian and raahn with wall_avoidance on controls=1, global_reward with the
global-reward modulation on controls=2) and B in {1, 200}: a learner drives a
CarTrackSim through the car protocols' CarDriver (act, sim step, observe), learning on.
The timed ticks follow a warm-up long enough to fill the novelty buffer (500 ticks), so the
buffer runs in its steady state (offers against a full buffer, replacements). Runs on the
original RAAHN map (built-in ``raahn``).
Prints a table and writes ``results/bench/learners.json`` (a list of rows).

Usage: ``python benchmarks/bench_learners.py [--quick] [--track SPEC] [--out PATH]``
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
import warnings
from pathlib import Path

import numba
import numpy as np
from omegaconf import OmegaConf

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from hebbrun.core.config import validate_node  # noqa: E402
from hebbrun.core.declarations import env_declaration  # noqa: E402
from hebbrun.core.rng import BatchRNG  # noqa: E402
from hebbrun.engine.assembly import build_learner  # noqa: E402
from hebbrun.envs.car_track import CarTrackSim  # noqa: E402
from hebbrun.envs.tracks import load_track  # noqa: E402
from hebbrun.protocols.car_session import CarDriver  # noqa: E402

AGENTS = [("hebbian", "wall_avoidance", 1), ("raahn", "wall_avoidance", 1),
          ("global_reward", "global_reward", 2)]
#: seed-ticks/s targets at B=200 on the 2-core reference machine
TARGETS = {("hebbian", 200): 150_000.0, ("raahn", 200): 50_000.0}


#: agent config overrides applied to every benchmarked agent (--agent-option)
AGENT_OPTIONS: dict = {}


def measure(track, agent: str, modulation: str, controls: int, batch: int, warmup: int,
            ticks: int, repeats: int) -> dict:
    """Best-of-``repeats`` seed-ticks/s of ``ticks`` full learner ticks after ``warmup``."""
    agent_cfg = validate_node("agent", OmegaConf.create({"name": agent, **AGENT_OPTIONS}))
    mod_cfg = validate_node("modulation", OmegaConf.create({"name": modulation}))
    keys = np.arange(1, batch + 1, dtype=np.uint64) * np.uint64(104729)
    sim = CarTrackSim(track, batch, controls)
    env = env_declaration(OmegaConf.create({"name": "car_track", "controls": controls}))
    driver = CarDriver(sim, build_learner(agent_cfg, mod_cfg, env.with_data(walls=track.walls),
                                          batch, BatchRNG(keys)))
    learning = np.ones(batch, dtype=bool)
    for _ in range(warmup):
        driver.tick(learning)
    best = 0.0
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(ticks):
            driver.tick(learning)
        best = max(best, batch * ticks / (time.perf_counter() - start))
    return {"benchmark": f"learner_{agent}", "agent": agent, "modulation": modulation,
            "controls": controls, "batch": batch, "ticks": ticks, "value": best,
            "unit": "seed-ticks/s", "target": TARGETS.get((agent, batch))}


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; returns a process exit code."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer ticks (smoke run)")
    parser.add_argument("--track", default=None, help="track (default: raahn)")
    parser.add_argument("--agent-option", action="append", default=[], metavar="KEY=VALUE",
                        help="agent config override for every agent, e.g. "
                             "noise_when_unmodulated=false (no weight noise when m = 0)")
    parser.add_argument("--out", default=str(ROOT / "results" / "bench" / "learners.json"))
    args = parser.parse_args(argv)
    AGENT_OPTIONS.update(OmegaConf.from_dotlist(args.agent_option))
    spec = args.track or "raahn"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the reference map's zero-length walls
        track = load_track(spec)
    repeats = 1 if args.quick else 3
    rows = []
    for agent, modulation, controls in AGENTS:
        for batch in (1, 200):
            warmup = 600 if agent != "hebbian" else 100
            ticks = (2_000 if batch == 1 else 100) if args.quick else (
                20_000 if batch == 1 else 1_000)
            if args.quick and agent != "hebbian":
                warmup = 520
            rows.append(measure(track, agent, modulation, controls, batch, warmup, ticks,
                                repeats))
    print(f"learner full-tick throughput on {track.name}, best of {repeats}, numba "
          f"threading layer {numba.threading_layer()}, {numba.config.NUMBA_NUM_THREADS} "
          f"threads, load average {os.getloadavg()[0]:.2f}")
    print(f"{'agent':<14} {'B':>4} {'ticks':>6} {'seed-ticks/s':>13} {'target':>10}")
    for r in rows:
        target = f"{r['target']:,.0f}" if r["target"] else "-"
        print(f"{r['agent']:<14} {r['batch']:>4} {r['ticks']:>6} {r['value']:>13,.0f} "
              f"{target:>10}")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(rows, indent=2) + "\n")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
