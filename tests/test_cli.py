"""The ``hebbrun`` command end to end: exit codes, kill -9 and resume, multirun launchers."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from hebbrun.engine.lock import run_status

ROOT = Path(__file__).resolve().parent.parent
PLUGIN_CONF = ROOT / "tests" / "plugins" / "conf"
COUNTING = ["-cd", str(PLUGIN_CONF), "protocol=counting", "env=counting_env",
            "agent=counting_agent", "modulation=counting_modulation", "runner.progress=false"]


def hebbrun(*args: str, cwd: Path, **kwargs) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "hebbrun.engine.cli", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=300, **kwargs)


def run_dirs(root: Path, experiment: str) -> list[Path]:
    folder = root / "results" / experiment
    return sorted(p for p in folder.iterdir() if p.is_dir()) if folder.is_dir() else []


def test_cli_runs_and_prints_where_results_are(tmp_path):
    done = hebbrun(*COUNTING, "repeats=2", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    [run_dir] = run_dirs(tmp_path, "counting")
    assert str(run_dir) in done.stdout and (run_dir / "episodes.csv").is_file()


def test_cli_bad_key_is_one_line_error_with_exit_code_2(tmp_path):
    done = hebbrun(*COUNTING, "agent.rat=0.1", cwd=tmp_path)
    assert done.returncode == 2
    assert done.stderr.strip().splitlines() == [
        "hebbrun: error: agent.rat: unknown key for agent 'counting_agent' (did you mean "
        "'rate'?) (accepts: name, rate)"]
    done = hebbrun(*COUNTING, "repeats=0", cwd=tmp_path)
    assert done.returncode == 2
    assert done.stderr.strip().splitlines() == ["hebbrun: error: repeats: must be >= 1, got 0"]
    assert not (tmp_path / "results" / "counting").exists()


def test_kill_minus_nine_then_resume_gives_the_uninterrupted_csvs(tmp_path):
    reference = hebbrun(*COUNTING, "repeats=6", "runner.batch_size=1", cwd=tmp_path)
    assert reference.returncode == 0, reference.stderr
    [reference_dir] = run_dirs(tmp_path, "counting")
    proc = subprocess.Popen([sys.executable, "-m", "hebbrun.engine.cli", *COUNTING, "repeats=6",
                             "runner.batch_size=1", "protocol.sleep_s=0.4"], cwd=tmp_path,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 60
    killed_dir = None
    while time.time() < deadline:
        dirs = [d for d in run_dirs(tmp_path, "counting") if d != reference_dir]
        parts = list(dirs[0].glob(".parts/*/*.json")) if dirs else []
        if len(parts) >= 3:
            killed_dir = dirs[0]
            os.kill(proc.pid, signal.SIGKILL)
            break
        time.sleep(0.05)
    proc.wait()
    assert killed_dir is not None, "run did not progress"
    assert not (killed_dir / "runs.csv").exists()
    # the manifest still says running; readers see that its process died
    assert json.loads((killed_dir / "manifest.json").read_text())["status"] == "running"
    assert run_status(killed_dir) == "interrupted"
    # the saved config.yaml is what resumes: other overrides are refused, not dropped
    before = (killed_dir / "manifest.json").read_bytes()
    refused = hebbrun("runner.resume=" + str(killed_dir), "repeats=3", "experiment=crash_count",
                      cwd=tmp_path)
    assert refused.returncode == 2
    assert refused.stderr.splitlines() == [
        "hebbrun: error: repeats, experiment: a resume takes only runner.* overrides (the "
        "run's config.yaml is what resumes; start a new run to change them)"]
    assert (killed_dir / "manifest.json").read_bytes() == before
    resumed = hebbrun("runner.resume=" + str(killed_dir), "runner.progress=false", cwd=tmp_path)
    assert resumed.returncode == 0, resumed.stderr
    for name in ("episodes.csv", "runs.csv"):
        assert (killed_dir / name).read_bytes() == (reference_dir / name).read_bytes()


@pytest.mark.parametrize("launcher", ["basic", "joblib", "submitit_local"])
def test_multirun_with_each_launcher_goes_on_past_a_bad_point(tmp_path, launcher):
    extra = [] if launcher == "basic" else [f"hydra/launcher={launcher}"]
    if launcher == "submitit_local":
        extra += ["hydra.launcher.timeout_min=5"]
    done = hebbrun("-m", *COUNTING, "repeats=1", "seed=-1,1,2", *extra, cwd=tmp_path)
    assert len(run_dirs(tmp_path, "counting")) == 2, done.stderr[-2000:]
    assert done.returncode == 2  # every failed point was bad input
    assert done.stderr.splitlines()[-2:] == ["hebbrun: 1 of 3 sweep point(s) failed:",
                                             "  #0 seed=-1: seed: must be >= 0, got -1"]


def test_multirun_summarises_failed_points_and_exits_non_zero(tmp_path):
    done = hebbrun("-m", *COUNTING, "repeats=1", "seed=-1,1", "protocol.fail_repeat=-1,0",
                   cwd=tmp_path)
    assert done.returncode == 1
    summary = done.stderr[done.stderr.index("hebbrun: 3 of 4 sweep point(s) failed:"):]
    assert summary.splitlines()[1:] == [
        "  #0 seed=-1 protocol.fail_repeat=-1: seed: must be >= 0, got -1",
        "  #1 seed=-1 protocol.fail_repeat=0: seed: must be >= 0, got -1",
        "  #3 seed=1 protocol.fail_repeat=0: arm 'counting_agent' repeats 0 (seeds "
        "1:799839449-0) failed: ValueError: scripted failure"]
    statuses = sorted(json.loads((d / "manifest.json").read_text())["status"]
                      for d in run_dirs(tmp_path, "counting"))
    assert statuses == ["complete", "failed"]


@pytest.mark.parametrize("launcher", ["basic", "joblib"])
def test_a_point_that_cannot_be_composed_fails_alone(tmp_path, launcher):
    counting = [a for a in COUNTING if a != "agent=counting_agent"]
    extra = [] if launcher == "basic" else [f"hydra/launcher={launcher}"]
    done = hebbrun("-m", *counting, "agent=counting_agent,counting_agnet", "repeats=1",
                   "seed=3,4", *extra, cwd=tmp_path)
    assert done.returncode == 2  # the only failures were bad input
    assert len(run_dirs(tmp_path, "counting")) == 2, done.stderr[-2000:]
    summary = done.stderr[done.stderr.index("hebbrun: 2 of 4 sweep point(s) failed:"):]
    assert summary.splitlines()[1].startswith(
        "  #2 agent=counting_agnet seed=3: agent: no option 'counting_agnet' (did you mean "
        "'counting_agent'?)")
    assert summary.splitlines()[2].startswith("  #3 agent=counting_agnet seed=4: agent: ")


def test_log_output_to_a_file_has_no_progress_bars(tmp_path):
    done = hebbrun(*COUNTING, "repeats=3", "runner.progress=true", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    [run_dir] = run_dirs(tmp_path, "counting")
    for text in (done.stderr, (run_dir / "run.log").read_text()):
        assert "\r" not in text and "\x1b[" not in text and "jobs" in text


def wait_for(condition, timeout: float = 60.0) -> None:
    deadline = time.time() + timeout
    while not condition():
        assert time.time() < deadline, "timed out"
        time.sleep(0.05)


def test_a_live_run_is_not_resumed_twice_and_sigterm_interrupts_it(tmp_path):
    proc = subprocess.Popen([sys.executable, "-m", "hebbrun.engine.cli", *COUNTING, "repeats=3",
                             "runner.batch_size=1", "protocol.sleep_s=3"], cwd=tmp_path,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        wait_for(lambda: bool(run_dirs(tmp_path, "counting"))
                 and (run_dirs(tmp_path, "counting")[0] / "manifest.json").exists())
        [run_dir] = run_dirs(tmp_path, "counting")
        assert run_status(run_dir) == "running"
        second = hebbrun("runner.resume=" + str(run_dir), cwd=tmp_path)
        assert second.returncode == 2
        [line] = second.stderr.splitlines()
        assert line.startswith(f"hebbrun: error: runner.resume: {run_dir} is being run by pid "
                               f"{proc.pid} on ")
        proc.send_signal(signal.SIGTERM)
        _, stderr = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 143
    assert stderr.splitlines()[-1] == (f"hebbrun: interrupted by SIGTERM; finished repeats are "
                                       f"kept: hebbrun runner.resume={run_dir}")
    manifest = json.loads((run_dir / "manifest.json").read_text())
    assert manifest["status"] == "interrupted" and manifest["lock"]["released"]
    assert run_status(run_dir) == "interrupted"


def children(pid: int) -> set[int]:
    found = set()
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid and "spawn_main" in (stat.parent / "cmdline").read_text():
            found.add(int(stat.parent.name))
    return found


def alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state not in ("Z", "X")  # a zombie has ended (only its parent has not reaped it)


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads /proc")
@pytest.mark.parametrize("how", [signal.SIGKILL, signal.SIGTERM])
def test_workers_die_with_their_parent(tmp_path, how):
    proc = subprocess.Popen([sys.executable, "-m", "hebbrun.engine.cli", *COUNTING, "repeats=8",
                             "runner.batch_size=1", "runner.workers=2", "protocol.sleep_s=2"],
                            cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        wait_for(lambda: len(children(proc.pid)) >= 2)
        workers = children(proc.pid)
        os.kill(proc.pid, how)
        proc.wait(timeout=30)
        wait_for(lambda: not any(alive(pid) for pid in workers), timeout=10)
    finally:
        proc.kill()
    [run_dir] = run_dirs(tmp_path, "counting")
    expected = "interrupted" if how == signal.SIGTERM else "running"
    assert json.loads((run_dir / "manifest.json").read_text())["status"] == expected
    assert run_status(run_dir) == "interrupted"
