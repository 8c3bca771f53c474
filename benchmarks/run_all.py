"""Run every benchmarks/bench_*.py and collect their JSON into results/bench/summary.md.

    make bench                 # full measurements
    make bench ARGS=--quick    # a quick look

Each bench script prints its own table and writes results/bench/<name>.json with a list of
rows {"benchmark", "batch", "value", "unit", ...}. Timings are measurements, never asserted.
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "results" / "bench"


def main() -> int:
    OUT.mkdir(parents=True, exist_ok=True)
    scripts = sorted((ROOT / "benchmarks").glob("bench_*.py"))
    failed = []
    for script in scripts:
        print(f"== {script.name}", flush=True)
        done = subprocess.run([sys.executable, str(script), *sys.argv[1:]], cwd=ROOT)
        if done.returncode != 0:
            failed.append(script.name)
    lines = [f"# Benchmarks ({platform.node()}, {os.cpu_count()} cores, "
             f"Python {platform.python_version()})", "",
             "| suite | benchmark | batch | value | unit | ratio |", "|---|---|---|---|---|---|"]
    for path in sorted(OUT.glob("*.json")):
        for row in json.loads(path.read_text()):
            # ratio: a batched row over its reference measured in the same run (bench_rl)
            ratio = f"{row['ratio']:.1f}x" if row.get("ratio") else ""
            lines.append(f"| {path.stem} | {row['benchmark']} | {row.get('batch', '')} | "
                         f"{row['value']:,.0f} | {row['unit']} | {ratio} |")
    (OUT / "summary.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    if failed:
        print(f"failed: {', '.join(failed)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
