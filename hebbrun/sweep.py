"""Multiruns that continue past a failing point and say at the end which points failed.

In a multirun (``hebbrun -m ...``), a point that fails (bad input, a failed job, a disk
error, a bug) prints its one-line error, records itself in its Hydra job folder
(``<sweep dir>/<job number>/hebbrun-failed.json``) and returns, so the launcher goes on with
the other points; this works the same for the basic, joblib and submitit launchers, since
each point writes its own record wherever it ran. :class:`SweepSummary`, a Hydra callback
(``hydra.callbacks.sweep_summary`` in conf/config.yaml), reads the records when the sweep
ends, prints the summary and sets :data:`FAILED`; ``hebbrun``'s entry point then exits
with code 2 when every failure was bad input, else 1.

Ctrl-C or SIGTERM ends the whole sweep (the point is recorded as interrupted, not failed).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf

RECORD = "hebbrun-failed.json"

#: failed points of the sweep that ended last in this process (filled by SweepSummary)
FAILED: list[dict[str, Any]] = []


def record_failure(job_dir: Path, number: int, overrides: list[str], message: str,
                   bad_input: bool) -> None:
    """Record a failed point in its Hydra job folder."""
    job_dir.mkdir(parents=True, exist_ok=True)
    (job_dir / RECORD).write_text(json.dumps({
        "job": number, "overrides": overrides, "error": message, "bad_input": bad_input}))


def read_failures(sweep_dir: Path) -> list[dict[str, Any]]:
    """The failed points recorded under ``sweep_dir``, by job number."""
    failures = []
    for path in sweep_dir.glob(f"*/{RECORD}"):
        try:
            failures.append(json.loads(path.read_text()))
        except (OSError, ValueError):
            failures.append({"job": path.parent.name, "overrides": [],
                             "error": f"{path}: unreadable failure record", "bad_input": False})
    return sorted(failures, key=lambda item: str(item["job"]).zfill(8))


def summary_text(failures: list[dict[str, Any]], total: int | None) -> str:
    """The end-of-sweep summary of failed points."""
    of = f" of {total}" if total else ""
    lines = [f"hebbrun: {len(failures)}{of} sweep point(s) failed:"]
    for item in failures:
        lines.append(f"  #{item['job']} {' '.join(item['overrides']) or '(no overrides)'}: "
                     f"{item['error']}")
    return "\n".join(lines)


def exit_code(failures: list[dict[str, Any]]) -> int:
    """2 when every failed point was bad input, else 1 (0 without failures)."""
    if not failures:
        return 0
    return 2 if all(item.get("bad_input") for item in failures) else 1


class SweepSummary(Callback):
    """Prints the failed points when a multirun ends (see the module docstring)."""

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        FAILED.clear()

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        sweep_dir = Path(str(config.hydra.sweep.dir))
        failures = read_failures(sweep_dir)
        FAILED[:] = failures
        if not failures:
            return
        total = len([p for p in sweep_dir.iterdir() if p.is_dir() and p.name.isdigit()]) \
            if sweep_dir.is_dir() else None
        swept = _swept_keys(OmegaConf.to_container(config.hydra.overrides.task, resolve=False))
        for item in failures:  # name a point by what the sweep varies
            varied = [o for o in item["overrides"] if o.split("=", 1)[0].lstrip("+~") in swept]
            item["overrides"] = varied or item["overrides"]
        print(summary_text(failures, total), file=sys.stderr)


def _swept_keys(overrides: list[str]) -> set[str]:
    """Keys the multirun sweeps over (``seed=0,1,2``, ``agent=hebbian,raahn``)."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    try:
        parsed = OverridesParser.create().parse_overrides([str(o) for o in overrides])
    except Exception:  # the summary only loses its brevity
        return set()
    return {o.key_or_group for o in parsed if o.is_sweep_override()}
