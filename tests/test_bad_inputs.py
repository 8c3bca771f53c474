"""Bad input through the real ``hebbrun`` command: one line, exit code 2, nothing created.

Each case runs the command's entry point in a fresh working directory (all cases in one
process, tests/cli_harness.py; a few are repeated as separate processes to show that is the
same) and asserts the exact message, the exit code and that the directory is unchanged: no
run folder, no ``results/<experiment>`` folder, no Hydra output folder or log file.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PLUGIN_CONF = ROOT / "tests" / "plugins" / "conf"
COUNTING = ["-cd", str(PLUGIN_CONF), "protocol=counting", "env=counting_env",
            "agent=counting_agent", "modulation=counting_modulation", "runner.progress=false"]
TOP_KEYS = ("experiment_name, seed, repeats, objective, arms, env, agent, modulation, protocol, "
            "runner")
RUNNER_KEYS = ("results_dir, workers, batch_size, resume, dry_run, progress, threads, "
               "allow_changed_code")


def a_file(cwd: Path) -> None:
    (cwd / "afile").write_text("not a folder\n")


# (id, arguments after COUNTING (None: the built-in config), setup, expected message after
# "hebbrun: error: "; {cwd} is the case's directory; a trailing "..." matches a prefix)
CASES = [
    ("repeats-float", ["repeats=1.5"], None, "repeats: must be an integer, got 1.5"),
    ("seed-float", ["seed=1.7"], None, "seed: must be an integer, got 1.7"),
    ("repeats-word", ["repeats=two"], None, "repeats: must be an integer, got 'two'"),
    ("repeats-bool", ["repeats=true"], None, "repeats: must be an integer, got True"),
    ("repeats-null", ["repeats=null"], None, "repeats: must be an integer, got null"),
    ("seed-negative", ["seed=-1"], None, "seed: must be >= 0, got -1"),
    ("seed-exponent", ["seed=1e3"], None, "seed: must be an integer, got 1000.0"),
    ("repeats-zero", ["repeats=0"], None, "repeats: must be >= 1, got 0"),
    ("name-slash", ["experiment_name=a/b"], None,
     "experiment_name: 'a/b' is not one plain folder name (no '/')"),
    ("name-dotdot", ["experiment_name=.."], None,
     "experiment_name: '..' is not one plain folder name"),
    ("name-empty", ["experiment_name="], None,
     "experiment_name: empty (it names the folder results/<experiment_name>)"),
    ("name-hidden", ["experiment_name=.hydra"], None,
     "experiment_name: '.hydra' starts with '.' (a hidden folder)"),
    ("name-interpolation", ["experiment_name=${nope}"], None,
     "experiment_name: Interpolation key 'nope' not found"),
    ("results-file", ["runner.results_dir=afile"], a_file,
     "runner.results_dir: {cwd}/afile is not a folder"),
    ("results-under-file", ["runner.results_dir=afile/sub"], a_file,
     "runner.results_dir: {cwd}/afile is not a folder"),
    ("results-proc", ["runner.results_dir=/proc/hebbrun"], None,
     "runner.results_dir: /proc/hebbrun is not writable (cannot create a folder in /proc: "
     "No such file or directory)"),
    ("experiment-folder-is-file", ["runner.results_dir=.", "experiment_name=afile"], a_file,
     "experiment_name: {cwd}/afile is not a folder"),
    ("unknown-agent-key", ["agent.rat=0.1"], None,
     "agent.rat: unknown key for agent 'counting_agent' (did you mean 'rate'?) "
     "(accepts: name, rate)"),
    ("unknown-agent-key-added", ["+agent.rat=0.1"], None,
     "agent.rat: unknown key for agent 'counting_agent' (did you mean 'rate'?) "
     "(accepts: name, rate)"),
    ("unknown-top-key", ["sed=3"], None,
     f"sed: unknown key (did you mean 'seed'?) (accepts: {TOP_KEYS})"),
    ("unknown-group", ["agnet=counting_agent"], None,
     f"agnet: unknown key (did you mean 'agent'?) (accepts: {TOP_KEYS})"),
    ("unknown-runner-key", ["runner.workerz=2"], None,
     f"runner.workerz: unknown key (did you mean 'workers'?) (accepts: {RUNNER_KEYS})"),
    ("runner-workers-zero", ["runner.workers=0"], None, "runner.workers: must be >= 1, got 0"),
    ("runner-batch-negative", ["runner.batch_size=-1"], None,
     "runner.batch_size: must be >= 0, got -1"),
    ("runner-threads-negative", ["runner.threads=-1"], None,
     "runner.threads: must be >= 0, got -1"),
    ("runner-workers-float", ["runner.workers=1.5"], None,
     "runner.workers: must be an integer, got 1.5"),
    ("objective-column", ["objective=totl:mean"], None,
     "objective: 'totl' is not a runs.csv column of protocol counting (did you mean 'total'?) "
     "(columns: total)"),
    ("objective-aggregate", ["objective=total:avg"], None,
     "objective: aggregate 'avg' is not one of mean, median, min, max (the form is "
     "<runs.csv column>:<aggregate>)"),
    ("unknown-option", ["agent=counting_agnet"], None,
     "agent: no option 'counting_agnet' (did you mean 'counting_agent'?) (options: ..."),
    ("unknown-experiment", ["experiment=crash_cont"], None,
     "experiment: no option 'crash_cont' (did you mean 'crash_count'?) (options: ..."),
    ("unknown-launcher", ["hydra/launcher=jobllib"], None,
     "hydra/launcher: no option 'jobllib' (did you mean 'joblib'?) (options: basic, joblib, "
     "submitit_local, submitit_slurm)"),
    ("unknown-env-name", ["env.name=nowhere"], None,
     "env.name: unknown env 'nowhere' (known: ..."),
    ("unparsable-override", ["repeats=["], None,
     "repeats=[: not an override of the form key=value (no viable alternative at input '[')"),
    ("override-without-value", ["seed"], None,
     "seed: not an override of the form key=value (Error parsing override 'seed')"),
    ("append-existing", ["+seed=3"], None, "seed: already set (override it without the '+')"),
    ("delete-missing", ["~foo"], None, "foo: nothing to delete (no such key)"),
    ("arm-not-declared", ["arms.x.agent.rate=1"], None,
     "arms.x: no such key (to add one: +arms.x.agent.rate=...)"),
    ("arm-unknown-group", ["+arms.x.agnet.rate=1"], None,
     "arms.x.agnet: unknown key (an arm may set agent, modulation, env)"),
    ("arm-unknown-key", ["+arms.x.agent.rat=1"], None,
     "arms.x.agent.rat: unknown key for agent 'counting_agent' (did you mean 'rate'?) "
     "(accepts: name, rate)"),
    ("dry-run-checks-too", ["runner.dry_run=true", "repeats=0"], None,
     "repeats: must be >= 1, got 0"),
    ("dry-run-checks-results-dir", ["runner.dry_run=true", "runner.results_dir=afile"], a_file,
     "runner.results_dir: {cwd}/afile is not a folder"),
    ("resume-nowhere", ["runner.resume=nowhere"], None,
     "runner.resume: {cwd}/nowhere is not a hebbrun run folder (no manifest.json and "
     "config.yaml)"),
    # the built-in components (their own messages; prefixes where the key lists may grow)
    ("builtin-readme-example", None, None, "agent.etaa: unknown key for agent 'raahn' ..."),
    ("builtin-close-key", None, None,
     "agent.learning_rat: unknown key for agent 'hebbian' (did you mean 'learning_rate'?) ..."),
    ("builtin-choice", None, None,
     "modulation.variant: 'eqn' is not one of 'code', 'equation'"),
    ("builtin-bound", None, None, "protocol.ticks: must be >= 1, got 0"),
    ("builtin-missing-track", None, None, "..."),
]
BUILTIN_ARGS = {
    "builtin-readme-example": ["agent.etaa=0.1"],
    "builtin-close-key": ["agent=hebbian", "agent.learning_rat=0.1"],
    "builtin-choice": ["modulation.variant=eqn"],
    "builtin-bound": ["protocol=laps", "protocol.ticks=0"],
    "builtin-missing-track": ["env.track=maps/missing.xml"],
}


def case_args(case_id: str, args: list[str] | None) -> list[str]:
    if args is None:
        return ["runner.progress=false", *BUILTIN_ARGS[case_id]]
    return [*COUNTING, *args]


def listing(folder: Path) -> list[str]:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


@pytest.fixture(scope="module")
def outcomes(tmp_path_factory) -> dict[str, dict]:
    root = tmp_path_factory.mktemp("bad_inputs")
    cases, folders = [], {}
    for case_id, args, setup, _ in CASES:
        cwd = root / case_id
        cwd.mkdir()
        if setup is not None:
            setup(cwd)
        folders[case_id] = (cwd, listing(cwd))
        cases.append({"args": case_args(case_id, args), "cwd": str(cwd)})
    table = root / "cases.json"
    table.write_text(json.dumps(cases))
    done = subprocess.run([sys.executable, str(ROOT / "tests" / "cli_harness.py"), str(table)],
                          capture_output=True, text=True, timeout=600, cwd=root)
    assert done.returncode == 0, done.stderr[-3000:]
    results = json.loads(done.stdout)
    return {case_id: {**result, "cwd": folders[case_id][0], "before": folders[case_id][1]}
            for (case_id, *_), result in zip(CASES, results)}


@pytest.mark.parametrize("case_id, expected", [(c[0], c[3]) for c in CASES],
                         ids=[c[0] for c in CASES])
def test_bad_input_is_one_line_exit_2_and_creates_nothing(outcomes, case_id, expected):
    outcome = outcomes[case_id]
    cwd = outcome["cwd"]
    assert outcome["code"] == 2, outcome
    lines = outcome["stderr"].strip().splitlines()
    assert len(lines) == 1, outcome["stderr"]
    expected = "hebbrun: error: " + expected.format(cwd=cwd)
    if expected.endswith("..."):
        assert lines[0].startswith(expected[:-3]), lines[0]
    else:
        assert lines[0] == expected
    assert listing(cwd) == outcome["before"]


@pytest.mark.parametrize("case_id", ["repeats-float", "unknown-agent-key", "results-file"])
def test_a_separate_process_prints_the_same(outcomes, case_id):
    args = next(c[1] for c in CASES if c[0] == case_id)
    outcome = outcomes[case_id]
    done = subprocess.run([sys.executable, "-m", "hebbrun.engine.cli", *case_args(case_id, args)],
                          cwd=outcome["cwd"], capture_output=True, text=True, timeout=300)
    assert (done.returncode, done.stderr) == (outcome["code"], outcome["stderr"])
    assert listing(outcome["cwd"]) == outcome["before"]


def test_a_read_only_results_folder_is_refused(tmp_path, monkeypatch):
    """The probe of hebbrun.engine.runner.check_results_dir meets a folder it may not write into
    (Permission denied; simulated in-process, since root may write into any folder): one
    line, exit code 2, nothing created."""
    import tempfile

    from cli_harness import run_case

    from hebbrun.engine import runner

    (tmp_path / "ro").mkdir()
    real_mkdtemp = tempfile.mkdtemp

    def mkdtemp(*args, **kwargs):
        if Path(kwargs.get("dir", "")) == tmp_path / "ro":
            raise PermissionError(13, "Permission denied", str(tmp_path / "ro"))
        return real_mkdtemp(*args, **kwargs)

    monkeypatch.setattr(runner.tempfile, "mkdtemp", mkdtemp)
    monkeypatch.setattr(sys, "argv", list(sys.argv))
    before = listing(tmp_path)
    monkeypatch.chdir(tmp_path)
    outcome = run_case([*COUNTING, "runner.results_dir=ro"], str(tmp_path))
    assert outcome["code"] == 2, outcome
    assert outcome["stderr"].splitlines() == [
        f"hebbrun: error: runner.results_dir: {tmp_path}/ro is not writable (cannot create a "
        f"folder in {tmp_path}/ro: Permission denied)"]
    assert listing(tmp_path) == before
