"""``hebbrun-report``: tables and figures of the theses from the CSVs of run folders.

Examples::

    hebbrun-report                                  # every experiment in results/
    hebbrun-report results/crash_count              # all its complete runs, pooled per config
    hebbrun-report results/crash_count/20250101-120000-1a2b3c4d --out /tmp/report
    hebbrun-report --list results/                  # an index of the runs found
    hebbrun-report --replay results/crash_count/<run id>
    hebbrun-report results/crash_count --export parquet   # the CSVs as typed Parquet files

A path that does not exist, a file, a folder without runs, a complete run whose files are
unreadable or whose CSVs are not the ones the run wrote (unless ``--allow-edited``), or an
``--out`` that is a file, lies inside a run folder or is being written by another report
ends with one line ``hebbrun-report: error: <path>: <problem>`` and exit code 2, before
anything is written. A report is written beside ``--out`` and swapped in whole
(hebbrun.report.output): a killed report leaves the previous one as it was.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from hebbrun.core.config import ConfigError
from hebbrun.core.published import DEFAULT_SUITES_DIR, References, SuiteError, load_suites
from hebbrun.engine.messages import one_line
from hebbrun.report.build import build_report
from hebbrun.report.export import FORMATS, INSTALL_HINT, export_parquet, parquet_available
from hebbrun.report.listing import format_listing
from hebbrun.report.load import ReportInputError, collect, is_run_dir
from hebbrun.report.output import check_writable_folder
from hebbrun.report.replay import replay

EXIT_INPUT = 2


def results_root(path: Path) -> Path:
    """The ``results/`` folder a run, experiment or results path belongs to."""
    path = Path(path)
    if is_run_dir(path):
        return path.parent.parent
    if path.is_dir() and any(is_run_dir(child) for child in path.iterdir() if child.is_dir()):
        return path.parent
    return path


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
        description="Build Markdown/HTML/CSV/LaTeX tables and PNG/SVG figures from hebbrun "
                    "results. Complete runs with the same config except the seed are pooled.",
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
    parser.add_argument("--list", action="store_true",
                        help="print an index of the runs found (experiment, run id, status, "
                             "root seed, jobs, config keys that differ) and write nothing")
    parser.add_argument("--allow-edited", action="store_true",
                        help="report complete runs whose CSVs are not the ones the run wrote "
                             "(by default refused), marked 'edited' in every table and in "
                             "the index")
    parser.add_argument("--titles", action="store_true",
                        help="keep each figure's title in its image (by default the title is "
                             "printed in the caption of index.md/index.html instead, so the "
                             "PNG/SVG drop into a paper whose caption names them; with "
                             "--replay: the trajectory plots' titles, else in captions.md)")
    parser.add_argument("--export", choices=FORMATS, default=None,
                        help="write the complete runs' CSVs as typed Parquet files (one per "
                             "experiment and CSV, with run id and root seed columns) instead "
                             "of a report (default out: <results>/exports/<name>/; needs "
                             "pyarrow: the [parquet] extra)")
    parser.add_argument("--replay", type=Path, default=None, metavar="RUN_DIR",
                        help="draw trajectory plots and GIF replays of RUN_DIR/artifacts/*.npz "
                             "(default out: <results>/reports/replay/<experiment>/<run id>/)")
    from hebbrun import __version__

    parser.add_argument("--version", action="version", version=f"hebbrun {__version__}")
    return parser.parse_args(argv)


def error(message: str) -> int:
    """Print the one-line error and return the exit code."""
    print(f"hebbrun-report: error: {message}", file=sys.stderr)
    return EXIT_INPUT


def _replay(args: argparse.Namespace) -> int:
    run_dir = args.replay
    if not run_dir.exists():
        return error(f"{run_dir}: does not exist")
    if not is_run_dir(run_dir):
        return error(f"{run_dir}: not a run folder (no manifest.json or runs.csv)")
    # Not inside the run folder: a finished run is never written to.
    resolved = run_dir.resolve()
    out = args.out or results_root(resolved) / "reports" / "replay" / resolved.parent.name \
        / resolved.name
    check_writable_folder(out)
    result = replay(run_dir, out, titles=args.titles)
    for message in result.messages:
        print(f"hebbrun-report: {message}")
    for path in result.written:
        print(path)
    return 0


def _no_complete_run(paths: list[Path], found: int, statuses: list[str]) -> str:
    counts: dict[str, int] = {}
    for status in statuses:
        counts[status] = counts.get(status, 0) + 1
    detail = ", ".join(f"{n} {status}" for status, n in counts.items())
    return (f"{', '.join(map(str, paths))}: no complete run to report (found {found} run "
            f"folder(s): {detail})")


def main(argv: list[str] | None = None) -> int:
    """Entry point; 0 on success, 2 when the input is unusable (one line on stderr)."""
    args = parse_args(argv)
    if args.replay is not None:
        try:
            return _replay(args)
        except (ReportInputError, ConfigError) as problem:
            return error(one_line(str(problem)))
    paths = args.results or [Path("results")]
    if args.export == "parquet" and not parquet_available():
        return error(f"--export parquet: needs pyarrow, which is not installed ({INSTALL_HINT})")
    try:
        inventory = collect(paths, tables=not args.list, allow_edited=args.allow_edited)
        references = References(load_suites(args.suites_dir))
    except (ReportInputError, SuiteError, ConfigError) as problem:
        return error(one_line(str(problem)))
    if args.list:
        sys.stdout.write(format_listing(inventory))
        return 0
    if not inventory.runs:
        return error(_no_complete_run(paths, len(inventory.not_used),
                                      [r.status for r in inventory.not_used]))
    name = args.name or default_name([run.experiment for run in inventory.runs])
    if args.export:
        out = args.out or results_root(paths[0]) / "exports" / name
        try:
            files = export_parquet(inventory, out)
        except (ReportInputError, ConfigError) as problem:
            return error(one_line(str(problem)))
        for line in inventory.not_used_lines():
            print(f"hebbrun-report: {line}", file=sys.stderr)
        for path in files:
            print(path)
        return 0
    out = args.out or results_root(paths[0]) / "reports" / name
    try:
        index = build_report(inventory, out, references, title=f"hebbrun report: {name}",
                             titles=args.titles)
    except (ReportInputError, ConfigError) as problem:  # the --out folder is refused
        return error(one_line(str(problem)))
    for line in inventory.not_used_lines():
        print(f"hebbrun-report: {line}", file=sys.stderr)
    print(index)
    return 0


if __name__ == "__main__":
    sys.exit(main())
