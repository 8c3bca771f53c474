"""Execute an experiment: batches of repeats per arm, in-process or over worker processes.

Work unit: a *batch* = contiguous pending repeats of one arm (``runner.batch_size``, 0 = all
pending repeats of the arm). Batches run in this process (``runner.workers=1``) or in a pool
of worker processes, each pinned to its share of the cores. A protocol yields each repeat
as it finishes and the process that ran it stores the part at once (results.write_part),
so ``kill -9`` loses only repeats in progress. Because every repeat draws from its own
counter-based stream (hebbrun.rng), how repeats are batched or distributed over workers
does not change any number.
"""

from __future__ import annotations

import logging
import multiprocessing
import os
import sys
import time
from concurrent.futures import FIRST_EXCEPTION, ProcessPoolExecutor, wait
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numba
from omegaconf import DictConfig, OmegaConf
from tqdm.auto import tqdm

from hebbrun import requeue, results
from hebbrun.config import ConfigError
from hebbrun.experiment import Experiment, build_experiment
from hebbrun.protocols.base import Arm, Job

log = logging.getLogger("hebbrun")

THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
                    "NUMBA_NUM_THREADS")


class RunError(RuntimeError):
    """A failure inside a job, naming the arm and the seeds it ran."""


@dataclass
class Batch:
    """Pending repeats of one arm that run together in one process."""

    arm: Arm
    jobs: list[Job]

    @property
    def label(self) -> str:
        repeats = [job.repeat for job in self.jobs]
        span = f"{repeats[0]}" if len(repeats) == 1 else f"{repeats[0]}-{repeats[-1]}"
        return f"arm '{self.arm.name}' repeats {span}"


def make_batches(experiment: Experiment, done: dict[str, set[int]]) -> list[Batch]:
    """Split the pending jobs of each arm into batches of at most ``runner.batch_size``."""
    batches = []
    workers = experiment.runner.workers
    for arm in experiment.arms:
        pending = [job for job in experiment.jobs(arm) if job.repeat not in done[arm.name]]
        if not pending:
            continue
        size = experiment.runner.batch_size or len(pending)
        if workers > 1 and not experiment.runner.batch_size:
            # spread an arm over the workers rather than one huge batch on one core
            size = max(1, -(-len(pending) // workers))
        for start in range(0, len(pending), size):
            batches.append(Batch(arm=arm, jobs=pending[start:start + size]))
    return batches


def run_batch(run_dir: str, protocol_cfg: dict, batch: Batch, show_progress: bool,
              position: int = 0) -> int:
    """Run one batch and store each finished repeat; returns the number stored."""
    from hebbrun import registry
    from hebbrun.protocols.base import PROTOCOLS

    registry.load_all()
    protocol = PROTOCOLS[protocol_cfg["name"]](OmegaConf.create(protocol_cfg))
    seeds = {job.repeat: job.seed_entropy for job in batch.jobs}

    def progress(iterable=None, **kwargs):
        kwargs.setdefault("leave", False)
        kwargs.setdefault("position", position)
        kwargs.setdefault("dynamic_ncols", True)
        kwargs.setdefault("mininterval", 0.5)
        return tqdm(iterable, disable=not show_progress, **kwargs)

    stored = 0
    try:
        for result in protocol.run(batch.arm, batch.jobs, progress):
            results.write_part(Path(run_dir), batch.arm.name, seeds[result.repeat], result)
            if result.message:
                level = logging.INFO if result.run.get("status") == "complete" else logging.WARNING
                logging.getLogger("hebbrun").log(
                    level, "arm '%s' repeat %d (seed %s): %s", batch.arm.name, result.repeat,
                    seeds[result.repeat], result.message)
            stored += 1
    except Exception as err:  # report which arm/seeds failed, then let the caller stop
        seed_list = ", ".join(seeds.values())
        raise RunError(f"{batch.label} (seeds {seed_list}) failed: "
                       f"{type(err).__name__}: {err}") from err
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


def _configure_log(run_dir: Path) -> logging.Handler:
    handler = logging.FileHandler(run_dir / "run.log")
    handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(message)s"))
    logging.getLogger("hebbrun").addHandler(handler)
    logging.getLogger("hebbrun").setLevel(logging.INFO)
    return handler


def dry_run_text(experiment: Experiment) -> str:
    """The jobs of an experiment and the ticks/steps they will simulate, as a table."""
    lines = [f"experiment {experiment.name}: protocol {experiment.protocol.name}, "
             f"{len(experiment.arms)} arm(s) x {experiment.repeats} repeat(s), "
             f"root seed {experiment.root_seed}",
             f"{'arm':<24} {'agent':<14} {'modulation':<16} {'env':<28} {'repeats':>7} "
             f"{'ticks/repeat':>13} {'ticks':>14}"]
    total = 0
    for arm in experiment.arms:
        budget = experiment.protocol.budget(arm)
        ticks = budget * experiment.repeats
        total += ticks
        env = str(arm.env.name) + (f"({arm.env.track})" if "track" in arm.env else "")
        lines.append(f"{arm.name:<24} {arm.agent.name:<14} {arm.modulation.name:<16} {env:<28} "
                     f"{experiment.repeats:>7} {budget:>13,} {ticks:>14,}")
    lines.append(f"total: {len(experiment.arms) * experiment.repeats} jobs, at most "
                 f"{total:,} ticks")
    return "\n".join(lines)


def execute(experiment: Experiment, run_dir: Path) -> None:
    """Run every pending (arm, repeat) of ``experiment`` into ``run_dir`` and write the CSVs."""
    runner = experiment.runner
    done = {arm.name: results.completed_repeats(run_dir, arm.name) for arm in experiment.arms}
    batches = make_batches(experiment, done)
    total_jobs = len(experiment.arms) * experiment.repeats
    already = sum(len(v) for v in done.values())
    protocol_cfg = OmegaConf.to_container(experiment.protocol.cfg, resolve=True)
    log.info("run %s: %d of %d jobs pending in %d batch(es), %d worker(s)", run_dir,
             total_jobs - already, total_jobs, len(batches), runner.workers)
    overall = tqdm(total=total_jobs, initial=already, desc=f"{experiment.name} jobs",
                   unit="job", disable=not runner.progress, dynamic_ncols=True)
    try:
        if runner.workers == 1:
            if runner.threads:
                numba.set_num_threads(min(runner.threads, numba.config.NUMBA_NUM_THREADS))
            for batch in batches:
                overall.set_postfix_str(batch.label)
                overall.update(run_batch(str(run_dir), protocol_cfg, batch, runner.progress, 1))
        else:
            threads = runner.threads or max(1, (os.cpu_count() or 1) // runner.workers)
            context = multiprocessing.get_context("spawn")
            with _worker_environment(threads), ProcessPoolExecutor(
                    max_workers=runner.workers, mp_context=context) as pool:
                futures = {pool.submit(run_batch, str(run_dir), protocol_cfg, batch,
                                       runner.progress, 1 + i % runner.workers): batch
                           for i, batch in enumerate(batches)}
                pending = set(futures)
                while pending:
                    finished, pending = wait(pending, return_when=FIRST_EXCEPTION)
                    for future in finished:
                        error = future.exception()
                        if error is not None:
                            for other in pending:
                                other.cancel()
                            raise error
                        overall.update(future.result())
    finally:
        overall.close()
    parts = results.read_parts(run_dir, [arm.name for arm in experiment.arms])
    protocol = experiment.protocol
    results.write_csvs(run_dir, parts, protocol.episode_columns, protocol.run_columns,
                       protocol.extra_tables)


def start_or_resume(cfg: DictConfig, cwd: Path) -> Path | None:
    """Validate ``cfg``, then run it (fresh folder, or the resumed one). Returns the run dir.

    Raises:
        ConfigError: bad input (nothing is created).
        RunError: a job failed (the manifest says ``failed``; finished repeats are kept).
    """
    resume = cfg.get("runner", {}).get("resume")
    if resume:
        run_dir = Path(resume)
        run_dir = run_dir if run_dir.is_absolute() else cwd / run_dir
        if not (run_dir / "manifest.json").is_file():
            raise ConfigError(f"runner.resume: {run_dir} is not a hebbrun run folder "
                              "(no manifest.json)")
        manifest = results.read_manifest(run_dir)
        if manifest["status"] == "complete":
            raise ConfigError(f"runner.resume: {run_dir} is complete; a finished run is never "
                              "re-run (start a new run instead)")
        saved = OmegaConf.load(run_dir / "config.yaml")
        # the saved experiment is what resumes; only how to run it may change
        saved.runner = OmegaConf.merge(saved.runner, {k: v for k, v in cfg.runner.items()
                                                      if k in ("workers", "progress", "threads")})
        saved.runner.resume = None
        cfg = saved
    experiment = build_experiment(cfg, cwd)
    if experiment.runner.dry_run:
        print(dry_run_text(experiment))
        return None
    results_root = Path(experiment.runner.results_dir)
    results_root = results_root if results_root.is_absolute() else cwd / results_root
    if resume:
        manifest["resumed"].append(results.utc_now())
        manifest["status"] = "running"
    else:
        run_dir = results.create_run_dir(results_root, experiment.name)
        OmegaConf.save(cfg, run_dir / "config.yaml", resolve=True)
        seeds = {f"{arm.name}/{job.repeat}": job.seed_entropy
                 for arm in experiment.arms for job in experiment.jobs(arm)}
        manifest = results.new_manifest(experiment.name, experiment.root_seed, seeds, cwd)
    results.write_json_atomic(run_dir / "manifest.json", manifest)
    requeue.record_run_dir(run_dir)  # a requeued cluster job resumes this folder
    handler = _configure_log(run_dir)
    print(f"hebbrun: run folder {run_dir}", file=sys.stderr)
    started = time.perf_counter()
    try:
        execute(experiment, run_dir)
    except BaseException as err:
        manifest["status"] = "failed" if not isinstance(err, KeyboardInterrupt) else "interrupted"
        manifest["error"] = str(err).splitlines()[0] if str(err) else type(err).__name__
        manifest["jobs_done"] = sum(len(results.completed_repeats(run_dir, a.name))
                                    for a in experiment.arms)
        results.write_json_atomic(run_dir / "manifest.json", manifest)
        log.error("run failed: %s", manifest["error"])
        raise
    finally:
        logging.getLogger("hebbrun").removeHandler(handler)
        handler.close()
    manifest["status"] = "complete"
    manifest["finished"] = results.utc_now()
    manifest["jobs_done"] = manifest["jobs_total"]
    manifest["wall_time_s"] = round(time.perf_counter() - started, 3)
    results.write_json_atomic(run_dir / "manifest.json", manifest)
    return run_dir
