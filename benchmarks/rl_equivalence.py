"""Outcome equivalence of the batched RL agents and their stable-baselines3 references.

For each comparison, both agents run the same experiment with the same number of seeds
(``--seeds``, default 20; the batched agent in one batch, SB3 one model per seed) and their
per-seed outcomes are compared with distribution-free tests:

- ``ppo_cartpole_solve`` (agent ``ppo`` vs ``ppo_sb3``, the preset's settings):
  ``episodes_to_solve``, right-censored at the episode budget when a seed did not solve (every
  censored seed at the same budget), by the log-rank test (``scipy.stats.logrank``), and
  ``best_mean_return_100`` by the two-sided Mann-Whitney U test;
- ``crash_count`` on the original map (``ppo_car`` vs ``ppo_car_sb3``, versus_car's protocol
  settings: crash penalty 100, blocked penalty 7): ``total_crashes`` by Mann-Whitney U and
  ``episodes_to_success`` (censored at the episode budget) by log-rank.

Medians come with 95 % intervals (:mod:`hebbrun.core.comparisons`): the Kaplan-Meier median with
its log-log interval for the censored counts (n/a where too many seeds never reached it), the
distribution-free order-statistics interval otherwise. "Indistinguishable" here means p >= 0.05
at this number of seeds: at 20 seeds per agent the tests detect large shifts only.

The scale (``--scale reduced`` default) shortens both experiments so that the SB3 references
(about 1,100 ticks/s on the car) fit a working session; ``--scale published`` runs the presets'
own budgets. Writes ``results/bench/rl_equivalence.{json,md}``.

Usage: ``python benchmarks/rl_equivalence.py [--seeds N] [--scale reduced|published]
[--only NAME,...] [--results-dir DIR]``
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import hebbrun  # noqa: E402
from hebbrun.core import comparisons  # noqa: E402

#: name -> the experiment (base overrides), the agents (batched, SB3), agent overrides both
#: take, the metrics [(runs.csv column, test, censored-at key)], reduced-scale overrides and
#: the episode budget (the censoring value) per scale
COMPARISONS = {
    "ppo_cartpole_solve": {
        "base": ["experiment=ppo_cartpole_solve"],
        "agents": ("ppo", "ppo_sb3"),
        "agent_overrides": ["agent.n_envs=4", "agent.n_steps=128", "agent.batch_size=128",
                            "agent.learning_rate=3.0e-4"],
        "metrics": [("episodes_to_solve", "logrank", "protocol.max_episodes"),
                    ("best_mean_return_100", "mannwhitney", None)],
        "reduced": ["protocol.max_episodes=300", "protocol.window=20"],
        "budget": {"reduced": 300, "published": 1000},
    },
    "crash_count": {
        "base": ["protocol=crash_count", "env.track=raahn", "protocol.crash_penalty=100",
                 "protocol.blocked_penalty=7", "protocol.record_repeats=0",
                 "experiment_name=crash_count_rl"],
        "agents": ("ppo_car", "ppo_car_sb3"),
        "agent_overrides": [],
        "metrics": [("total_crashes", "mannwhitney", None),
                    ("episodes_to_success", "logrank", "protocol.max_episodes")],
        "reduced": ["protocol.min_ticks=500", "protocol.success_ticks=2000",
                    "protocol.max_episodes=8"],
        "budget": {"reduced": 8, "published": 50},
    },
}


def run_arm(name: str, agent: str, spec: dict, seeds: int, scale: str, results_dir: Path,
            seed: int) -> tuple[Path, float]:
    """One agent's run of a comparison; its run folder and wall time."""
    overrides = [*spec["base"], f"agent={agent}", *spec["agent_overrides"], f"repeats={seeds}",
                 f"seed={seed}", f"runner.results_dir={results_dir / name / agent}",
                 "runner.progress=false"]
    if scale == "reduced":
        overrides += spec["reduced"]
    started = time.perf_counter()
    run_dir = hebbrun.run(None, overrides=overrides, progress=False)
    return Path(run_dir), time.perf_counter() - started


def newest_run(results_dir: Path, name: str, agent: str) -> Path:
    """The newest complete run folder of one agent of a comparison (``--analyse-only``)."""
    runs = sorted((results_dir / name / agent).glob("*/*/runs.csv"))
    if not runs:
        raise SystemExit(f"{results_dir / name / agent}: no run to analyse")
    return runs[-1].parent


def _interval(estimate: comparisons.MedianEstimate) -> dict:
    return {"median": estimate.median, "low": estimate.low, "high": estimate.high,
            "coverage": round(estimate.coverage, 3)}


def compare(name: str, spec: dict, seeds: int, scale: str, results_dir: Path, seed: int,
            analyse_only: bool = False) -> list[dict]:
    """Both agents' runs of one comparison (or their newest runs) and the tests of each
    metric."""
    batched, sb3 = spec["agents"]
    runs, walls = {}, {}
    for agent in (batched, sb3):
        if analyse_only:
            run_dir, walls[agent] = newest_run(results_dir, name, agent), None
        else:
            run_dir, walls[agent] = run_arm(name, agent, spec, seeds, scale, results_dir, seed)
            print(f"{name}: {agent} {seeds} seeds in {walls[agent]:.0f} s", flush=True)
        runs[agent] = pd.read_csv(run_dir / "runs.csv")
    budget = spec["budget"][scale]
    rows = []
    for column, test, _ in spec["metrics"]:
        row = {"comparison": name, "metric": column, "seeds": seeds, "scale": scale,
               "agents": [batched, sb3], "wall_s": walls}
        if test == "logrank":
            # not reached within the budget: censored at the budget
            data = {agent: (runs[agent][column].fillna(budget).to_numpy(dtype=float),
                            runs[agent][column].notna().to_numpy()) for agent in (batched, sb3)}
            reached = sum(int(events.sum()) for _, events in data.values())
            row["test"] = "log-rank" if reached else "log-rank (no seed reached it: no test)"
            row["p_value"] = comparisons.logrank(*data[batched], *data[sb3]) if reached else None
            for agent, (times, events) in data.items():
                row[agent] = {**_interval(comparisons.km_median(times, events)),
                              "estimator": "Kaplan-Meier", "events": int(events.sum()),
                              "n": int(times.size)}
        else:
            data = {agent: runs[agent][column].to_numpy(dtype=float) for agent in (batched, sb3)}
            result = comparisons.mann_whitney(data[batched], data[sb3])
            row["test"] = "Mann-Whitney U (two-sided)"
            row["p_value"] = result.p_value
            row["probability_of_improvement"] = result.probability_of_improvement
            for agent, values in data.items():
                row[agent] = {**_interval(comparisons.median_interval(values)),
                              "estimator": "order statistics", "n": int(values.size)}
        rows.append(row)
    return rows


def _cell(value: dict) -> str:
    def number(x):
        return "n/a" if x is None else f"{x:g}"

    events = f", {value['events']} of {value['n']} reached" if "events" in value else ""
    return (f"{number(value['median'])} [{number(value['low'])}, {number(value['high'])}]"
            f" ({value['estimator']}{events})")


def markdown(rows: list[dict]) -> str:
    """The table of every comparison's metrics."""
    lines = ["| comparison | metric | test | batched: median [95 % CI] | SB3: median [95 % CI] "
             "| p | wall s (batched / SB3) |", "|---|---|---|---|---|---|---|"]
    for row in rows:
        batched, sb3 = row["agents"]
        p_value = "-" if row["p_value"] is None else f"{row['p_value']:.3f}"
        walls = " / ".join("-" if row["wall_s"][a] is None else f"{row['wall_s'][a]:.0f}"
                           for a in (batched, sb3))
        lines.append(f"| {row['comparison']} ({row['scale']}, {row['seeds']} seeds; {batched} "
                     f"vs {sb3}) | {row['metric']} | {row['test']} | {_cell(row[batched])} | "
                     f"{_cell(row[sb3])} | {p_value} | {walls} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--scale", choices=("reduced", "published"), default="reduced")
    parser.add_argument("--only", default=",".join(COMPARISONS))
    parser.add_argument("--seed", type=int, default=0, help="root seed of both agents' runs")
    parser.add_argument("--results-dir", default=str(ROOT / "results" / "rl_equivalence"))
    parser.add_argument("--out", default=str(ROOT / "results" / "bench" / "rl_equivalence"))
    parser.add_argument("--analyse-only", action="store_true",
                        help="test the newest runs already in --results-dir (no new runs)")
    parser.add_argument("--override", action="append", default=[],
                        help="a further override of both agents' runs (a smoke run)")
    args = parser.parse_args(argv)
    for spec in COMPARISONS.values():
        spec["base"] = [*spec["base"], *args.override]
    rows = []
    for name in args.only.split(","):
        rows += compare(name, COMPARISONS[name], args.seeds, args.scale,
                        Path(args.results_dir), args.seed, args.analyse_only)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.with_suffix(".json").write_text(json.dumps(rows, indent=1) + "\n")
    table = markdown(rows)
    out.with_suffix(".md").write_text(table)
    print(table)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
