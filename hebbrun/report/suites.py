"""``make reports``: run the experiments a suite needs (if missing), then render its report.

    python -m hebbrun.report.suites --scale smoke            # every suite in hebbrun/suites/
    python -m hebbrun.report.suites --scale full --suite msc
    python -m hebbrun.report.suites --scale smoke --no-run   # render only what exists

Experiment ``<name>`` at scale ``<scale>`` lives in ``results/<name>_<scale>/``; it is run
as ``hebbrun experiment=<name> <overrides of the scale> experiment_name=<name>_<scale>``
(a subprocess, so a failing experiment is reported and the others still run). The report
goes to ``results/reports/<suite>_<scale>/`` and lists what could not be produced.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

from hebbrun.report.build import build_report
from hebbrun.report.load import Inventory, choose_run, is_run_dir
from hebbrun.report.published import (
    DEFAULT_SUITES_DIR,
    ExperimentSpec,
    References,
    Suite,
    load_suites,
)


def experiment_dir(results: Path, spec: ExperimentSpec, scale: str) -> Path:
    """Where experiment ``spec`` at ``scale`` writes its runs."""
    return Path(results) / f"{spec.name}_{scale}"


def has_complete_run(folder: Path) -> bool:
    """True when ``folder`` holds a run whose manifest says ``complete``."""
    if not folder.is_dir():
        return False
    problems: list[str] = []
    run = choose_run(folder, problems) if any(is_run_dir(p) for p in folder.iterdir()) else None
    return run is not None and run.status == "complete"


def run_command(spec: ExperimentSpec, scale: str, results: Path) -> list[str]:
    """The hebbrun command that produces ``spec`` at ``scale`` under ``results``."""
    return [
        sys.executable, "-m", "hebbrun.cli", f"experiment={spec.name}",
        *spec.overrides(scale),
        f"experiment_name={spec.name}_{scale}",
        f"runner.results_dir={Path(results).resolve()}",
    ]


def ensure_results(spec: ExperimentSpec, scale: str, results: Path, run: bool) -> str | None:
    """Run ``spec`` when it has no complete run; returns a problem line or None."""
    folder = experiment_dir(results, spec, scale)
    if has_complete_run(folder):
        return None
    if not run:
        return f"{folder}: no complete run (not run: --no-run)"
    command = run_command(spec, scale, results)
    print("+ " + " ".join(command[1:]), flush=True)
    completed = subprocess.run(command, check=False)
    if completed.returncode != 0:
        return f"{folder}: `hebbrun experiment={spec.name}` failed (exit {completed.returncode})"
    if not has_complete_run(folder):
        return f"{folder}: the run finished but left no complete run folder"
    return None


def render_suite(suite: Suite, scale: str, results: Path, references: References,
                 run: bool = True, out_root: Path | None = None) -> Path:
    """Produce the missing results of ``suite`` at ``scale`` and write its report."""
    inventory = Inventory()
    missing: list[str] = []
    for spec in suite.experiments:
        try:
            spec.overrides(scale)
        except KeyError as error:
            inventory.problems.append(str(error).strip("'\""))
            missing.append(f"{spec.name}_{scale}")
            continue
        problem = ensure_results(spec, scale, results, run)
        if problem:
            inventory.problems.append(problem)
        folder = experiment_dir(results, spec, scale)
        chosen = choose_run(folder, inventory.problems) if folder.is_dir() else None
        if chosen is None:
            missing.append(f"{spec.name}_{scale}")
            continue
        inventory.runs.append(chosen)
        inventory.problems.extend(chosen.problems)
    out = (out_root or Path(results) / "reports") / f"{suite.name}_{scale}"
    title = f"{suite.title} ({scale} scale)" if suite.title else f"{suite.name} ({scale})"
    return build_report(inventory, out, references, title=title, expected_missing=missing)


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``make reports``; returns 0 unless no suite matched."""
    parser = argparse.ArgumentParser(prog="python -m hebbrun.report.suites",
                                     description=__doc__.split("\n\n")[0])
    parser.add_argument("--scale", default="full", help="scale of the suites (full, smoke)")
    parser.add_argument("--suite", action="append", default=None,
                        help="suite name (repeatable; default: all in --suites-dir)")
    parser.add_argument("--results", type=Path, default=Path("results"),
                        help="results root (default: results)")
    parser.add_argument("--suites-dir", type=Path, default=DEFAULT_SUITES_DIR)
    parser.add_argument("--no-run", action="store_true",
                        help="render from existing results only, run nothing")
    args = parser.parse_args(argv)
    suites = load_suites(args.suites_dir)
    references = References(suites)
    chosen = [s for s in suites if args.suite is None or s.name in args.suite]
    if not chosen:
        print(f"no suite named {args.suite} in {args.suites_dir}", file=sys.stderr)
        return 2
    for suite in chosen:
        index = render_suite(suite, args.scale, args.results, references, run=not args.no_run)
        print(index)
    return 0


if __name__ == "__main__":
    sys.exit(main())
