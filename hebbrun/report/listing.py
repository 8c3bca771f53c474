"""``hebbrun-report --list``: an index of the run folders found, without reading their CSVs.

One line per run: experiment, run id, status, root seed, jobs (done/total from the manifest)
and the config keys in which it differs from the other runs of its experiment (the keys a
report would label its samples with; the seed, repeats and runner settings are not counted).
"""

from __future__ import annotations

from hebbrun.report import configs
from hebbrun.report.load import Inventory, RunData

HEADER = ("experiment", "run id", "status", "root seed", "jobs", "differs")


def _differing(runs: list[RunData]) -> dict[str, str]:
    flats = [configs.flatten(run.config) for run in runs]
    keys = [k for k in configs.differing_keys(flats)
            if not configs.ignored_key(k, configs.POOLING_IGNORED)]
    return {run.run_id: configs.label(flat, keys) for run, flat in zip(runs, flats)}


def list_rows(inventory: Inventory) -> list[tuple[str, ...]]:
    """The rows of the listing, by experiment then run id."""
    by_experiment: dict[str, list[RunData]] = {}
    for run in inventory.every_run:
        by_experiment.setdefault(run.experiment, []).append(run)
    rows = []
    for experiment, runs in by_experiment.items():
        differs = _differing(runs)
        for run in runs:
            seed = "?" if run.root_seed is None else str(run.root_seed)
            rows.append((experiment, run.run_id, run.status, seed, run.jobs,
                         differs.get(run.run_id, "")))
    return rows


def format_listing(inventory: Inventory) -> str:
    """The listing as aligned plain-text columns."""
    rows = [HEADER, *list_rows(inventory)]
    widths = [max(len(row[i]) for row in rows) for i in range(len(HEADER) - 1)]
    lines = ["  ".join(cell.ljust(width) for cell, width in zip(row, widths)) + "  " + row[-1]
             for row in rows]
    return "\n".join(line.rstrip() for line in lines) + "\n"
