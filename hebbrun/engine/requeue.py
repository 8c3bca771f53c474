"""Cluster jobs that outlive their time limit (or are preempted) resume their own run folder.

How hydra-submitit-launcher requeues: Slurm signals a job ``signal_delay_s`` before its time
limit (and on preemption); submitit then calls the launcher's ``checkpoint``, which pickles
the same call again (same sweep overrides, same Hydra job number and output dir), runs
``scontrol requeue`` and exits. Slurm starts the job again under the same job id, up to
``hydra.launcher.max_num_timeout`` times, and the hebbrun task starts from the beginning.
Left alone it would create a new run folder and redo every finished repeat.

So the run folder is remembered per cluster job: once a run folder exists (its manifest is
written), :func:`record_run_dir` stores its path next to the job's submitit logs, keyed by
the job id and task rank; when the same job starts again, :func:`resume_own_run` points
``runner.resume`` at it and the ordinary resume path (saved config, finished repeats kept)
runs only the missing repeats; each resume is listed in the manifest's ``resumed``.
Outside a submitit job both functions do nothing.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from omegaconf import DictConfig

from hebbrun.engine import results


def record_path() -> Path | None:
    """Where this cluster job records its run folder (None outside a submitit job).

    ``<submitit folder>/<job id>_<task rank>_hebbrun_run.txt``, beside submitit's own
    ``<job id>_<task rank>_log.err``; a Slurm job keeps its id when it is requeued.
    """
    if not os.environ.get("SUBMITIT_EXECUTOR"):
        return None
    import submitit

    env = submitit.JobEnvironment()
    return env.paths.folder / f"{env.job_id}_{env.global_rank}_hebbrun_run.txt"


def record_run_dir(run_dir: Path) -> None:
    """Remember ``run_dir`` as this cluster job's run folder (no-op outside one)."""
    record = record_path()
    if record is not None:
        record.parent.mkdir(parents=True, exist_ok=True)
        results.write_text_atomic(record, f"{Path(run_dir).resolve()}\n")


def resume_own_run(cfg: DictConfig) -> Path | None:
    """In a requeued cluster job, continue the run folder this job started.

    Sets ``cfg.runner.resume`` to the recorded folder when it is not complete and returns
    None (the caller then runs ``cfg``, which resumes it). Returns the folder itself when it
    is already complete (the job was requeued after its run finished: nothing is re-run).
    Does nothing and returns None when this job has not started a run before.
    """
    record = record_path()
    if record is None or not record.is_file():
        return None
    run_dir = Path(record.read_text().strip())
    if (run_dir / "manifest.json").is_file() \
            and results.read_manifest(run_dir)["status"] == "complete":
        print(f"hebbrun: requeued job: its run {run_dir} is already complete", file=sys.stderr)
        return run_dir
    print(f"hebbrun: requeued job: resuming its run folder {run_dir}", file=sys.stderr)
    cfg.runner.resume = str(run_dir)
    return None
