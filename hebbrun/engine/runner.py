"""Execute an experiment: batches of repeats per arm, in-process or over worker processes.

Work unit: a *batch* = contiguous pending repeats of one arm (``runner.batch_size``, 0 = all
pending repeats of the arm). Batches run in this process (``runner.workers=1``) or in a pool
of worker processes that die with this one (hebbrun.engine.workers). A protocol yields each repeat
as it finishes and the process that ran it stores the part at once (results.write_part),
so ``kill -9`` loses only repeats in progress. Because every repeat draws from its own
counter-based stream (hebbrun.core.rng), how repeats are batched or distributed over workers
does not change any number.

Order of a run (:func:`start_or_resume`): every check first (config, input files, results
folder; for a resume also the recorded inputs, the code and whether another process runs
it), then the run folder, the lock (hebbrun.engine.lock), the jobs, the CSVs. Bad input is a
:class:`~hebbrun.core.config.ConfigError` raised before anything is created.
"""

from __future__ import annotations

import functools
import hashlib
import logging
import math
import os
import shutil
import signal
import sys
import tempfile
import threading
import time
import traceback
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numba
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException
from tqdm.auto import tqdm

from hebbrun.core.config import ConfigError
from hebbrun.engine import requeue, results
from hebbrun.engine.experiment import Experiment, build_experiment, job_seed
from hebbrun.engine.lock import RunLock, check_not_live
from hebbrun.engine.messages import MAX_LINE, one_line, seed_list, spans
from hebbrun.engine.progress import ProgressLog, numba_note
from hebbrun.engine.tracking import Tracking, check_loggers, default_mlflow_uri
from hebbrun.engine.workers import WorkerDied, WorkerPool
from hebbrun.protocols.base import Arm, Job, Protocol

log = logging.getLogger("hebbrun")

THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
                    "NUMBA_NUM_THREADS")
#: runner keys a resume takes from its own command line (the rest is the run's)
RESUME_RUNNER_KEYS = ("workers", "batch_size", "progress", "threads", "dry_run",
                      "allow_changed_code", "progress_interval", "loggers", "mlflow_uri")


class RunError(RuntimeError):
    """A failure inside a job, naming the arm and the seeds it ran (one line); ``details``
    holds the traceback, written to run.log."""

    def __init__(self, message: str, details: str = "") -> None:
        super().__init__(message, details)  # both survive pickling (worker processes)
        self.message = message
        self.details = details

    def __str__(self) -> str:
        return self.message


class RunInterrupted(KeyboardInterrupt):
    """The run was stopped by Ctrl-C or SIGTERM; its manifest says ``interrupted``.

    Attributes:
        run_dir: the run folder (resume it with ``runner.resume=<run_dir>``).
        signal_name: ``SIGINT`` or ``SIGTERM``.
    """

    def __init__(self, signal_name: str, run_dir: Path | None = None) -> None:
        super().__init__(signal_name)
        self.signal_name = signal_name
        self.run_dir = run_dir


@dataclass
class Batch:
    """Pending repeats of one arm that run together in one process.

    Holds the repeat numbers only; the jobs (with their seed streams) are made where the
    batch runs, so a plan never holds a seed stream per repeat of a huge run."""

    arm: Arm
    repeats: Sequence[int]
    root_seed: int

    @property
    def jobs(self) -> list[Job]:
        """The batch's jobs with their seed streams (hebbrun.engine.experiment.job_seed)."""
        return [Job(arm=self.arm, repeat=r, seed=job_seed(self.root_seed, self.arm.name, r))
                for r in self.repeats]

    @property
    def label(self) -> str:
        first, last = self.repeats[0], self.repeats[-1]
        span = f"{first}" if len(self.repeats) == 1 else f"{first}-{last}"
        return f"arm '{self.arm.name}' repeats {span}"


#: share of the machine's memory the batches running at once may plan to use (the rest is
#: the interpreters, the envs, numba's caches and whatever else runs on the machine)
MEMORY_SHARE = 0.5


def machine_memory() -> int:
    """The machine's physical memory in bytes (os.sysconf; 0 when it cannot say)."""
    try:
        return int(os.sysconf("SC_PAGE_SIZE")) * int(os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return 0


def gib(n_bytes: float) -> str:
    """A size for a message: ``17.34 GiB``, ``363.3 MiB``, ``12.0 KiB`` or ``512 bytes``."""
    for unit, scale, digits in (("GiB", 2**30, 2), ("MiB", 2**20, 1), ("KiB", 2**10, 1)):
        if n_bytes >= scale:
            return f"{n_bytes / scale:.{digits}f} {unit}"
    return f"{int(n_bytes)} bytes"


def learner_bytes(arm: Arm, batch_size: int) -> int:
    """What the arm's learner plans to allocate for a batch of ``batch_size`` seeds
    (``Learner.planned_bytes``; 0 for a learner that does not say, and for an agent without
    a registered learner, which a protocol drives in its own way)."""
    from hebbrun.agents.base import AGENTS, Learner
    from hebbrun.core.declarations import env_declaration

    cls = AGENTS.get(str(arm.agent.name))
    if cls is None or cls.planned_bytes.__func__ is Learner.planned_bytes.__func__:
        return 0
    return int(cls.planned_bytes(arm.agent, env_declaration(arm.env), int(batch_size)))


def planned_bytes(arm: Arm, batch_size: int, protocol: Protocol | None = None) -> int:
    """The planned memory of a batch: the learner's plus the protocol's own
    (``Protocol.planned_bytes``: recorded trajectories)."""
    held = protocol.planned_bytes(arm, int(batch_size)) if protocol is not None else 0
    return learner_bytes(arm, batch_size) + int(held)


def pending_repeats(experiment: Experiment, arm: Arm, done: set[int]) -> Sequence[int]:
    """The repeats of ``arm`` without an intact part, as a range when none is done."""
    everything = range(experiment.repeats)
    return everything if not done else [r for r in everything if r not in done]


@dataclass
class Plan:
    """How the pending jobs run: the batches, the worker processes, and what the planning
    changed (lines for the dry run and run.log)."""

    batches: list[Batch]
    workers: int
    notes: list[str]


def plan_run(experiment: Experiment, done: dict[str, set[int]] | None = None) -> Plan:
    """Split the pending jobs of each arm into batches and choose the worker processes.

    A batch holds at most ``runner.batch_size`` repeats (0: all pending repeats of the arm,
    spread over the workers), and at most what fits the memory a worker may use (the
    learner's ``planned_bytes`` against :data:`MEMORY_SHARE` of the machine's memory over
    the workers): a batch that would not fit is made smaller, which changes no number.
    There are never more workers than batches.

    Raises:
        ConfigError: even one seed of an arm plans more memory than a worker may use.
    """
    done = done or {arm.name: set() for arm in experiment.arms}
    runner = experiment.runner
    pending = {arm.name: pending_repeats(experiment, arm, done[arm.name])
               for arm in experiment.arms}
    n_pending = sum(len(v) for v in pending.values())
    workers = max(1, min(runner.workers, n_pending))
    memory = machine_memory()
    budget = memory * MEMORY_SHARE / workers if memory else float("inf")
    batches, notes = [], []
    for arm in experiment.arms:
        repeats = pending[arm.name]
        if not repeats:
            continue
        size = runner.batch_size or len(repeats)
        if workers > 1 and not runner.batch_size:
            # spread an arm over the workers rather than one huge batch on one core
            size = max(1, -(-len(repeats) // workers))
        size = min(size, len(repeats))
        fitting = _fitting_batch(arm, size, budget, memory, workers, experiment.protocol)
        if fitting < size:
            notes.append(f"runner.batch_size: arm '{arm.name}': a batch of {size:,} seeds "
                         f"plans {gib(planned_bytes(arm, size, experiment.protocol))}, more "
                         f"than the "
                         f"{gib(budget)} a worker may use; lowered to {fitting:,}")
            size = fitting
        for start in range(0, len(repeats), size):
            batches.append(Batch(arm=arm, repeats=repeats[start:start + size],
                                 root_seed=experiment.root_seed))
    workers = max(1, min(workers, len(batches)))
    if workers < runner.workers:
        notes.append(f"runner.workers: {runner.workers} capped at {workers} (one worker per "
                     f"batch: {len(batches)} batch(es) of {n_pending:,} pending job(s))")
    return Plan(batches=batches, workers=workers, notes=notes)


def _fitting_batch(arm: Arm, size: int, budget: float, memory: int, workers: int,
                   protocol: Protocol | None = None) -> int:
    """The largest batch of at most ``size`` seeds whose planned memory fits ``budget``
    (planned memory grows with the batch); ConfigError when not even one seed fits."""
    if planned_bytes(arm, size, protocol) <= budget:
        return size
    one = planned_bytes(arm, 1, protocol)
    if one > budget:
        limit = (f"more than the {gib(budget)} a worker may use ({MEMORY_SHARE:.0%} of this "
                 f"machine's {gib(memory)} over {workers} worker(s))")
        recorded = one - learner_bytes(arm, 1)
        if recorded > 0:
            raise ConfigError(
                f"protocol.record_repeats: arm '{arm.name}': one seed plans {gib(one)} "
                f"(agent '{arm.agent.name}' {gib(one - recorded)}, its recorded trajectory "
                f"{gib(recorded)}), {limit}; record fewer repeats (0: none)")
        raise ConfigError(f"agent: arm '{arm.name}': one seed of agent '{arm.agent.name}' "
                          f"plans {gib(one)}, {limit}")
    low, high = 1, size  # planned(low) fits, planned(high) does not
    while high - low > 1:
        middle = (low + high) // 2
        if planned_bytes(arm, middle, protocol) <= budget:
            low = middle
        else:
            high = middle
    return low


def run_batch(run_dir: str, protocol_cfg: dict, batch: Batch, show_progress: bool,
              position: int = 0, notify: Callable[[int], None] | None = None,
              tracking: Tracking | None = None, save_agents: int | None = None,
              quiet_progress: Callable[..., Any] | None = None) -> int:
    """Run one batch and store each finished repeat; returns the number stored.

    ``notify(1)`` is called after each stored repeat. ``tracking`` streams the stored rows
    to the loggers (hebbrun.engine.tracking); ``save_agents`` keeps the final learner state
    of the first N repeats only (None: all); ``quiet_progress`` makes the bars when none is
    drawn (hebbrun.engine.progress counts them for the log lines). Raises RunError naming
    the arm and seeds when the protocol fails, StorageError (unwrapped) when a part cannot
    be written.
    """
    from hebbrun.core import registry
    from hebbrun.protocols.base import PROTOCOLS

    registry.load_all()
    protocol = PROTOCOLS[protocol_cfg["name"]](OmegaConf.create(protocol_cfg))
    seeds = {job.repeat: job.seed_entropy for job in batch.jobs}

    def progress(iterable=None, **kwargs):
        if quiet_progress is not None and not show_progress:
            return quiet_progress(iterable, **kwargs)
        kwargs.setdefault("leave", False)
        kwargs.setdefault("position", position)
        kwargs.setdefault("dynamic_ncols", True)
        kwargs.setdefault("mininterval", 0.5)
        return tqdm(iterable, disable=not show_progress, **kwargs)

    stored = 0
    try:
        with numba_note():  # the first compile of this process says so
            for result in protocol.run(batch.arm, batch.jobs, progress):
                if save_agents is not None and result.repeat >= save_agents:
                    result.agent_state = None  # runner.save_agents: the first N repeats only
                results.write_part(Path(run_dir), batch.arm.name, seeds[result.repeat], result)
                if tracking is not None:
                    tracking.log_repeat(batch.arm.name, result.repeat, seeds[result.repeat],
                                        result.episodes, result.tables)
                if result.message:
                    level = (logging.INFO if result.run.get("status") == "complete"
                             else logging.WARNING)
                    logging.getLogger("hebbrun").log(
                        level, "arm '%s' repeat %d (seed %s): %s", batch.arm.name,
                        result.repeat, seeds[result.repeat], result.message)
                stored += 1
                if notify is not None:
                    notify(1)
    except results.StorageError:
        raise
    except Exception as err:  # report which arm/seeds failed, then let the caller stop
        reason = one_line((str(err).strip().splitlines() or [""])[0], MAX_LINE // 2)
        raise RunError(f"{batch.label} ({seed_list(list(seeds.values()))}) failed: "
                       f"{type(err).__name__}: {reason}", traceback.format_exc()) from err
    return stored


@contextmanager
def _worker_environment(threads: int):
    """Environment inherited by spawned workers: BLAS and numba limited to ``threads``.

    Set before the workers start because numpy and numba read these at import time.
    """
    saved = {name: os.environ.get(name) for name in THREAD_VARIABLES}
    for name in THREAD_VARIABLES:
        os.environ[name] = str(threads)
    try:
        yield
    finally:
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


@contextmanager
def _sigterm_as_interrupt() -> Iterator[None]:
    """SIGTERM raises RunInterrupted (so the manifest records ``interrupted`` and workers
    stop), unless someone else handles SIGTERM already (submitit does) or this is not the
    main thread. A second SIGTERM kills at once."""
    if (threading.current_thread() is not threading.main_thread()
            or signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL):
        yield
        return

    def handler(signum, frame):
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        raise RunInterrupted("SIGTERM")

    signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_DFL)


def _configure_log(run_dir: Path) -> logging.Handler:
    handler = logging.FileHandler(run_dir / "run.log")
    handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(message)s"))
    logging.getLogger("hebbrun").addHandler(handler)
    logging.getLogger("hebbrun").setLevel(logging.INFO)
    return handler


def show_progress(experiment: Experiment) -> bool:
    """Progress bars only when asked for and stderr is a terminal (no escape codes in logs)."""
    return bool(experiment.runner.progress) and sys.stderr.isatty()


def dry_run_text(experiment: Experiment, done: dict[str, set[int]] | None = None,
                 run_dir: Path | None = None, plan: Plan | None = None) -> str:
    """The jobs of an experiment and the ticks/steps they will simulate, as a table; for a
    resume (``done``: the repeats with an intact part) only the missing jobs; then what the
    planning (:func:`plan_run`) changed. Counts and spans only: nothing per repeat."""
    done = done or {arm.name: set() for arm in experiment.arms}
    plan = plan or plan_run(experiment, done)
    missing = {arm.name: experiment.repeats - len(done[arm.name]) for arm in experiment.arms}
    n_missing = sum(missing.values())
    total_jobs = len(experiment.arms) * experiment.repeats
    head = (f"resume {run_dir}: {n_missing:,} of {total_jobs:,} jobs missing; "
            if run_dir is not None else "")
    lines = [f"{head}experiment {experiment.name}: protocol {experiment.protocol.name}, "
             f"{len(experiment.arms)} arm(s) x {experiment.repeats:,} repeat(s), "
             f"root seed {experiment.root_seed}",
             f"{'arm':<24} {'agent':<14} {'modulation':<16} {'env':<28} {'repeats':>7} "
             f"{'ticks/repeat':>13} {'ticks':>14}"]
    total = 0
    for arm in experiment.arms:
        budget = experiment.protocol.budget(arm)
        ticks = budget * missing[arm.name]
        total += ticks
        env = str(arm.env.name) + (f"({arm.env.track})" if "track" in arm.env else "")
        lines.append(f"{arm.name:<24} {arm.agent.name:<14} {arm.modulation.name:<16} {env:<28} "
                     f"{missing[arm.name]:>7,} {budget:>13,} {ticks:>14,}")
    if run_dir is not None:
        for arm in experiment.arms:
            if missing[arm.name]:
                repeats = pending_repeats(experiment, arm, done[arm.name])
                lines.append(f"missing: arm '{arm.name}' repeats {_spans(repeats)}")
    lines.extend(plan.notes)
    lines.append(f"plan: {len(plan.batches):,} batch(es) on {plan.workers} worker(s)")
    lines.append(f"total: {n_missing} jobs, at most {total:,} ticks")
    return "\n".join(lines)


#: spans named one by one in the dry run; more are summarised
MAX_SPANS = 12


def _spans(values: Sequence[int]) -> str:
    """``0-2, 5, 7-8`` for [0, 1, 2, 5, 7, 8]; a range in one span; at most
    :data:`MAX_SPANS` spans (then how many more)."""
    if isinstance(values, range):
        return "" if not values else (f"{values[0]}" if len(values) == 1
                                      else f"{values[0]}-{values[-1]}")
    text = spans(values).split(", ")
    if len(text) <= MAX_SPANS:
        return ", ".join(text)
    return f"{', '.join(text[:MAX_SPANS])}, ... ({len(text) - MAX_SPANS:,} spans more)"


def arm_seeds(experiment: Experiment) -> dict[str, dict[int, str]]:
    """Per arm (experiment order), each repeat's seed identity."""
    return {arm.name: {job.repeat: job.seed_entropy for job in experiment.jobs(arm)}
            for arm in experiment.arms}


def execute(experiment: Experiment, run_dir: Path, done: dict[str, set[int]],
            on_stored: Callable[[int], None] = lambda n: None,
            on_csvs: Callable[[dict[str, str]], None] = lambda digests: None
            ) -> list[dict[str, Any]]:
    """Run every (arm, repeat) of ``experiment`` not in ``done`` into ``run_dir``, then
    write the CSVs from all parts (``on_csvs`` gets their sha256 by file name); returns the
    parts (results.read_parts)."""
    runner = experiment.runner
    plan = plan_run(experiment, done)
    batches, workers = plan.batches, plan.workers
    for note in plan.notes:
        log.info("%s", note)
    total_jobs = len(experiment.arms) * experiment.repeats
    already = sum(len(v) for v in done.values())
    protocol_cfg = OmegaConf.to_container(experiment.protocol.cfg, resolve=True)
    show = show_progress(experiment)
    log.info("run %s: %d of %d jobs pending in %d batch(es), %d worker(s)", run_dir,
             total_jobs - already, total_jobs, len(batches), workers)
    overall = tqdm(total=total_jobs, initial=already, desc=f"{experiment.name} jobs",
                   unit="job", disable=not show, dynamic_ncols=True)
    # outside a terminal: a log line per runner.progress_interval instead of the bars
    lines = ProgressLog(total_jobs, already, runner.progress_interval) \
        if runner.progress and not show else None
    tracking = run_tracking(experiment, run_dir)
    keep = save_agents_limit(runner.save_agents)

    def stored(n: int) -> None:
        overall.update(n)
        if lines is not None:
            lines.stored(n)
        on_stored(n)

    try:
        with lines if lines is not None else _nothing():
            if workers == 1:
                if runner.threads:
                    numba.set_num_threads(min(runner.threads, numba.config.NUMBA_NUM_THREADS))
                for batch in batches:
                    overall.set_postfix_str(batch.label)
                    quiet = lines.factory(len(batch.repeats)) if lines is not None else None
                    run_batch(str(run_dir), protocol_cfg, batch, show, 1, notify=stored,
                              tracking=tracking, save_agents=keep, quiet_progress=quiet)
            elif batches:
                threads = runner.threads or max(1, (os.cpu_count() or 1) // workers)
                task = functools.partial(run_batch, tracking=tracking, save_agents=keep)
                tasks = [(task, (str(run_dir), protocol_cfg, batch, show, 1 + i % workers))
                         for i, batch in enumerate(batches)]
                with _worker_environment(threads), WorkerPool(workers) as pool:
                    try:
                        pool.run(tasks, [batch.label for batch in batches],
                                 on_progress=stored)
                    except WorkerDied as err:
                        raise RunError(str(err)) from err
    finally:
        overall.close()
    parts = results.read_parts(run_dir, arm_seeds(experiment))
    contract = experiment.protocol.contract
    digests = results.write_csvs(run_dir, parts, tuple(contract.episodes),
                                 tuple(contract.runs),
                                 {name: tuple(table) for name, table in contract.tables.items()})
    on_csvs(digests)
    return parts


@contextmanager
def _nothing() -> Iterator[None]:
    yield


def save_agents_limit(spec: Any) -> int | None:
    """``runner.save_agents`` as the number of repeats per arm whose final learner state is
    saved (None: all). ConfigError unless ``all``, ``none`` or a whole number >= 0."""
    text = str(spec).strip().lower()
    if text == "all":
        return None
    if text == "none":
        return 0
    if text.isdigit():
        return int(text)
    raise ConfigError(f"runner.save_agents: '{spec}' is not all, none or a number of repeats "
                      "(the first N of each arm)")


def check_runner(experiment: Experiment) -> None:
    """The runner keys no schema can check (before anything is created): the loggers are
    known and installed, ``save_agents`` is all / none / N."""
    check_loggers(experiment.runner.loggers)
    save_agents_limit(experiment.runner.save_agents)


def run_tracking(experiment: Experiment, run_dir: Path) -> Tracking | None:
    """The loggers of a run (None without ``runner.loggers``), tagged with the commit of
    the code running now (the run's, or the resume's)."""
    loggers = check_loggers(experiment.runner.loggers)
    if not loggers:
        return None
    manifest = results.read_manifest(run_dir)
    git = ((manifest.get("resumed") or [{}])[-1].get("git") if manifest.get("resumed")
           else manifest.get("git")) or {}
    root = run_dir.parent.parent
    return Tracking(loggers=loggers, run_dir=str(run_dir), experiment=experiment.name,
                    commit=str(git.get("commit") or "unknown"),
                    mlflow_uri=experiment.runner.mlflow_uri or default_mlflow_uri(root))


# --------------------------------------------------------------------------- checks


def results_root(experiment: Experiment, cwd: Path) -> Path:
    """The results folder of an experiment (``runner.results_dir`` resolved against cwd)."""
    root = Path(experiment.runner.results_dir).expanduser()
    return root if root.is_absolute() else cwd / root


def check_results_dir(root: Path, experiment_name: str) -> None:
    """Raise ConfigError unless a run folder can be created in ``root/experiment_name``.

    Probes by creating and removing a hidden folder in the deepest existing ancestor, so
    the check sees exactly what creating the run folder will meet (a file in the way, a
    read-only folder, ``/proc``); nothing is left behind.
    """
    target = root / experiment_name
    existing = target
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    where = "experiment_name" if existing == target else "runner.results_dir"
    if not existing.is_dir():
        raise ConfigError(f"{where}: {existing} is not a folder")
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".hebbrun-probe-", dir=existing))
    except OSError as err:
        raise ConfigError(f"runner.results_dir: {root} is not writable (cannot create a "
                          f"folder in {existing}: {err.strerror or err})") from None


def resume_override_problem(overrides: Sequence[str]) -> str | None:
    """The refusal for command-line overrides a resume cannot honour, or None.

    Applies only when the resume itself was asked for on the command line
    (``runner.resume=...``): the run's saved config.yaml is what resumes, so any other
    override than ``runner.*`` would be silently dropped. (A requeued cluster job that sets
    ``runner.resume`` itself repeats its own overrides, which are the run's.)
    """
    keys = [_override_key(item) for item in overrides]
    if "runner.resume" not in keys:
        return None
    refused = [key for key in keys if not key.startswith("runner.")]
    if not refused:
        return None
    return (f"{', '.join(refused)}: a resume takes only runner.* overrides (the run's "
            "config.yaml is what resumes; start a new run to change "
            f"{'it' if len(refused) == 1 else 'them'})")


def _override_key(override: str) -> str:
    key = override.split("=", 1)[0].lstrip("+~")
    return key.replace("/", ".")


def check_inputs(manifest: dict[str, Any], experiment: Experiment, cwd: Path) -> None:
    """Raise ConfigError when an input file of the rebuilt experiment differs from the run's
    (another resolved path, other content, an input more or fewer)."""
    recorded = manifest.get("inputs")
    if recorded is None:
        raise ConfigError("runner.resume: the run's manifest records no inputs (made by an "
                          "older hebbrun), so a resume cannot check them; start a new run")
    started_in = manifest.get("cwd", "?")
    for arm in experiment.arms:
        before = recorded.get(arm.name, {})
        for key in sorted(set(before) | set(arm.inputs)):
            old, new = before.get(key), arm.inputs.get(key)
            if old is None or new is None:
                raise ConfigError(f"{key}: {'not an' if old is None else 'no longer an'} "
                                  "input of the run")
            if old["path"] != new["path"]:
                raise ConfigError(f"{key}: '{new.get('spec', new['path'])}' resolves to "
                                  f"{new['path']} from {cwd}, the run used {old['path']} "
                                  f"(resume from {started_in})")
            if old["sha256"] != new["sha256"]:
                raise ConfigError(f"{key}: {new['path']} changed since the run started "
                                  f"(sha256 {old['sha256'][:12]} -> {new['sha256'][:12]})")


def check_config_unchanged(manifest: dict[str, Any], run_dir: Path, config: bytes) -> None:
    """Raise ConfigError unless ``config`` (the bytes of the run's config.yaml) is what the
    run started with (the manifest's ``config_sha256``): a resume never runs the missing
    repeats with another config than the finished ones."""
    recorded = manifest.get("config_sha256")
    if recorded is None:
        raise ConfigError("runner.resume: the run's manifest records no config_sha256 (made "
                          "by an older hebbrun), so a resume cannot check config.yaml; start "
                          "a new run")
    actual = hashlib.sha256(config).hexdigest()
    if actual != recorded:
        raise ConfigError(f"config.yaml: {run_dir / 'config.yaml'} changed since the run "
                          f"started (sha256 {str(recorded)[:12]} -> {actual[:12]}); a resume "
                          "never mixes configs: restore it, or start a new run")


def code_changes(manifest: dict[str, Any], code: dict[str, Any]) -> list[str]:
    """What differs between the code a run recorded and ``code`` (results.code_state):
    the source sha256 (with the commits), package versions."""
    changes = []
    if manifest.get("code_sha256") != code["code_sha256"]:
        before = (manifest.get("git") or {}).get("commit") or "?"
        after = code["git"].get("commit") or "?"
        dirty = " (uncommitted edits)" if code["git"].get("dirty") else ""
        changes.append(f"hebbrun source {str(manifest.get('code_sha256'))[:12]} -> "
                       f"{code['code_sha256'][:12]}, commit {before[:10]} -> "
                       f"{after[:10]}{dirty}")
    old_packages = manifest.get("packages") or {}
    for name, version in code["packages"].items():
        if old_packages.get(name) != version:
            changes.append(f"{name} {old_packages.get(name)} -> {version}")
    return changes


# --------------------------------------------------------------------------- run


def _contract(experiment: Experiment) -> dict[str, Any]:
    """What the manifest records of the protocol: its name and its contract (the columns and
    types of the CSVs, headline, binary columns, rules; data only), which the report reads."""
    protocol = experiment.protocol
    return {"protocol": protocol.name, "contract": protocol.contract.to_manifest()}


def start_or_resume(cfg: DictConfig, cwd: Path, overrides: Sequence[str] | None = None,
                    sweep: dict[str, Any] | None = None, echo: bool = False) -> Path | None:
    """Validate ``cfg``, then run it (fresh folder, or the resumed one). Returns the run dir
    (None for a dry run).

    Args:
        cfg: a composed config (for a resume only ``runner`` matters).
        cwd: the directory hebbrun was started in (relative paths resolve there).
        overrides: the command-line overrides (checked for a resume).
        sweep: for a point of a multirun, ``{"sweeper", "direction", "job", "dir"}``,
            recorded in the manifest of a new run (hebbrun.engine.objective).
        echo: also print the end-of-run summary (hebbrun.engine.summary) on stdout, as the
            ``hebbrun`` command and ``hebbrun.run`` do; it always ends run.log.

    Raises:
        ConfigError: bad input (nothing is created).
        RunError: a job failed (the manifest says ``failed``; finished repeats are kept).
        results.StorageError: a file could not be written (``failed``, no temporary files).
        RunInterrupted: Ctrl-C or SIGTERM (``interrupted``; resumable).
    """
    cwd = Path(cwd)
    runner_cfg = cfg.get("runner") or {}
    if runner_cfg.get("resume"):
        return _resume(cfg, cwd, overrides or [], echo)
    experiment = build_experiment(cfg, cwd)
    check_runner(experiment)
    root = results_root(experiment, cwd)
    check_results_dir(root, experiment.name)
    plan = plan_run(experiment)  # ConfigError: a batch cannot fit this machine's memory
    if experiment.runner.dry_run:
        print(dry_run_text(experiment, plan=plan))
        return None
    code = results.code_state(cwd)
    seeds = {f"{arm}/{repeat}": seed for arm, by_repeat in arm_seeds(experiment).items()
             for repeat, seed in by_repeat.items()}
    inputs = {arm.name: arm.inputs for arm in experiment.arms}
    manifest = results.new_manifest(experiment.name, experiment.root_seed, seeds, cwd, inputs,
                                    code, _contract(experiment))
    if sweep is not None:
        manifest["sweep"] = dict(sweep)
    try:
        run_dir = results.create_run_dir(root, experiment.name)
    except OSError as err:
        raise results.StorageError(f"{root / experiment.name}: cannot create a run folder "
                                   f"({err.strerror or err})") from err
    config_text = OmegaConf.to_yaml(experiment.config, resolve=True)
    # what a resume compares config.yaml with: it resumes this config or nothing
    manifest["config_sha256"] = results.sha256_text(config_text)
    try:
        results.write_text_atomic(run_dir / "config.yaml", config_text)
        lock = RunLock.acquire(run_dir, manifest)
    except BaseException:  # nothing of the run exists yet: leave no half-made folder
        shutil.rmtree(run_dir, ignore_errors=True)
        raise
    done = {arm.name: set() for arm in experiment.arms}
    return _run_holding(experiment, run_dir, lock, done, echo=echo)


def _resume(cfg: DictConfig, cwd: Path, overrides: Sequence[str], echo: bool) -> Path | None:
    run_dir = Path(str(cfg.runner.resume)).expanduser()
    run_dir = run_dir if run_dir.is_absolute() else cwd / run_dir
    if not (run_dir / "manifest.json").is_file() or not (run_dir / "config.yaml").is_file():
        raise ConfigError(f"runner.resume: {run_dir} is not a hebbrun run folder "
                          "(no manifest.json and config.yaml)")
    try:
        manifest = results.read_manifest(run_dir)
        config_bytes = (run_dir / "config.yaml").read_bytes()
    except (OSError, ValueError) as err:
        raise ConfigError(f"runner.resume: {run_dir}: unreadable manifest.json or "
                          f"config.yaml ({str(err).splitlines()[0]})") from None
    if not isinstance(manifest, dict):
        raise ConfigError(f"runner.resume: {run_dir / 'manifest.json'}: not a JSON object")
    if manifest.get("status") == "complete":
        raise ConfigError(f"runner.resume: {run_dir} is complete; a finished run is never "
                          "re-run (start a new run instead)")
    check_config_unchanged(manifest, run_dir, config_bytes)
    try:
        saved = OmegaConf.create(config_bytes.decode())
    except (UnicodeDecodeError, ValueError, OmegaConfBaseException) as err:
        raise ConfigError(f"runner.resume: {run_dir / 'config.yaml'}: unreadable "
                          f"({one_line(str(err).splitlines()[0])})") from None
    problem = resume_override_problem(overrides)
    if problem:
        raise ConfigError(problem)
    # the saved experiment is what resumes; only how to run it may change
    how = {key: cfg.runner[key] for key in RESUME_RUNNER_KEYS if key in cfg.runner}
    saved.runner = OmegaConf.merge(saved.get("runner") or {}, how)
    saved.runner.resume = None
    experiment = build_experiment(saved, cwd)
    check_runner(experiment)
    check_inputs(manifest, experiment, cwd)
    code = results.code_state(cwd)
    changes = code_changes(manifest, code)
    if changes and not experiment.runner.allow_changed_code:
        raise ConfigError(f"runner.resume: the code differs from the run's ({'; '.join(changes)});"
                          " runner.allow_changed_code=true resumes anyway")
    check_not_live(run_dir, manifest)
    seeds = arm_seeds(experiment)
    done, bad = {}, []
    for arm in experiment.arms:
        done[arm.name], damaged = results.scan_parts(run_dir, arm.name, seeds[arm.name])
        bad.extend(damaged)
    plan = plan_run(experiment, done)  # ConfigError: a batch cannot fit the memory
    if experiment.runner.dry_run:
        for path, problem in bad:
            print(f"hebbrun: {path}: {problem}; its repeat would be re-run", file=sys.stderr)
        print(dry_run_text(experiment, done, run_dir, plan))
        return None
    lock = RunLock.acquire(run_dir, manifest)
    recorded = {} if "contract" in manifest else _contract(experiment)  # run before contracts
    entry = {"at": results.utc_now(), "host": lock.manifest["lock"]["host"],
             "pid": os.getpid(), "cwd": str(cwd), "git": code["git"],
             "code_sha256": code["code_sha256"], "code_changes": changes}
    try:
        lock.update(status="running", error=None, finished=None,
                    resumed=[*manifest.get("resumed", []), entry], **recorded)
    except BaseException:
        lock.release()
        raise
    return _run_holding(experiment, run_dir, lock, done, bad, changes, resumed=True, echo=echo)


def _run_holding(experiment: Experiment, run_dir: Path, lock: RunLock,
                 done: dict[str, set[int]], bad: Sequence[tuple[Path, str]] = (),
                 changes: Sequence[str] = (), resumed: bool = False,
                 echo: bool = False) -> Path:
    """Run the pending jobs of a held run folder and record how it ended."""
    handler = _configure_log(run_dir)
    print(f"hebbrun: run folder {run_dir}", file=sys.stderr)
    started = time.perf_counter()
    counter = _JobCounter(lock, sum(len(v) for v in done.values()))
    try:
        with _sigterm_as_interrupt():
            _prepare_folder(run_dir, bad, changes)
            parts = execute(experiment, run_dir, done, counter.stored,
                            lambda digests: lock.set(csvs=digests))
            lock.set(agents=results.saved_agents(parts))
    except BaseException as err:
        stopped = _record_stop(err, run_dir, lock, counter.jobs_done, handler)
        if stopped is not err:
            raise stopped from None
        raise
    wall_time = round(time.perf_counter() - started, 3)
    try:
        lock.release(**_completion(experiment, parts, lock, wall_time))
        _end_summary(experiment, run_dir, wall_time, resumed, handler, echo)
    finally:
        _close_log(handler)
    return run_dir


class _JobCounter:
    """Counts the stored repeats into the manifest's ``jobs_done`` as they are stored."""

    def __init__(self, lock: RunLock, jobs_done: int) -> None:
        self.lock = lock
        self.jobs_done = jobs_done

    def stored(self, n: int) -> None:
        self.jobs_done += n
        self.lock.set(jobs_done=self.jobs_done)


def _prepare_folder(run_dir: Path, bad: Sequence[tuple[Path, str]],
                    changes: Sequence[str]) -> None:
    """Before any job: note the run for a requeue, log a changed code, set damaged parts
    aside and remove what interrupted writes left."""
    requeue.record_run_dir(run_dir)  # a requeued cluster job resumes this folder
    if changes:
        log.warning("resuming with changed code (runner.allow_changed_code=true): %s",
                    "; ".join(changes))
    for path, problem in bad:
        log.warning("%s: %s; its repeat is re-run (the file is kept as %s)", path,
                    problem, results.set_aside(path).name)
    for tmp in results.remove_temporary_files(run_dir):
        log.info("removed %s (left by an interrupted write)", tmp)


def _record_stop(err: BaseException, run_dir: Path, lock: RunLock, jobs_done: int,
                 handler: logging.Handler) -> BaseException:
    """Record in the manifest and run.log why the run stopped before the end (``failed``,
    or ``interrupted``: resumable); returns the exception to raise (a KeyboardInterrupt
    becomes :class:`RunInterrupted` naming the run folder)."""
    # SystemExit: e.g. submitit ending a cluster job at its time limit or on preemption
    # after requeueing it; the run is resumable, not failed (hebbrun.engine.requeue resumes it)
    status = "interrupted" if isinstance(err, (KeyboardInterrupt, SystemExit)) else "failed"
    message = one_line(str(err).splitlines()[0]) if str(err) else type(err).__name__
    if isinstance(err, KeyboardInterrupt):
        err = RunInterrupted(getattr(err, "signal_name", "SIGINT"), run_dir)
        message = f"interrupted by {err.signal_name}"
    elif isinstance(err, SystemExit):
        message = (f"interrupted: the process exited (code {err.code}), e.g. a cluster job "
                   "stopped at its time limit or preempted")
    try:
        lock.release(status=status, error=message, jobs_done=jobs_done)
    except results.StorageError as write_error:  # e.g. the disk is still full
        log.error("manifest not updated: %s", write_error)
    log.error("run %s: %s", status, message)
    if getattr(err, "details", ""):  # the traceback into run.log only
        handler.handle(log.makeRecord(log.name, logging.ERROR, __file__, 0, "%s",
                                      (err.details.rstrip(),), None))
    _close_log(handler)
    return err


def _completion(experiment: Experiment, parts: Sequence[dict[str, Any]], lock: RunLock,
                wall_time: float) -> dict[str, Any]:
    """The manifest fields of a complete run: status, end, wall time, the objective."""
    end: dict[str, Any] = {"status": "complete", "finished": results.utc_now(),
                           "jobs_done": lock.manifest["jobs_total"], "wall_time_s": wall_time}
    if experiment.objective is not None:
        value = experiment.objective.value({"arm": p["arm"], **p["run"]} for p in parts)
        end["objective"] = {"spec": str(experiment.objective),
                            "value": value if math.isfinite(value) else None}
    return end


def _close_log(handler: logging.Handler) -> None:
    logging.getLogger("hebbrun").removeHandler(handler)
    handler.close()


def _end_summary(experiment: Experiment, run_dir: Path, wall_time: float, resumed: bool,
                 handler: logging.Handler, echo: bool) -> None:
    """The end-of-run table (hebbrun.engine.summary) into run.log, and on stdout with ``echo``."""
    from hebbrun.engine.summary import run_summary

    contract = experiment.protocol.contract
    try:
        text = run_summary(run_dir, contract.headline, contract.binary, wall_time, resumed)
    except Exception as err:  # the run is complete; a summary it cannot make is no failure
        log.warning("no end-of-run summary: %s: %s", type(err).__name__,
                    (str(err).splitlines() or [""])[0])
        text = f"results: {run_dir}\nnext: hebbrun-report {run_dir}"
    if echo:
        print(text, flush=True)
    handler.handle(log.makeRecord(log.name, logging.INFO, __file__, 0, "summary\n%s",
                                  (text,), None))
