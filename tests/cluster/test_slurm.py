"""Sweeps through a real Slurm cluster (``hydra/launcher=submitit_slurm``), end to end.

Run with ``make test-cluster``: tests/cluster/slurm-up.sh brings up a single-node cluster
(partition ``debug``) first. Without a cluster these tests fail, they never skip.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import threading
import time
from contextlib import contextmanager
from pathlib import Path

import pytest
import yaml

pytestmark = pytest.mark.cluster

ROOT = Path(__file__).resolve().parents[2]
PLUGIN_CONF = ROOT / "tests" / "plugins" / "conf"
COUNTING = ["-cd", str(PLUGIN_CONF), "protocol=counting", "env=counting_env",
            "agent=counting_agent", "modulation=counting_modulation", "runner.progress=false"]
#: the MSc convergence preset (original map, global-reward agent), cut to a few seconds
CONVERGENCE = ["experiment=convergence", "protocol.episodes=2", "protocol.ticks_per_episode=300",
               "runner.progress=false"]
METRICS = ("episodes.csv", "runs.csv")
#: guards against a hung cluster only; no test relies on how fast anything runs
HANG_GUARD_S = 600


@pytest.fixture(scope="module", autouse=True)
def slurm_cluster() -> None:
    """Fail (not skip) when no Slurm cluster with an up ``debug`` partition answers."""
    hint = "start one with `make test-cluster` (tests/cluster/slurm-up.sh)"
    if shutil.which("sinfo") is None:
        pytest.fail(f"no Slurm client (sinfo) on PATH: {hint}")
    done = subprocess.run(["sinfo", "-h", "-p", "debug", "-o", "%t"], capture_output=True,
                          text=True, timeout=60)
    states = set(done.stdout.split())
    if done.returncode != 0 or not states & {"idle", "mix", "alloc", "comp"}:
        pytest.fail(f"Slurm partition 'debug' is not up ({done.stderr.strip() or states}): {hint}")


def job_name(tmp_path: Path) -> str:
    """A Slurm job name unique to this test, to find its jobs in the queue."""
    return f"hebbrun-{os.getpid()}-{tmp_path.name}"[:64]


def slurm_launcher(name: str, *extra: str) -> list[str]:
    return ["hydra/launcher=submitit_slurm", "hydra.launcher.partition=debug",
            f"hydra.launcher.name={name}", "hydra.launcher.timeout_min=10", *extra]


def hebbrun(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    cwd.mkdir(parents=True, exist_ok=True)
    return subprocess.run([sys.executable, "-m", "hebbrun.engine.cli", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=HANG_GUARD_S)


def run_dirs(root: Path, experiment: str) -> list[Path]:
    folder = root / "results" / experiment
    return sorted(p for p in folder.iterdir() if p.is_dir()) if folder.is_dir() else []


def manifest(run_dir: Path) -> dict:
    return json.loads((run_dir / "manifest.json").read_text())


def by_seed(root: Path, experiment: str) -> dict[int, Path]:
    return {manifest(d)["root_seed"]: d for d in run_dirs(root, experiment)}


def slurm_logs(root: Path, suffix: str) -> dict[Path, str]:
    """The Slurm logs submitit wrote for the jobs of a multirun under ``root``."""
    return {p: p.read_text() for p in root.glob(f"results/.hydra/*/.submitit/*/*{suffix}")}


def squeue(name: str, fields: str = "%i") -> list[list[str]]:
    done = subprocess.run(["squeue", "-h", "-n", name, "-o", fields], capture_output=True,
                          text=True, timeout=60, check=True)
    return [line.split() for line in done.stdout.splitlines()]


def wait_until_gone(name: str) -> None:
    """Wait until no job called ``name`` is pending or running."""
    deadline = time.monotonic() + HANG_GUARD_S
    while squeue(name):
        if time.monotonic() > deadline:
            pytest.fail(f"Slurm jobs {name} still queued after {HANG_GUARD_S}s")
        time.sleep(1)


@contextmanager
def released_requeues(name: str):
    """Start requeued jobs called ``name`` 3 s after Slurm holds them, not two minutes.

    Slurm keeps a requeued job pending for about two minutes (reason ``BeginTime``) before it
    may start again; ``scontrol update StartTime=now+3`` shortens only that wait, so the test
    takes a minute or two instead of several. What runs after the requeue is unchanged. The
    wait is Slurm's guard against a race: slurmd refuses a launch credential no newer than the
    old job's revocation ("Job credential revoked", and the job fails instead of resuming), so
    the restart keeps a few seconds of it (``StartTime=now`` lost that race now and then).
    """
    stop = threading.Event()

    released: dict[str, float] = {}

    def release() -> None:
        while not stop.wait(1.0):
            for job, reason in squeue(name, "%i %r"):
                # once per requeue: the job stays "BeginTime" until the scheduler starts it,
                # and releasing it again would push its start back each time; requeues of one
                # job are at least a time limit (a minute) apart
                if reason == "BeginTime" and time.monotonic() - released.get(job, -60) > 30:
                    released[job] = time.monotonic()
                    subprocess.run(["scontrol", "update", f"jobid={job}", "StartTime=now+3"],
                                   capture_output=True, timeout=60)

    thread = threading.Thread(target=release, daemon=True)
    thread.start()
    try:
        yield
    finally:
        stop.set()
        thread.join()


def test_seed_sweep_through_slurm_gives_the_basic_launchers_csvs(tmp_path):
    basic = hebbrun("-m", *CONVERGENCE, "repeats=1", "seed=0,1", cwd=tmp_path / "basic")
    assert basic.returncode == 0, basic.stderr[-2000:]
    slurm = hebbrun("-m", *CONVERGENCE, "repeats=1", "seed=0,1",
                    *slurm_launcher(job_name(tmp_path)), cwd=tmp_path / "slurm")
    assert slurm.returncode == 0, slurm.stderr[-2000:]
    expected, got = by_seed(tmp_path / "basic", "convergence"), by_seed(tmp_path / "slurm",
                                                                        "convergence")
    assert sorted(expected) == sorted(got) == [0, 1]
    for seed in (0, 1):
        assert manifest(got[seed])["status"] == "complete"
        for name in METRICS:
            assert (got[seed] / name).read_bytes() == (expected[seed] / name).read_bytes()
    # the two points are different runs, and each was written by a Slurm job
    assert (got[0] / "runs.csv").read_bytes() != (got[1] / "runs.csv").read_bytes()
    outputs = "\n".join(slurm_logs(tmp_path / "slurm", "_log.out").values())
    assert all(f"results: {got[seed]}" in outputs for seed in (0, 1))


def test_arm_parameter_sweep_with_two_workers_inside_each_slurm_job(tmp_path):
    sweep = ["repeats=2", "arms.global_reward.agent.features=3,5"]
    basic = hebbrun("-m", *CONVERGENCE, *sweep, cwd=tmp_path / "basic")
    assert basic.returncode == 0, basic.stderr[-2000:]
    slurm = hebbrun("-m", *CONVERGENCE, *sweep, "runner.workers=2",
                    *slurm_launcher(job_name(tmp_path), "hydra.launcher.cpus_per_task=1"),
                    cwd=tmp_path / "slurm")
    assert slurm.returncode == 0, slurm.stderr[-2000:]

    def by_features(root: Path) -> dict[int, Path]:
        return {yaml.safe_load((d / "config.yaml").read_text())["arms"]["global_reward"]["agent"]
                ["features"]: d for d in run_dirs(root, "convergence")}

    expected, got = by_features(tmp_path / "basic"), by_features(tmp_path / "slurm")
    assert sorted(expected) == sorted(got) == [3, 5]
    for features, run_dir in got.items():
        assert manifest(run_dir)["status"] == "complete"
        # both repeats of both arms ran, in four batches over two worker processes of the job
        log = (run_dir / "run.log").read_text()
        assert "4 of 4 jobs pending in 4 batch(es), 2 worker(s)" in log
        for name in METRICS:
            assert (run_dir / name).read_bytes() == (expected[features] / name).read_bytes()
    assert (got[3] / "runs.csv").read_bytes() != (got[5] / "runs.csv").read_bytes()


def sweep_until_its_jobs_end(args: list[str], name: str, cwd: Path) -> int:
    """Run a sweep command to its end; returns its exit code.

    Fails if the command still waits a minute after its last Slurm job left the queue: with
    accounting off (as on the test cluster) submitit cannot see that a job died without
    writing its result, and would wait for it forever.
    """
    with open(cwd / "sweep.out", "w") as out, open(cwd / "sweep.err", "w") as err:
        proc = subprocess.Popen([sys.executable, "-m", "hebbrun.engine.cli", *args], cwd=cwd,
                                stdout=out, stderr=err)
        deadline, seen, gone_since = time.monotonic() + HANG_GUARD_S, False, None
        while proc.poll() is None:
            queued = bool(squeue(name))
            seen = seen or queued
            gone_since = None if queued or not seen else gone_since or time.monotonic()
            if time.monotonic() > deadline or (gone_since and time.monotonic() - gone_since > 60):
                proc.kill()
                proc.wait()
                pytest.fail("the sweep command did not return after its Slurm jobs ended "
                            "(a job exited without a result for submitit)")
            time.sleep(1)
    wait_until_gone(name)  # a launcher may also return before the other points finished
    return proc.returncode


def test_bad_point_fails_with_its_error_in_its_slurm_log_and_the_others_finish(tmp_path):
    name = job_name(tmp_path)
    # three points; the middle one asks for zero repeats, which the config check refuses
    code = sweep_until_its_jobs_end(["-m", *COUNTING, "repeats=2,0,3", *slurm_launcher(name)],
                                    name, tmp_path)
    assert code != 0
    finished = {manifest(d)["jobs_total"]: manifest(d)["status"] for d in
                run_dirs(tmp_path, "counting")}
    assert finished == {2: "complete", 3: "complete"}
    errors = slurm_logs(tmp_path, "_log.err")
    error_line = "hebbrun: error: repeats: must be >= 1, got 0"
    bad = [path for path, text in errors.items() if error_line in text.splitlines()]
    assert len(bad) == 1 and len(errors) == 3, {p.name: t[-300:] for p, t in errors.items()}
    # the failing job is the second point of the job array (task 1)
    assert re.fullmatch(r"\d+_1_0_log\.err", bad[0].name)


def test_job_requeued_at_its_time_limit_resumes_its_own_run_folder(tmp_path):
    name = job_name(tmp_path)
    # 40 repeats of 4 s over two workers: 80 s of work, more than one attempt can do, since
    # Slurm signals the job 25-55 s after it starts (timeout_min=1, signal_delay_s=5, time
    # limits checked every 30 s) and submitit then requeues it (up to max_num_timeout times)
    run = [*COUNTING, "repeats=40", "runner.batch_size=1", "runner.workers=2",
           "protocol.sleep_s=4"]
    (tmp_path / "reference").mkdir()
    reference = subprocess.Popen([sys.executable, "-m", "hebbrun.engine.cli", *run],
                                 cwd=tmp_path / "reference", stdout=subprocess.DEVNULL,
                                 stderr=subprocess.PIPE, text=True)
    with released_requeues(name):
        done = hebbrun("-m", *run, *slurm_launcher(name), "hydra.launcher.timeout_min=1",
                       "hydra.launcher.signal_delay_s=5", "hydra.launcher.max_num_timeout=8",
                       cwd=tmp_path / "slurm")
    _, reference_err = reference.communicate(timeout=HANG_GUARD_S)
    assert reference.returncode == 0, reference_err[-2000:]
    assert done.returncode == 0, done.stderr[-2000:]

    # one run folder, complete, resumed once per requeue
    [run_dir] = run_dirs(tmp_path / "slurm", "counting")
    [reference_dir] = run_dirs(tmp_path / "reference", "counting")
    record = manifest(run_dir)
    assert record["status"] == "complete"
    [log_out] = slurm_logs(tmp_path / "slurm", "_log.out")
    job_id = log_out.name.split("_")[0]
    shown = subprocess.run(["scontrol", "show", "job", job_id], capture_output=True, text=True,
                           timeout=60, check=True).stdout
    restarts = int(re.search(r"Restarts=(\d+)", shown).group(1))
    assert restarts >= 1
    # every restart resumed the run, except one that Slurm's time limit may start after the
    # run's last repeat finished but before its process exited: that attempt finds the run
    # complete and ends without touching it
    err = (log_out.with_name(log_out.name.replace("_log.out", "_log.err"))).read_text()
    found_complete = err.count(f"hebbrun: requeued job: its run {run_dir} is already complete")
    assert found_complete <= 1
    resumes = restarts - found_complete
    assert resumes >= 1 and len(record["resumed"]) == resumes
    assert err.count(f"hebbrun: requeued job: resuming its run folder {run_dir}") == resumes
    # every attempt ran only the repeats still missing, and each made progress
    pending = [int(n) for n in re.findall(r"(\d+) of 40 jobs pending",
                                          (run_dir / "run.log").read_text())]
    assert len(pending) == resumes + 1 and pending[0] == 40
    assert all(later < earlier for earlier, later in zip(pending, pending[1:]))
    for csv in METRICS:
        assert (run_dir / csv).read_bytes() == (reference_dir / csv).read_bytes()


def test_job_requeued_by_the_cluster_resumes_its_own_run_folder(tmp_path):
    # preemption with PreemptMode=REQUEUE, or an admin's `scontrol requeue`: Slurm stops the
    # running job (SIGTERM, then SIGKILL KillWait=10 s later) and starts it again under the
    # same id, without asking submitit; 24 repeats of 1 s outlast that grace
    name = job_name(tmp_path)
    run = [*COUNTING, "repeats=24", "runner.batch_size=1", "protocol.sleep_s=1"]
    for folder in ("reference", "slurm"):
        (tmp_path / folder).mkdir()
    reference = subprocess.Popen([sys.executable, "-m", "hebbrun.engine.cli", *run],
                                 cwd=tmp_path / "reference", stdout=subprocess.DEVNULL,
                                 stderr=subprocess.PIPE, text=True)
    with released_requeues(name), open(tmp_path / "sweep.err", "w") as err:
        proc = subprocess.Popen([sys.executable, "-m", "hebbrun.engine.cli", "-m", *run,
                                 *slurm_launcher(name)], cwd=tmp_path / "slurm",
                                stdout=subprocess.DEVNULL, stderr=err)
        deadline = time.monotonic() + HANG_GUARD_S
        while not [d for d in run_dirs(tmp_path / "slurm", "counting")
                   if len(list(d.glob(".parts/*/*.json"))) >= 3]:
            assert proc.poll() is None and time.monotonic() < deadline, "job made no progress"
            time.sleep(0.2)
        [[job]] = squeue(name)
        subprocess.run(["scontrol", "requeue", job], check=True, timeout=60)
        assert proc.wait(timeout=HANG_GUARD_S) == 0, (tmp_path / "sweep.err").read_text()[-2000:]
    _, reference_err = reference.communicate(timeout=HANG_GUARD_S)
    assert reference.returncode == 0, reference_err[-2000:]
    [run_dir] = run_dirs(tmp_path / "slurm", "counting")
    record = manifest(run_dir)
    assert record["status"] == "complete" and len(record["resumed"]) == 1
    pending = [int(n) for n in re.findall(r"(\d+) of 24 jobs pending",
                                          (run_dir / "run.log").read_text())]
    assert len(pending) == 2 and pending[0] == 24 and pending[1] <= 21
    [reference_dir] = run_dirs(tmp_path / "reference", "counting")
    for csv in METRICS:
        assert (run_dir / csv).read_bytes() == (reference_dir / csv).read_bytes()
