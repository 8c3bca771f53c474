"""A report as a user gets it, for the tests that open it in a real browser or compile its
LaTeX: the fixture results (tests/fixtures/report/results) plus two real tiny runs made
here (crash_count with 3 arms, a laps run on ``cross``), into one report folder."""

from __future__ import annotations

from pathlib import Path

import hebbrun
from hebbrun.report.cli import main as report_main

FIXTURE_RESULTS = Path(__file__).parent / "fixtures" / "report" / "results"
#: crash_count at a tiny scale: 3 runs per arm, at most 3 short episodes
TINY_CRASH_COUNT = ["repeats=3", "protocol.min_ticks=40", "protocol.success_ticks=120",
                    "protocol.max_episodes=3", "experiment_name=crash_count_tiny"]
TINY_LAPS = ["repeats=2", "protocol.ticks=300", "env.track=cross",
             "experiment_name=laps_cross_tiny"]


def build_sample_report(work: Path) -> Path:
    """Run the tiny experiments under ``work`` and write their report with the fixture
    results into ``work/report``; returns the report folder."""
    runs = [hebbrun.run("crash_count", TINY_CRASH_COUNT, cwd=work),
            hebbrun.run("laps_original", TINY_LAPS, cwd=work)]
    out = work / "report"
    assert report_main([str(FIXTURE_RESULTS), *map(str, runs), "--out", str(out)]) == 0
    return out
