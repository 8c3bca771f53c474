"""``hebbrun-report``: tables and figures of the theses from the CSVs of run folders.

Examples::

    hebbrun-report                                  # every experiment in results/
    hebbrun-report results/crash_count              # its newest complete run
    hebbrun-report results/crash_count/20250101-120000-1a2b3c4d --out /tmp/report
    hebbrun-report --replay results/crash_count/<run id>
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from hebbrun.report.build import build_report
from hebbrun.report.load import classify, collect
from hebbrun.report.published import DEFAULT_SUITES_DIR, References, load_suites
from hebbrun.report.replay import replay


def results_root(path: Path) -> Path:
    """The ``results/`` folder a run, experiment or results path belongs to."""
    if not path.exists():
        return path
    kind = classify(path)
    return {"run": path.parent.parent, "experiment": path.parent}.get(kind, path)


def default_name(experiments: list[str]) -> str:
    """Report name from the experiment folder names (``crash_count`` or ``a+b+c``)."""
    names = sorted(dict.fromkeys(experiments))
    if not names:
        return "empty"
    if len(names) > 3:
        return "all"
    return "+".join(names)


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    """Command-line options of ``hebbrun-report``."""
    parser = argparse.ArgumentParser(
        prog="hebbrun-report",
        description="Build Markdown/CSV/LaTeX tables and PNG/SVG figures from hebbrun results.",
    )
    parser.add_argument("results", nargs="*", type=Path,
                        help="run folders, experiment folders or results/ (default: results)")
    parser.add_argument("--out", type=Path, default=None,
                        help="report folder (default: <results>/reports/<name>/)")
    parser.add_argument("--name", default=None,
                        help="report name (default: from the experiment names)")
    parser.add_argument("--suites-dir", type=Path, default=DEFAULT_SUITES_DIR,
                        help="folder of report suites with the published values "
                             "(default: the suites shipped in hebbrun/suites/)")
    parser.add_argument("--replay", type=Path, default=None, metavar="RUN_DIR",
                        help="draw trajectory plots and GIF replays of RUN_DIR/artifacts/*.npz "
                             "(default out: <results>/reports/replay/<experiment>/<run id>/)")
    return parser.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    """Entry point; prints what is missing and returns 0 unless the arguments are unusable."""
    args = parse_args(argv)
    if args.replay is not None:
        # Not inside the run folder: a finished run is never written to.
        run_dir = args.replay.resolve()
        replays = results_root(run_dir) / "reports" / "replay"
        out = args.out or replays / run_dir.parent.name / run_dir.name
        result = replay(args.replay, out)
        for message in result.messages:
            print(f"hebbrun-report: {message}")
        for path in result.written:
            print(path)
        return 0
    paths = args.results or [Path("results")]
    inventory = collect(paths)
    name = args.name or default_name([run.experiment for run in inventory.runs])
    out = args.out or results_root(paths[0]) / "reports" / name
    references = References(load_suites(args.suites_dir))
    index = build_report(inventory, out, references, title=f"hebbrun report: {name}")
    for problem in inventory.problems:
        print(f"hebbrun-report: missing: {problem}", file=sys.stderr)
    if not inventory.runs:
        print(f"hebbrun-report: no runs found in {', '.join(map(str, paths))}", file=sys.stderr)
    print(index)
    return 0


if __name__ == "__main__":
    sys.exit(main())
