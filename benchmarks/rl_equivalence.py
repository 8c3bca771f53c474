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

Medians come with distribution-free 95 % intervals from order statistics (the k-th and
(n+1-k)-th values, k the largest with P(Binomial(n, 1/2) < k) <= 2.5 %); with censoring at one
common budget only above the censored values, the order statistics below it are exact, and an
interval reaching the budget says ">= budget". "Indistinguishable" here means p >= 0.05 at this
number of seeds: the tests' power at 20 seeds detects large shifts only.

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

import numpy as np
import pandas as pd
from scipy import stats

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import hebbrun  # noqa: E402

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


def median_interval(values: np.ndarray, confidence: float = 0.95) -> tuple[float, float, float]:
    """The median and its distribution-free interval (order statistics, binomial(n, 1/2))."""
    x = np.sort(np.asarray(values, dtype=float))
    n = len(x)
    alpha = (1.0 - confidence) / 2.0
    k = int(stats.binom.ppf(alpha, n, 0.5))  # P(B < k) <= alpha for B ~ Binomial(n, 1/2)
    while k > 0 and stats.binom.cdf(k - 1, n, 0.5) > alpha:
        k -= 1
    low = x[k - 1] if k >= 1 else -np.inf
    high = x[n - k] if k >= 1 else np.inf
    return float(np.median(x)), float(low), float(high)


def run_arm(name: str, agent: str, spec: dict, seeds: int, scale: str, results_dir: Path,
            seed: int) -> tuple[pd.DataFrame, float]:
    overrides = [*spec["base"], f"agent={agent}", *spec["agent_overrides"], f"repeats={seeds}",
                 f"seed={seed}", f"runner.results_dir={results_dir / name / agent}",
                 "runner.progress=false"]
    if scale == "reduced":
        overrides += spec["reduced"]
    started = time.perf_counter()
    run_dir = hebbrun.run(None, overrides=overrides, progress=False)
    return pd.read_csv(Path(run_dir) / "runs.csv"), time.perf_counter() - started


def compare(name: str, spec: dict, seeds: int, scale: str, results_dir: Path,
            seed: int) -> list[dict]:
    batched, sb3 = spec["agents"]
    runs = {}
    walls = {}
    for agent in (batched, sb3):
        runs[agent], walls[agent] = run_arm(name, agent, spec, seeds, scale, results_dir, seed)
        print(f"{name}: {agent} {seeds} seeds in {walls[agent]:.0f} s", flush=True)
    budget = spec["budget"][scale]
    rows = []
    for column, test, _ in spec["metrics"]:
        row = {"comparison": name, "metric": column, "seeds": seeds, "scale": scale}
        samples = {}
        for agent in (batched, sb3):
            values = runs[agent][column]
            if test == "logrank":
                observed = values.notna().to_numpy()
                times = values.fillna(budget).to_numpy(dtype=float)
                samples[agent] = stats.CensoredData(uncensored=times[observed],
                                                    right=times[~observed])
                row[f"{agent}_events"] = int(observed.sum())
            else:
                times = values.to_numpy(dtype=float)
                samples[agent] = times
            median, low, high = median_interval(times)
            row[f"{agent}_median"], row[f"{agent}_interval"] = median, [low, high]
        if test == "logrank":
            if row[f"{batched}_events"] + row[f"{sb3}_events"] == 0:
                row["test"], row["p_value"] = "log-rank (no events: all censored)", 1.0
            else:
                result = stats.logrank(samples[batched], samples[sb3])
                row["test"], row["p_value"] = "log-rank", float(result.pvalue)
        else:
            result = stats.mannwhitneyu(samples[batched], samples[sb3],
                                        alternative="two-sided")
            row["test"], row["p_value"] = "Mann-Whitney U (two-sided)", float(result.pvalue)
        row["wall_s"] = {agent: round(walls[agent], 1) for agent in (batched, sb3)}
        rows.append(row)
    return rows


def markdown(rows: list[dict]) -> str:
    lines = ["| comparison | metric | test | batched median [95 % CI] | SB3 median [95 % CI] "
             "| p | wall s (batched / SB3) |", "|---|---|---|---|---|---|---|"]
    for row in rows:
        batched, sb3 = [key[:-7] for key in row if key.endswith("_median")]
        cells = []
        for agent in (batched, sb3):
            low, high = row[f"{agent}_interval"]
            events = f", {row[f'{agent}_events']} of {row['seeds']} events" \
                if f"{agent}_events" in row else ""
            cells.append(f"{agent} {row[f'{agent}_median']:g} [{low:g}, {high:g}]{events}")
        walls = " / ".join(f"{row['wall_s'][agent]:g}" for agent in (batched, sb3))
        lines.append(f"| {row['comparison']} ({row['scale']}, {row['seeds']} seeds) | "
                     f"{row['metric']} | {row['test']} | {cells[0]} | {cells[1]} | "
                     f"{row['p_value']:.3f} | {walls} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--scale", choices=("reduced", "published"), default="reduced")
    parser.add_argument("--only", default=",".join(COMPARISONS))
    parser.add_argument("--seed", type=int, default=0, help="root seed of both agents' runs")
    parser.add_argument("--results-dir", default=str(ROOT / "results" / "rl_equivalence"))
    parser.add_argument("--out", default=str(ROOT / "results" / "bench" / "rl_equivalence"))
    parser.add_argument("--override", action="append", default=[],
                        help="a further override of both agents' runs (a smoke run)")
    args = parser.parse_args(argv)
    for spec in COMPARISONS.values():
        spec["base"] = [*spec["base"], *args.override]
    rows = []
    for name in args.only.split(","):
        rows += compare(name, COMPARISONS[name], args.seeds, args.scale,
                        Path(args.results_dir), args.seed)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.with_suffix(".json").write_text(json.dumps(rows, indent=1) + "\n")
    table = markdown(rows)
    out.with_suffix(".md").write_text(table)
    print(table)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
