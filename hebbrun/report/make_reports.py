"""``make reports``: run the experiments a report suite needs (if missing), then render it.

    python -m hebbrun.report.make_reports --scale smoke            # every suite in hebbrun/suites/
    python -m hebbrun.report.make_reports --scale full --suite msc
    python -m hebbrun.report.make_reports --scale smoke --no-run   # render only what exists

Experiment ``<name>`` at scale ``<scale>`` lives in ``results/<name>_<scale>/``; it is run
as ``hebbrun experiment=<name> <overrides of the scale> experiment_name=<name>_<scale>
seed=<s>`` for each root seed the suite lists for that scale (``seeds:``, default [0]; the
report pools the seeds and shows each), one subprocess each, so a failing experiment is
reported and the others still run. The report
(:func:`hebbrun.report.suites.render_suite`) goes to ``results/reports/<suite>_<scale>/``
and lists what could not be produced.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

from hebbrun.core.published import (
    DEFAULT_SUITES_DIR,
    ExperimentSpec,
    References,
    SuiteError,
    load_suites,
)
from hebbrun.report.suites import experiment_dir, has_complete_run, render_suite


def run_command(spec: ExperimentSpec, scale: str, results: Path, seed: int = 0) -> list[str]:
    """The hebbrun command that produces ``spec`` at ``scale`` and root ``seed``."""
    return [
        sys.executable, "-m", "hebbrun.engine.cli", f"experiment={spec.name}",
        *spec.overrides(scale),
        f"experiment_name={spec.name}_{scale}",
        f"seed={seed}",
        f"runner.results_dir={Path(results).resolve()}",
    ]


def ensure_results(spec: ExperimentSpec, scale: str, results: Path, run: bool) -> list[str]:
    """Run ``spec`` for each of its root seeds that has no complete run; returns problems."""
    folder = experiment_dir(results, spec, scale)
    problems = []
    for seed in spec.root_seeds(scale):
        if has_complete_run(folder, seed):
            continue
        if not run:
            problems.append(f"{folder}: no complete run of root seed {seed} (not run: --no-run)")
            continue
        command = run_command(spec, scale, results, seed)
        print("+ " + " ".join(command[1:]), flush=True)
        completed = subprocess.run(command, check=False)
        if completed.returncode != 0:
            problems.append(f"{folder}: `hebbrun experiment={spec.name} seed={seed}` failed "
                            f"(exit {completed.returncode})")
        elif not has_complete_run(folder, seed):
            problems.append(f"{folder}: root seed {seed} finished but left no complete run")
    return problems


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``make reports``; returns 0 unless no suite matched."""
    parser = argparse.ArgumentParser(prog="python -m hebbrun.report.make_reports",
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
    try:
        suites = load_suites(args.suites_dir)
    except SuiteError as error:
        print(f"make_reports: error: {error}", file=sys.stderr)
        return 2
    references = References(suites)
    chosen = [s for s in suites if args.suite is None or s.name in args.suite]
    if not chosen:
        print(f"make_reports: error: no suite named {args.suite} in {args.suites_dir}",
              file=sys.stderr)
        return 2
    for suite in chosen:
        problems = []
        for spec in suite.experiments:
            if args.scale in spec.scales:
                problems += ensure_results(spec, args.scale, args.results, run=not args.no_run)
        print(render_suite(suite, args.scale, args.results, references, problems=problems))
    return 0


if __name__ == "__main__":
    sys.exit(main())
