"""Env-only throughput of the car track core (sense + move + laps), B=1 and B=200.

Drives ``CarTrackSim.step`` from Python with a Braitenberg steering rule computed in numpy
(so the cars stay on the track and the sensing load is realistic), on the original RAAHN map
(the built-in track ``raahn``). Prints a table and writes ``results/bench/env.json``.

Usage: ``python benchmarks/bench_env.py [--quick] [--track SPEC] [--out PATH]``
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
import warnings
from pathlib import Path

import numba
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from hebbrun.envs import car_track  # noqa: E402
from hebbrun.envs.car_track import CarTrackSim  # noqa: E402
from hebbrun.envs.tracks import load_track  # noqa: E402

THESIS_TICKS_PER_S = 520.0  # the thesis's pure-Python implementation
TARGETS = {1: 20_000.0, 200: 200_000.0}  # car-ticks/s on the 2-core reference machine


def measure(track, batch: int, ticks: int, repeats: int, parallel: str = "auto") -> dict:
    """Best-of-``repeats`` car-ticks/s of ``ticks`` steps of a batch of ``batch`` cars."""
    sim = CarTrackSim(track, batch, parallel=parallel)
    actions = np.empty((batch, 1))
    rates = []
    for _ in range(repeats + 1):  # the first pass warms up (numba load/compile)
        sim.reset()
        start = time.perf_counter()
        for _ in range(ticks):
            act = sim.activations
            np.subtract(act[:, :5].sum(axis=1), act[:, 6:].sum(axis=1), out=actions[:, 0])
            actions *= 0.5
            actions += 0.5
            sim.step(actions)
        rates.append(batch * ticks / (time.perf_counter() - start))
    return {
        "batch": batch,
        "ticks": ticks,
        "car_ticks_per_s": max(rates[1:]),
        "ticks_per_s": max(rates[1:]) / batch,
        "kernel": sim._kernel.__name__,
        "crashes_mean": float(sim.crashes.mean()),
        "laps_mean": float(sim.laps.mean()),
    }


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; returns a process exit code."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer ticks (smoke run)")
    parser.add_argument("--track", default=None, help="track (default: raahn)")
    parser.add_argument("--out", default=str(ROOT / "results" / "bench" / "env.json"))
    args = parser.parse_args(argv)
    spec = args.track or "raahn"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the reference map's zero-length walls
        track = load_track(spec)
    # B=200 with the default (auto: prange on both cores) and, for comparison, one core.
    plan = [(1, 2_000 if args.quick else 20_000, "auto"),
            (200, 200 if args.quick else 1_000, "auto"),
            (200, 200 if args.quick else 1_000, "false")]
    repeats = 1 if args.quick else 3
    rows = [measure(track, b, n, repeats, par) for b, n, par in plan]
    layer = numba.threading_layer()
    print(f"car track env throughput on {track.name} ({track.walls.shape[0]} walls), "
          f"best of {repeats}, numba threading layer {layer}, "
          f"load average {os.getloadavg()[0]:.2f}")
    print(f"{'B':>5} {'ticks':>7} {'car-ticks/s':>13} {'ticks/s':>10} {'target':>10} "
          f"{'vs thesis':>10}  kernel")
    for r in rows:
        target = TARGETS.get(r["batch"])
        r["target_car_ticks_per_s"] = target
        r["speedup_vs_thesis"] = r["ticks_per_s"] / THESIS_TICKS_PER_S
        print(f"{r['batch']:>5} {r['ticks']:>7} {r['car_ticks_per_s']:>13,.0f} "
              f"{r['ticks_per_s']:>10,.0f} {target:>10,.0f} "
              f"{r['car_ticks_per_s'] / THESIS_TICKS_PER_S:>9,.0f}x  {r['kernel']}")
    context = {"track": track.source, "walls": int(track.walls.shape[0]),
               "quick": bool(args.quick), "parallel_min_batch": car_track.PARALLEL_MIN_BATCH,
               "numba_threads": int(numba.config.NUMBA_NUM_THREADS),
               "numba_threading_layer": layer, "load_average_1min": os.getloadavg()[0],
               "host": platform.node(), "cpu_count": os.cpu_count()}
    # one row per measurement in the common benchmarks/run_all.py format
    result = [{"benchmark": f"env sense+move+laps ({r['kernel']})", "value": r["car_ticks_per_s"],
               "unit": "car-ticks/s", **r, **context} for r in rows]
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=2) + "\n")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
