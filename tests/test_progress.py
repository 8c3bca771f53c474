"""Progress outside a terminal (hebbrun.engine.progress): log lines per interval with jobs
done, the running loop's pace and an ETA; the numba compile note; a multirun's end summary;
``hebbrun --version``, help and completion without the internal ``*_schema`` options."""

from __future__ import annotations

import logging
import os
import re
import subprocess
import sys
from pathlib import Path

import numba

from hebbrun.engine import progress
from hebbrun.engine.progress import CountingBar, ProgressLog, duration

ROOT = Path(__file__).resolve().parent.parent


def hebbrun(*args: str, cwd: Path, env: dict | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "hebbrun.engine.cli", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=600,
                          env={**os.environ, **(env or {})})


def test_the_line_counts_jobs_and_the_running_loop(monkeypatch):
    clock = [100.0]
    monkeypatch.setattr(progress.time, "perf_counter", lambda: clock[0])
    lines = ProgressLog(total_jobs=10, already=2, interval=60)  # 8 pending
    assert lines.line() == "progress: 2/10 jobs done, elapsed 0s, ETA unknown"
    lines.stored(2)
    bar = lines.factory(batch_jobs=4)(range(1000), desc="raahn ticks", unit="tick")
    iterator = iter(bar)
    for _ in range(251):  # an iteration counts once its body ran (as tqdm's)
        next(iterator)
    clock[0] = 150.0  # 50 s: 2 jobs of 8 stored, and a quarter of a batch of 4 jobs
    # share done = (2 + 4 * 0.25) / 8 = 0.375 -> ETA = 50 * 0.625 / 0.375 = 83 s
    assert lines.line() == ("progress: 4/10 jobs done, raahn ticks 250/1,000 ticks at 5 "
                            "ticks/s, elapsed 50s, ETA 1m23s")
    for _ in iterator:  # the loop ends; its jobs are being stored
        pass
    clock[0] = 160.0  # share (2 + 4 * 1.0) / 8 = 0.75 -> ETA = 60 * 0.25 / 0.75 = 20 s
    assert lines.line() == "progress: 4/10 jobs done, elapsed 1m00s, ETA 20s"
    lines.stored(3)  # 3 of the batch's 4 stored: (5 + 1) / 8 as well
    assert lines.line() == "progress: 7/10 jobs done, elapsed 1m00s, ETA 20s"


def test_counting_bar_is_a_quiet_tqdm():
    bar = CountingBar(total=5, desc="x", unit="episode")
    bar.update(3)
    bar.set_postfix_str("ignored")
    assert (bar.n, bar.closed) == (3, False)
    bar.update(2)
    assert bar.closed  # done: the line no longer shows it
    assert list(CountingBar(range(3))) == [0, 1, 2]
    assert [duration(s) for s in (0, 59.6, 61, 3725)] == ["0s", "1m00s", "1m01s", "1h02m"]


def test_outside_a_terminal_the_run_logs_progress_lines(tmp_path):
    done = hebbrun("protocol=laps", "agent=raahn", "protocol.ticks=20000", "repeats=2",
                   "runner.progress_interval=0.2", cwd=tmp_path)
    assert done.returncode == 0, done.stderr[-2000:]
    found = re.findall(r"progress: (\d)/2 jobs done, raahn ticks ([\d,]+)/20,000 ticks at "
                       r"[\d,]+ ticks/s, elapsed \d+s, ETA \d+(?:m\d\d)?s", done.stderr)
    assert found, done.stderr[-2000:]
    counts = [int(ticks.replace(",", "")) for _, ticks in found]
    assert counts == sorted(counts) and all(0 < n <= 20_000 for n in counts)
    assert "\r" not in done.stderr and "\x1b[" not in done.stderr  # no bar drawn
    [run_dir] = (tmp_path / "results" / "laps").iterdir()
    assert "progress: " in (run_dir / "run.log").read_text()
    # runner.progress=false: no lines either
    quiet = hebbrun("protocol=laps", "protocol.ticks=200", "repeats=1",
                    "runner.progress_interval=0.01", "runner.progress=false", cwd=tmp_path)
    assert quiet.returncode == 0 and "progress: " not in quiet.stderr


def test_the_first_numba_compile_of_a_run_says_so(monkeypatch, caplog):
    monkeypatch.setattr(progress, "_numba_noted", False)

    @numba.njit(cache=False)
    def once(x):
        return x + 1

    @numba.njit(cache=False)
    def twice(x):
        return 2 * x

    @numba.njit(cache=False)
    def thrice(x):
        return 3 * x

    with caplog.at_level(logging.INFO, logger="hebbrun"):
        assert once(1) == 2  # a compile outside a run's jobs (its checks) says nothing
        assert not caplog.records
        with progress.numba_note(), progress.numba_note():  # re-entrant: one listener
            assert twice(2) == 4 and thrice(2) == 6
    assert [r.getMessage() for r in caplog.records] == [
        "compiling numba kernels (first run, ~15 s)..."]


def test_a_multirun_ends_with_its_summary_and_the_next_command(tmp_path):
    done = hebbrun("-m", "experiment=convergence", "repeats=1", "protocol.episodes=1",
                   "protocol.ticks_per_episode=60", "runner.progress=false", "seed=0,1",
                   cwd=tmp_path)
    assert done.returncode == 0, done.stderr[-2000:]
    [sweep] = (tmp_path / "results" / ".hydra").iterdir()
    assert done.stdout.splitlines()[-2:] == [
        f"multirun: 2 point(s), 2 run(s), 0 failed; sweep folder results/.hydra/{sweep.name}",
        f"next: hebbrun-report {tmp_path / 'results' / 'convergence'}"]


def test_version_help_and_completion(tmp_path):
    from hebbrun import __version__

    assert hebbrun("--version", cwd=tmp_path).stdout == f"hebbrun {__version__}\n"
    report = subprocess.run([sys.executable, "-m", "hebbrun.report.cli", "--version"],
                            capture_output=True, text=True, timeout=120)
    assert (report.returncode, report.stdout) == (0, f"hebbrun {__version__}\n")
    shown = hebbrun("--help", cwd=tmp_path).stdout
    assert shown.startswith("hebbrun is powered by Hydra.")
    groups = shown.split("== Config ==")[0]
    assert "agent: constant, global_reward, hebbian, lqr," in groups
    assert "_schema" not in groups
    completion = hebbrun("-sc", "query=bash", cwd=tmp_path,
                         env={"COMP_LINE": "hebbrun agent="}).stdout.split()
    assert "agent=raahn" in completion
    assert not [c for c in completion if c.endswith("_schema")]
    assert not (tmp_path / "results").exists()


def test_the_hebbian_core_never_imports_torch():
    """Every torch/SB3 import is lazy: the core (the [rl] extra absent) imports neither."""
    modules = "hebbrun, hebbrun.agents, hebbrun.engine.runner, hebbrun.enjoy, hebbrun.report.cli"
    code = (f"import sys, {modules}; "
            "print(sorted(m for m in ('torch', 'stable_baselines3') if m in sys.modules))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120)
    assert done.stdout == "[]\n", done.stderr


BLOCK_RL = '''
import sys
class Missing:
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in ("torch", "stable_baselines3"):
            raise ModuleNotFoundError(f"No module named {name!r}", name=name)
sys.meta_path.insert(0, Missing())
'''


def test_a_ppo_agent_without_the_rl_extra_is_one_line(tmp_path):
    (tmp_path / "block").mkdir()
    (tmp_path / "block" / "sitecustomize.py").write_text(BLOCK_RL)
    done = hebbrun("experiment=ppo_cartpole_solve", "repeats=1", cwd=tmp_path,
                   env={"PYTHONPATH": os.pathsep.join(
                       [str(tmp_path / "block"), *filter(None, [os.environ.get("PYTHONPATH")])])})
    assert done.returncode == 2
    assert done.stderr == (
        "hebbrun: error: arms.ppo.agent.name: agent 'ppo' needs PyTorch and "
        "stable-baselines3, the optional extra: pip install 'hebbrun[rl]' (for PyTorch's CPU "
        "build, first: pip install torch --index-url https://download.pytorch.org/whl/cpu) "
        "(No module named 'stable_baselines3')\n")
    assert not (tmp_path / "results").exists()
