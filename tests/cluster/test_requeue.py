"""hebbrun.engine.requeue without a cluster: a job that starts again under its Slurm job id (as a
requeued job does) continues its own run folder. Part of the fast suite; the real requeue
through Slurm is tests/cluster/test_slurm.py."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
COUNTING = ["-cd", str(ROOT / "tests" / "plugins" / "conf"), "protocol=counting",
            "env=counting_env", "agent=counting_agent", "modulation=counting_modulation",
            "runner.progress=false", "repeats=6", "runner.batch_size=1"]


def job_env(tmp_path: Path, job_id: str | None) -> dict[str, str]:
    """The environment submitit gives a Slurm job (None: not a cluster job)."""
    env = {k: v for k, v in os.environ.items()
           if not k.startswith(("SLURM_", "SUBMITIT_"))}
    if job_id is not None:
        env.update(SUBMITIT_EXECUTOR="slurm", SLURM_JOB_ID=job_id,
                   SUBMITIT_FOLDER=str(tmp_path / ".submitit" / "%j"))
    return env


def hebbrun(*args: str, cwd: Path, env: dict[str, str]) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "hebbrun.engine.cli", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=300)


def run_dirs(root: Path) -> list[Path]:
    folder = root / "results" / "counting"
    return sorted(p for p in folder.iterdir() if p.is_dir()) if folder.is_dir() else []


def killed_after_three_repeats(tmp_path: Path, env: dict[str, str]) -> Path:
    """Start the run as job ``env`` and kill -9 it once three repeats are stored."""
    proc = subprocess.Popen([sys.executable, "-m", "hebbrun.engine.cli", *COUNTING,
                             "protocol.sleep_s=0.4"], cwd=tmp_path, env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while time.time() < deadline and proc.poll() is None:
        dirs = run_dirs(tmp_path)
        if dirs and len(list(dirs[0].glob(".parts/*/*.json"))) >= 3:
            os.kill(proc.pid, signal.SIGKILL)
            break
        time.sleep(0.05)
    proc.wait()
    [run_dir] = run_dirs(tmp_path)
    assert not (run_dir / "runs.csv").exists(), "run finished before it was killed"
    return run_dir


def test_job_started_again_under_its_job_id_resumes_its_run_folder(tmp_path):
    (tmp_path / "reference").mkdir()
    reference = hebbrun(*COUNTING, cwd=tmp_path / "reference", env=job_env(tmp_path, None))
    assert reference.returncode == 0, reference.stderr
    [reference_dir] = run_dirs(tmp_path / "reference")
    assert not (tmp_path / ".submitit").exists()  # outside a cluster job nothing is recorded

    job = job_env(tmp_path, "4242")
    run_dir = killed_after_three_repeats(tmp_path, job)
    record = tmp_path / ".submitit" / "4242" / "4242_0_hebbrun_run.txt"
    assert record.read_text().strip() == str(run_dir.resolve())

    # the job starts again with the same command (sleep_s only slows the first attempt down;
    # the saved config is what resumes)
    again = hebbrun(*COUNTING, "protocol.sleep_s=0.4", cwd=tmp_path, env=job)
    assert again.returncode == 0, again.stderr
    assert f"hebbrun: requeued job: resuming its run folder {run_dir.resolve()}" in again.stderr
    assert run_dirs(tmp_path) == [run_dir]
    manifest = json.loads((run_dir / "manifest.json").read_text())
    assert manifest["status"] == "complete" and len(manifest["resumed"]) == 1
    for name in ("episodes.csv", "runs.csv"):
        assert (run_dir / name).read_bytes() == (reference_dir / name).read_bytes()

    # requeued after its run finished: nothing runs again
    finished = hebbrun(*COUNTING, "protocol.sleep_s=0.4", cwd=tmp_path, env=job)
    assert finished.returncode == 0, finished.stderr
    assert f"results: {run_dir.resolve()}" in finished.stdout
    assert run_dirs(tmp_path) == [run_dir]
    assert json.loads((run_dir / "manifest.json").read_text()) == manifest

    # another job (another job id) starts its own run
    other = hebbrun(*COUNTING, cwd=tmp_path, env=job_env(tmp_path, "4243"))
    assert other.returncode == 0, other.stderr
    assert len(run_dirs(tmp_path)) == 2
