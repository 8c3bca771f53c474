"""Multiruns that continue past a failing point and say at the end which points failed.

In a multirun (``hebbrun -m ...``), a point that fails (bad input, a failed job, a disk
error, a bug) prints its one-line error, records itself in its Hydra job folder
(``<sweep dir>/<job number>/hebbrun-failed.json``) and returns, so the launcher goes on with
the other points; this works the same for the basic, joblib and submitit launchers, since
each point writes its own record wherever it ran. :class:`SweepSummary`, a Hydra callback
(``hydra.callbacks.sweep_summary`` in conf/config.yaml), reads the records when the sweep
ends, prints the summary and sets :data:`FAILED`; ``hebbrun``'s entry point then exits
with code 2 when every failure was bad input, else 1.

What a failed point gives the sweeper (hebbrun.engine.cli): a sweeper that only launches points
(basic: it has no ``direction``) gets NaN, which it ignores. A sweeper that optimises the
returned value (it has a ``direction``: Optuna) gets :class:`PointFailed` raised, so the
trial is marked failed and never enters the study as a number (optuna 2.x refuses NaN); a
complete run whose objective has no finite value is such a failed trial too (not recorded
as a failed point: the run itself is fine). Whether the sweep then goes on is the sweeper's
choice (Optuna: ``hydra.sweeper.max_failure_rate``, 0 by default; the tune presets set 1.0).
Should the sweeper stop the sweep (a failed trial over its rate, or Optuna at the end when
no trial completed), :func:`sweeper_stopped` still prints the failed points, then why it
stopped.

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
#: a point's own record in its Hydra job folder: ``{"state": "started" | "done", "pid"}``,
#: so that the sweeper can tell, after a worker process died, which points of the launch
#: ended and which must run again (hydra_plugins/hebbrun_sweeper)
POINT = "hebbrun-point.json"

#: failed points of the sweep that ended last in this process (filled by SweepSummary)
FAILED: list[dict[str, Any]] = []
#: the folder of the sweep running in this process (None when there is none)
SWEEP_DIR: Path | None = None
#: the keys that sweep varies (to name its points)
SWEPT: set[str] = set()


class PointFailed(RuntimeError):
    """Raised to a sweeper that optimises return values for a point without an objective
    value (see the module docstring); the message is the point's one-line error."""


def optimising(hydra_cfg: Any) -> bool:
    """Whether the multirun's sweeper optimises the returned values (it has a direction)."""
    node = hydra_cfg.get("sweeper") if hasattr(hydra_cfg, "get") else None
    return node is not None and node.get("direction") is not None


def record_failure(job_dir: Path, number: int, overrides: list[str], message: str,
                   bad_input: bool) -> None:
    """Record a failed point in its Hydra job folder."""
    job_dir.mkdir(parents=True, exist_ok=True)
    (job_dir / RECORD).write_text(json.dumps({
        "job": number, "overrides": overrides, "error": message, "bad_input": bad_input}))


def record_point(job_dir: Path, state: str, run_dir: Path | None = None) -> None:
    """Record that the point of ``job_dir`` started or ended (:data:`POINT`), with the run
    folder it made (for the end-of-sweep summary)."""
    import os

    job_dir.mkdir(parents=True, exist_ok=True)
    record = {"state": state, "pid": os.getpid()}
    if run_dir is not None:
        record["run_dir"] = str(run_dir)
    (job_dir / POINT).write_text(json.dumps(record))


def point_runs(sweep_dir: Path) -> list[Path]:
    """The run folders the sweep's finished points recorded, by job number."""
    runs = []
    for path in sorted(sweep_dir.glob(f"*/{POINT}"), key=lambda p: p.parent.name.zfill(8)):
        try:
            run_dir = json.loads(path.read_text()).get("run_dir")
        except (OSError, ValueError, AttributeError):
            continue
        if run_dir:
            runs.append(Path(run_dir))
    return runs


def end_text(sweep_dir: Path, failures: list[dict[str, Any]]) -> str:
    """The end-of-sweep lines: points run, complete and failed, and the next command (the
    report of the experiment folders the points wrote into)."""
    points = len([p for p in sweep_dir.iterdir() if p.is_dir() and p.name.isdigit()]) \
        if sweep_dir.is_dir() else 0
    runs = point_runs(sweep_dir) if sweep_dir.is_dir() else []
    folders = list(dict.fromkeys(str(run.parent) for run in runs))
    lines = [f"multirun: {points} point(s), {len(runs)} run(s), {len(failures)} failed; "
             f"sweep folder {sweep_dir}"]
    if folders:
        lines.append(f"next: hebbrun-report {' '.join(folders)}")
    return "\n".join(lines)


def point_state(job_dir: Path) -> str:
    """``failed`` (a failure record), ``done``, ``started`` or ``""`` (never started)."""
    if (job_dir / RECORD).is_file():
        return "failed"
    try:
        return str(json.loads((job_dir / POINT).read_text()).get("state", ""))
    except (OSError, ValueError, AttributeError):
        return ""


def clear_point(job_dir: Path) -> None:
    """Forget a point's records before it is launched (again)."""
    for name in (POINT, RECORD):
        try:
            (job_dir / name).unlink()
        except FileNotFoundError:
            pass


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
        global SWEEP_DIR
        FAILED.clear()
        SWEEP_DIR = Path(str(config.hydra.sweep.dir))
        swept = _swept_keys(OmegaConf.to_container(config.hydra.overrides.task, resolve=False))
        params = config.hydra.sweeper.get("params") if "sweeper" in config.hydra else None
        SWEPT.clear()
        SWEPT.update(swept | {str(key) for key in (params or {})})  # Optuna's search space

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        global SWEEP_DIR
        SWEEP_DIR = None
        sweep_dir = Path(str(config.hydra.sweep.dir))
        failures = _named(read_failures(sweep_dir))
        FAILED[:] = failures
        print(end_text(sweep_dir, failures), flush=True)
        if not failures:
            return
        total = len([p for p in sweep_dir.iterdir() if p.is_dir() and p.name.isdigit()]) \
            if sweep_dir.is_dir() else None
        print(summary_text(failures, total), file=sys.stderr)


def _named(failures: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Name each failed point by the overrides the sweep varies (all when none match)."""
    for item in failures:
        varied = [o for o in item["overrides"] if o.split("=", 1)[0].lstrip("+~") in SWEPT]
        item["overrides"] = varied or item["overrides"]
    return failures


def _swept_keys(overrides: list[str]) -> set[str]:
    """Keys the multirun sweeps over (``seed=0,1,2``, ``agent=hebbian,raahn``)."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    try:
        parsed = OverridesParser.create().parse_overrides([str(o) for o in overrides])
    except Exception:  # the summary only loses its brevity
        return set()
    return {o.key_or_group for o in parsed if o.is_sweep_override()}


def sweeper_stopped(err: BaseException) -> int:
    """The sweeper itself raised before the sweep ended (Optuna does when no trial completed:
    "No trials are completed yet"): print the points that failed so far and the sweeper's
    error in one line each; returns the exit code (1, or 2 when every failure was bad input)."""
    global SWEEP_DIR
    failures = _named(read_failures(SWEEP_DIR)) if SWEEP_DIR is not None and SWEEP_DIR.is_dir() \
        else []
    SWEEP_DIR = None
    FAILED[:] = failures
    if failures:
        print(summary_text(failures, None), file=sys.stderr)
    if isinstance(err, PointFailed):
        why = ("at a failed trial (Optuna goes on past failed trials with "
               "hydra.sweeper.max_failure_rate=1.0)")
        if not failures:  # a run without a finite objective: not listed above
            why += f": {err}"
    else:
        why = f"{type(err).__name__}: {(str(err).strip().splitlines() or [''])[0]}"
    print(f"hebbrun: error: the sweeper stopped {why}" if isinstance(err, PointFailed)
          else f"hebbrun: error: the sweeper stopped: {why}", file=sys.stderr)
    return exit_code(failures) or 1
