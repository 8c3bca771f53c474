"""Render a report suite from existing results (``make reports`` runs the missing ones first:
:mod:`hebbrun.report.make_reports`).

Experiment ``<name>`` of a suite at scale ``<scale>`` lives in ``results/<name>_<scale>/``;
every complete run there is pooled (per config up to the seed). The report goes to
``results/reports/<suite>_<scale>/`` and lists what could not be produced or read.
"""

from __future__ import annotations

from pathlib import Path

from hebbrun.core.published import ExperimentSpec, References, Suite
from hebbrun.report.build import build_report
from hebbrun.report.load import Inventory, ReportInputError, collect, find_run_dirs, read_run


def experiment_dir(results: Path, spec: ExperimentSpec, scale: str) -> Path:
    """Where experiment ``spec`` at ``scale`` writes its runs."""
    return Path(results) / f"{spec.name}_{scale}"


def has_complete_run(folder: Path, seed: int | None = None) -> bool:
    """True when ``folder`` holds a complete run (of root seed ``seed``, when given)."""
    try:
        runs = [read_run(path, tables=False) for path in find_run_dirs(folder)]
    except ReportInputError:
        return False
    return any(run.complete and (seed is None or run.root_seed == seed) for run in runs)


def render_suite(suite: Suite, scale: str, results: Path, references: References,
                 problems: list[str] | None = None, out_root: Path | None = None) -> Path:
    """Write the report of ``suite`` at ``scale`` from what ``results`` holds.

    Args:
        problems: lines to list first (e.g. experiments that failed to run).
    """
    inventory = Inventory()
    listed = list(problems or [])
    missing: list[str] = []
    for spec in suite.experiments:
        if scale not in spec.scales:
            listed.append(f"experiment {spec.name}: no scale '{scale}' (has "
                          f"{', '.join(sorted(spec.scales))})")
            missing.append(f"{spec.name}_{scale}")
            continue
        folder = experiment_dir(results, spec, scale)
        if not folder.is_dir():
            missing.append(f"{spec.name}_{scale}")
            continue
        try:
            found = collect([folder])
        except ReportInputError as error:
            listed.append(str(error))
            missing.append(f"{spec.name}_{scale}")
            continue
        if not found.runs:
            missing.append(f"{spec.name}_{scale}")
        inventory.runs.extend(found.runs)
        inventory.not_used.extend(found.not_used)
    out = (out_root or Path(results) / "reports") / f"{suite.name}_{scale}"
    title = f"{suite.title} ({scale} scale)" if suite.title else f"{suite.name} ({scale})"
    return build_report(inventory, out, references, title=title, problems=listed,
                        expected_missing=missing)
