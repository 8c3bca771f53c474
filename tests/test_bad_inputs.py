"""Bad input through the real ``hebbrun`` command: one line, exit code 2, nothing created.

Each case runs the command's entry point in a fresh working directory (all cases in one
process, tests/cli_harness.py; a few are repeated as separate processes to show that is the
same) and asserts the exact message, the exit code and that the directory is unchanged: no
run folder, no ``results/<experiment>`` folder, no Hydra output folder or log file.
"""

from __future__ import annotations

import json
import os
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
               "allow_changed_code, progress_interval, loggers, mlflow_uri, save_agents")


def a_file(cwd: Path) -> None:
    (cwd / "afile").write_text("not a folder\n")


def a_folder_track(cwd: Path) -> None:
    (cwd / "maps" / "folder.xml").mkdir(parents=True)


def a_symlink_loop(cwd: Path) -> None:
    (cwd / "maps").mkdir()
    os.symlink("loop.xml", cwd / "maps" / "loop.xml")


def maps(cwd: Path, name: str, text: str) -> None:
    (cwd / "maps").mkdir(exist_ok=True)
    (cwd / "maps" / name).write_text(text)


def laughs_yaml(cwd: Path) -> None:
    """A YAML billion laughs: 9 levels of 9 aliases (9^9 = 387,420,489 strings) in 352
    bytes."""
    lines = ['a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]']
    for prev, name in zip("abcdefgh", "bcdefghi"):
        lines.append(f"{name}: &{name} [{','.join([f'*{prev}'] * 9)}]")
    maps(cwd, "laughs.yaml", "\n".join([*lines, "walls: *i"]) + "\n")


def self_alias_yaml(cwd: Path) -> None:
    maps(cwd, "loop.yaml", "walls: &w [*w]\n")


def laughs_xml(cwd: Path) -> None:
    entities = ['<!ENTITY l0 "lol">'] + [
        f'<!ENTITY l{k} "{"".join([f"&l{k - 1};"] * 10)}">' for k in range(1, 10)]
    maps(cwd, "laughs.xml", "<?xml version=\"1.0\"?>\n<!DOCTYPE m [\n" + "\n".join(entities)
         + "\n]>\n<Map><Robot><X>&l9;</X></Robot></Map>\n")


def external_entity_xml(cwd: Path) -> None:
    maps(cwd, "xxe.xml", '<?xml version="1.0"?>\n<!DOCTYPE m [<!ENTITY x SYSTEM '
         '"file:///etc/passwd">]>\n<Map><Robot><X>&x;</X><Y>1</Y></Robot></Map>\n')


def python_object_yaml(cwd: Path) -> None:
    maps(cwd, "object.yaml", 'walls: !!python/object/apply:os.system ["touch marker"]\n')


def huge_coordinates_xml(cwd: Path) -> None:
    walls = [(-1.7e308, -1.7e308, 1.7e308, 0), (0, -1.7e308, 1.7e308, 0),
             (1.7e308, -1.7e308, 0, 1.7e308), (1.7e308, 0, 0, 1.7e308)]
    entities = "".join(f'<Entity Type="Wall"><X>{x}</X><Y>{y}</Y><RelX>{rx}</RelX>'
                       f'<RelY>{ry}</RelY></Entity>' for x, y, rx, ry in walls)
    maps(cwd, "huge.xml", '<Map><Robot><X>0</X><Y>0</Y><Angle>0</Angle></Robot>'
         f'{entities}<Entity Type="Point"><X>1</X><Y>1</Y></Entity></Map>\n')


def huge_coordinates_json(cwd: Path) -> None:
    maps(cwd, "huge.json", json.dumps({
        "start": {"x": 0, "y": 0}, "centre": [1, 1],
        "loops": [[[-1.7e308, -1.7e308], [1.7e308, -1.7e308], [1.7e308, 1.7e308],
                   [-1.7e308, 1.7e308]]]}))


def yaml_true_for_a_number(cwd: Path) -> None:
    """A user's experiment file (YAML ``true`` where a number is meant)."""
    (cwd / "myconf" / "experiment").mkdir(parents=True)
    (cwd / "myconf" / "experiment" / "mine.yaml").write_text(
        "# @package _global_\nenv:\n  sensor_length: true\n")


def yaml_number_for_a_boolean(cwd: Path) -> None:
    (cwd / "myconf" / "experiment").mkdir(parents=True)
    (cwd / "myconf" / "experiment" / "mine.yaml").write_text(
        "# @package _global_\nenv:\n  terminate_on_crash: 0\n")


FINITE = "must be finite, got "


HUGE = ("repeats: 1,000,000,000 repeats x 1 arm(s) = 1,000,000,000 jobs, more than the "
        "1,000,000 a run holds (one part file and one manifest seed per job); split it into "
        "several runs")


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
    ("repeats-huge", ["repeats=1000000000"], None, HUGE),
    ("repeats-huge-dry-run", ["repeats=1000000000", "runner.dry_run=true"], None, HUGE),
    ("repeats-huge-arms", ["repeats=600000", "+arms.a.agent.rate=1", "+arms.b.agent.rate=2"],
     None, "repeats: 600,000 repeats x 2 arm(s) = 1,200,000 jobs, more than the 1,000,000 a "
     "run holds (one part file and one manifest seed per job); split it into several runs"),
    ("name-tab", ["experiment_name=a\tb"], None,
     "experiment_name: 'a\\tb' has a control character (\\t); use letters, digits, '_', '-' "
     "or '.'"),
    ("name-escape", ["experiment_name='a\x1b[31mb'"], None,
     "experiment_name: 'a\\x1b[31mb' has a control character (\\x1b); use letters, digits, "
     "'_', '-' or '.'"),
    ("override-tab-is-escaped", ["+arms.a\tb.agent.rate=1"], None,
     "+arms.a\\tb.agent.rate=1: not an override of the form key=value ..."),
    # the built-in components (their own messages; prefixes where the key lists may grow)
    ("builtin-readme-example", None, None, "agent.etaa: unknown key for agent 'raahn' ..."),
    ("builtin-close-key", None, None,
     "agent.learning_rat: unknown key for agent 'hebbian' (did you mean 'learning_rate'?) ..."),
    ("builtin-choice", None, None,
     "modulation.variant: 'eqn' is not one of 'code', 'equation'"),
    ("builtin-bound", None, None, "protocol.ticks: must be >= 1, got 0"),
    ("builtin-missing-track", None, None, "..."),
    ("builtin-track-folder", None, a_folder_track,
     "{cwd}/maps/folder.xml: a folder, not a track file"),
    ("builtin-track-symlink-loop", None, a_symlink_loop,
     "{cwd}/maps/loop.xml: a symlink loop (Too many levels of symbolic links)"),
    # NaN and inf pass no comparison: every float field refuses them (hebbrun.core.config)
    ("nan-max-turn", None, None, f"env.max_turn: {FINITE}nan"),
    ("nan-weight-cap", None, None, f"agent.weight_cap: {FINITE}nan"),
    ("inf-max-speed", None, None, f"env.max_speed: {FINITE}inf"),
    ("inf-max-speed-dry-run", None, None, f"env.max_speed: {FINITE}inf"),
    ("nan-sensor-length", None, None, f"env.sensor_length: {FINITE}nan"),
    ("nan-sensor-noise", None, None, f"env.sensor_noise: {FINITE}nan"),
    ("minus-inf-weight-noise", None, None, f"agent.weight_noise: {FINITE}-inf"),
    ("nan-in-a-list", None, None, f"agent.q: {FINITE}nan"),
    ("nan-pendulum-gravity", None, None, f"env.gravity: {FINITE}nan"),
    ("nan-protocol-reward", None, None, f"protocol.lap_reward: {FINITE}nan"),
    ("nan-in-an-arm", None, None, f"arms.x.env.max_turn: {FINITE}nan"),
    # cross-field rules, checked with the schema
    ("min-speed-above-max-speed", None, None,
     "env.min_speed: must be <= env.max_speed (15.0), got 20.0"),
    ("min-speed-above-max-speed-in-an-arm", None, None,
     "arms.x.env.min_speed: must be <= arms.x.env.max_speed (12.0), got 13.0"),
    ("dead-sensor-out-of-range", None, None,
     "env.dead_sensors: index 11 is not a rangefinder (n_sensors=11: indices 0 .. 10)"),
    ("car-parallel-word", None, None,
     "env.parallel: must be auto, true or false, got 'maybe'"),
    ("cartpole-unknown-gym-id", None, None,
     "env.gym_id: Environment `Nope` doesn't exist. Did you mean: `Hopper`?"),
    # booleans are booleans, numbers are numbers
    ("bool-for-a-float", None, None, "env.sensor_length: must be a number, got True"),
    ("bool-for-an-int", None, None, "env.n_sensors: must be an integer, got True"),
    ("number-for-a-bool", None, None, "env.terminate_on_crash: must be true or false, got 1"),
    ("word-for-a-bool", None, None, "protocol.learning: must be true or false, got 'yes'"),
    ("number-for-a-runner-bool", None, None, "runner.progress: must be true or false, got 0"),
    ("yaml-true-for-a-number", None, yaml_true_for_a_number,
     "env.sensor_length: must be a number, got True"),
    ("yaml-number-for-a-bool", None, yaml_number_for_a_boolean,
     "env.terminate_on_crash: must be true or false, got 0"),
    # hostile track files
    ("track-yaml-aliases", None, laughs_yaml,
     "{cwd}/maps/laughs.yaml: its aliases ('*name' repeats the value anchored as '&name') "
     "expand to more than 2,000,000 values; a map needs far fewer"),
    ("track-yaml-aliases-dry-run", None, laughs_yaml,
     "{cwd}/maps/laughs.yaml: its aliases ('*name' repeats the value anchored as '&name') "
     "expand to more than 2,000,000 values; a map needs far fewer"),
    ("track-yaml-self-alias", None, self_alias_yaml,
     "{cwd}/maps/loop.yaml: an alias refers to the value it lies in (a value that contains "
     "itself); a map is plain data"),
    ("track-xml-entities", None, laughs_xml,
     "{cwd}/maps/laughs.xml: malformed XML (limit on input amplification factor (from DTD and "
     "entities) breached: line 14, column 15)"),
    ("track-xml-external-entity", None, external_entity_xml,
     "{cwd}/maps/xxe.xml: malformed XML (undefined entity &x;: line 3, column 15)"),
    ("track-yaml-python-object", None, python_object_yaml,
     "{cwd}/maps/object.yaml: malformed YAML (could not determine a constructor for the tag "
     "'tag:yaml.org,2002:python/object/apply:os.system')"),
    ("track-huge-coordinates", None, huge_coordinates_xml,
     "{cwd}/maps/huge.xml: wall 0 has a coordinate beyond +-1e+09 units (-1.7e+308); a map's "
     "coordinates must be within it"),
    ("track-huge-coordinates-json", None, huge_coordinates_json,
     "{cwd}/maps/huge.json: wall 0 has a coordinate beyond +-1e+09 units (-1.7e+308); a map's "
     "coordinates must be within it"),
]
BUILTIN_ARGS = {
    "builtin-readme-example": ["agent.etaa=0.1"],
    "builtin-close-key": ["agent=hebbian", "agent.learning_rat=0.1"],
    "builtin-choice": ["modulation.variant=eqn"],
    "builtin-bound": ["protocol=laps", "protocol.ticks=0"],
    "builtin-missing-track": ["env.track=maps/missing.xml"],
    "builtin-track-folder": ["env.track=maps/folder.xml"],
    "builtin-track-symlink-loop": ["env.track=maps/loop.xml"],
    "nan-max-turn": ["env.max_turn=nan"],
    "nan-weight-cap": ["agent.weight_cap=nan"],
    "inf-max-speed": ["env.max_speed=inf"],
    "inf-max-speed-dry-run": ["env.max_speed=inf", "runner.dry_run=true"],
    "nan-sensor-length": ["env.sensor_length=nan"],
    "nan-sensor-noise": ["env.sensor_noise=nan"],
    "minus-inf-weight-noise": ["agent.weight_noise=-inf"],
    "nan-in-a-list": ["experiment=lqr_cartpole_solve", "agent.q=[1,1,1,nan]"],
    "nan-pendulum-gravity": ["env=double_pendulum", "env.gravity=nan"],
    "nan-protocol-reward": ["protocol=laps", "protocol.lap_reward=nan"],
    "nan-in-an-arm": ["+arms.x.env.max_turn=nan"],
    "min-speed-above-max-speed": ["env.min_speed=20"],
    "min-speed-above-max-speed-in-an-arm": ["+arms.x.env.min_speed=13",
                                            "+arms.x.env.max_speed=12"],
    "dead-sensor-out-of-range": ["env.dead_sensors=[11]"],
    "car-parallel-word": ["env.parallel=maybe"],
    "cartpole-unknown-gym-id": ["experiment=cartpole_solve", "env.gym_id=Nope-v0"],
    "bool-for-a-float": ["env.sensor_length=true"],
    "bool-for-an-int": ["env.n_sensors=true"],
    "number-for-a-bool": ["env.terminate_on_crash=1"],
    "word-for-a-bool": ["protocol=laps", "protocol.learning=yes"],
    "number-for-a-runner-bool": ["runner.progress=0"],
    "yaml-true-for-a-number": ["--config-dir=myconf", "experiment=mine"],
    "yaml-number-for-a-bool": ["--config-dir=myconf", "experiment=mine"],
    "track-yaml-aliases": ["env.track=maps/laughs.yaml"],
    "track-yaml-aliases-dry-run": ["env.track=maps/laughs.yaml", "runner.dry_run=true"],
    "track-yaml-self-alias": ["env.track=maps/loop.yaml"],
    "track-xml-entities": ["env.track=maps/laughs.xml"],
    "track-xml-external-entity": ["env.track=maps/xxe.xml"],
    "track-yaml-python-object": ["env.track=maps/object.yaml"],
    "track-huge-coordinates": ["env.track=maps/huge.xml"],
    "track-huge-coordinates-json": ["env.track=maps/huge.json"],
}


def case_args(case_id: str, args: list[str] | None) -> list[str]:
    if args is None:
        progress = [] if case_id == "number-for-a-runner-bool" else ["runner.progress=false"]
        return [*BUILTIN_ARGS[case_id], *progress]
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


# --------------------------------------------------------------------------- runs and resumes


def in_process(monkeypatch, cwd: Path, args: list[str]) -> dict:
    """One case through the entry point in this process (tests/cli_harness.py)."""
    from cli_harness import run_case

    monkeypatch.setattr(sys, "argv", list(sys.argv))
    monkeypatch.chdir(cwd)
    return run_case(args, str(cwd))


def errors(outcome: dict) -> list[str]:
    """The stderr lines that are not log lines or the run folder notice."""
    return [line for line in outcome["stderr"].splitlines()
            if not line.startswith(("[", "hebbrun: run folder "))]


def snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file()}


def test_a_resume_refuses_an_edited_config_yaml(tmp_path, monkeypatch):
    """config.yaml is an input of a resume like any file: the manifest records its sha256
    when the run starts, and a resume with another config.yaml (ticks 200 -> 2000) is
    refused before anything changes, instead of mixing repeats of two configs."""
    import hashlib

    done = in_process(monkeypatch, tmp_path, [*COUNTING, "repeats=2"])
    assert done["code"] == 0, done
    run_dir = next((tmp_path / "results" / "counting").iterdir())
    (run_dir / ".parts" / "counting_agent" / "r00001.json").unlink()
    manifest = json.loads((run_dir / "manifest.json").read_text())
    manifest["status"] = "failed"
    (run_dir / "manifest.json").write_text(json.dumps(manifest))
    config = (run_dir / "config.yaml").read_text()
    assert "episodes: 3" in config
    (run_dir / "config.yaml").write_text(config.replace("episodes: 3", "episodes: 30"))
    before = snapshot(run_dir)
    outcome = in_process(monkeypatch, tmp_path, [f"runner.resume={run_dir}",
                                                 "runner.progress=false"])
    now = hashlib.sha256((run_dir / "config.yaml").read_bytes()).hexdigest()
    assert outcome["code"] == 2, outcome
    assert outcome["stderr"].splitlines() == [
        f"hebbrun: error: config.yaml: {run_dir}/config.yaml changed since the run started "
        f"(sha256 {manifest['config_sha256'][:12]} -> {now[:12]}); a resume never mixes "
        "configs: restore it, or start a new run"]
    assert snapshot(run_dir) == before


def test_a_resume_of_a_manifest_without_the_config_sha256_is_refused(tmp_path, monkeypatch):
    """A run folder older than the config record cannot show that config.yaml is the one it
    started with: refused, as one without an inputs record is."""
    done = in_process(monkeypatch, tmp_path, [*COUNTING, "repeats=1"])
    assert done["code"] == 0, done
    run_dir = next((tmp_path / "results" / "counting").iterdir())
    manifest = json.loads((run_dir / "manifest.json").read_text())
    manifest["status"] = "interrupted"
    del manifest["config_sha256"]
    (run_dir / "manifest.json").write_text(json.dumps(manifest))
    before = snapshot(run_dir)
    outcome = in_process(monkeypatch, tmp_path, [f"runner.resume={run_dir}"])
    assert outcome["code"] == 2, outcome
    assert outcome["stderr"].splitlines() == [
        "hebbrun: error: runner.resume: the run's manifest records no config_sha256 (made by an "
        "older hebbrun), so a resume cannot check config.yaml; start a new run"]
    assert snapshot(run_dir) == before


def test_a_failing_batch_of_many_seeds_is_one_short_line(tmp_path, monkeypatch):
    """The error of a batch of 5,000 repeats names its first and last seed and how many,
    on stderr, in the manifest and in run.log (it listed every seed: ~100 kB a line)."""
    from hebbrun.engine.experiment import job_seed

    def seed(repeat: int) -> str:
        stream = job_seed(0, "counting_agent", repeat)
        return f"{stream.entropy}:{'-'.join(map(str, stream.spawn_key))}"

    outcome = in_process(monkeypatch, tmp_path,
                         [*COUNTING, "repeats=5000", "protocol.fail_repeat=0"])
    expected = (f"arm 'counting_agent' repeats 0-4999 (5,000 seeds {seed(0)} ... {seed(4999)})"
                " failed: ValueError: scripted failure")
    assert outcome["code"] == 1, outcome
    assert errors(outcome) == [f"hebbrun: error: {expected}"]
    run_dir = next((tmp_path / "results" / "counting").iterdir())
    assert json.loads((run_dir / "manifest.json").read_text())["error"] == expected
    assert f"run failed: {expected}\n" in (run_dir / "run.log").read_text()


def test_workers_are_capped_at_the_batches(tmp_path, monkeypatch):
    """runner.workers=8 for 2 jobs starts 2 worker processes, and says so."""
    from hebbrun.engine import workers

    started = []
    real_init = workers.WorkerPool.__init__

    def counting_init(self, n: int) -> None:
        started.append(n)
        real_init(self, n)

    monkeypatch.setattr(workers.WorkerPool, "__init__", counting_init)
    outcome = in_process(monkeypatch, tmp_path, [*COUNTING, "repeats=2", "runner.workers=8"])
    assert outcome["code"] == 0, outcome
    assert started == [2]
    log_text = next((tmp_path / "results" / "counting").iterdir()).joinpath("run.log").read_text()
    assert ("runner.workers: 8 capped at 2 (one worker per batch: 2 batch(es) of 2 pending "
            "job(s))") in log_text
    dry = in_process(monkeypatch, tmp_path, [*COUNTING, "repeats=2", "runner.workers=8",
                                             "runner.dry_run=true"])
    assert "plan: 2 batch(es) on 2 worker(s)" in dry["stdout"]


def test_the_planned_memory_splits_a_batch_or_refuses_one_seed(tmp_path, monkeypatch):
    """The raahn learner plans its novelty buffers (Learner.planned_bytes): a batch that
    does not fit half the machine's memory is split (said in the dry run; no number
    changes), and a seed that alone does not fit is refused with the figures."""
    from hebbrun.engine import runner

    monkeypatch.setattr(runner, "machine_memory", lambda: 20 * 2**20)
    dry = in_process(monkeypatch, tmp_path, ["runner.progress=false", "agent=raahn",
                                             "repeats=50", "runner.dry_run=true"])
    assert dry["code"] == 0, dry
    # 17.8 MiB of novelty buffers and 3.8 MiB for the recorded trajectory of repeat 0
    assert ("runner.batch_size: arm 'raahn': a batch of 50 seeds plans 21.6 MiB, more than "
            "the 10.0 MiB a worker may use; lowered to 17") in dry["stdout"].splitlines()
    assert "plan: 3 batch(es) on 1 worker(s)" in dry["stdout"]
    monkeypatch.setattr(runner, "machine_memory", lambda: 512 * 2**10)
    before = listing(tmp_path)
    refused = in_process(monkeypatch, tmp_path, ["runner.progress=false", "agent=raahn",
                                                 "repeats=2", "protocol.record_repeats=0"])
    assert refused["code"] == 2, refused
    assert refused["stderr"].splitlines() == [
        "hebbrun: error: agent: arm 'raahn': one seed of agent 'raahn' plans 363.7 KiB, more "
        "than the 256.0 KiB a worker may use (50% of this machine's 512.0 KiB over 1 "
        "worker(s))"]
    refused = in_process(monkeypatch, tmp_path, ["runner.progress=false", "agent=raahn",
                                                 "repeats=2"])
    assert refused["code"] == 2, refused
    assert refused["stderr"].splitlines() == [
        "hebbrun: error: protocol.record_repeats: arm 'raahn': one seed plans 4.2 MiB (agent "
        "'raahn' 363.7 KiB, its recorded trajectory 3.8 MiB), more than the 256.0 KiB a "
        "worker may use (50% of this machine's 512.0 KiB over 1 worker(s)); record fewer "
        "repeats (0: none)"]
    assert listing(tmp_path) == before


def test_recorded_trajectories_are_planned_per_tick_and_recorded_car():
    """The car protocols plan what a recording holds: per tick three small arrays (about
    125 bytes each) and 25 bytes per recorded car; the first record_repeats cars of a batch."""
    from hebbrun.protocols.car_session import recording_bytes

    assert recording_bytes(10_000, 1, 50) == 10_000 * (375 + 25)
    assert recording_bytes(10_000, 3, 2) == 10_000 * (375 + 2 * 25)
    assert recording_bytes(10_000, 0, 50) == 0


def test_raahn_plans_what_its_novelty_buffer_allocates():
    """planned_bytes is the buffer's real allocation (plus the autoencoder weights)."""
    from hebbrun.agents.novelty_buffer import BatchNoveltyBuffer
    from hebbrun.agents.raahn import RaahnConfig, RaahnLearner
    from hebbrun.core.declarations import EnvDeclaration

    cfg = RaahnConfig(buffer_capacity=60, novelty_neighbours=7, features=3)
    env = EnvDeclaration(name="car_track", observation_dim=11, action="continuous",
                         action_dim=1)
    buffer = BatchNoveltyBuffer(4, 60, 7, 11)
    arrays = (buffer.experiences, buffer.scores, buffer.fill, buffer.knn_dist,
              buffer.knn_index, buffer.knn_count)
    allocated = sum(a.nbytes for a in arrays) - buffer.fill.nbytes + 4 * 3 * 11 * 8
    assert RaahnLearner.planned_bytes(cfg, env, 4) == allocated


@pytest.mark.parametrize("arm, message", [
    ("a\tb", "arms: 'a\\tb' has a control character (\\t); use letters, digits, '_', '-' or "
             "'.'"),
    ("a\nb", "arms: 'a\\nb' has a control character (\\n); use letters, digits, '_', '-' or "
             "'.'"),
    ("a/b", "arms.a/b: not a plain arm name (it names the folder .parts/<arm>: no '/', not "
            "empty, not starting with '.')"),
])
def test_arm_names_with_control_characters_are_refused(tmp_path, arm, message):
    from omegaconf import OmegaConf

    from hebbrun.core.config import ConfigError
    from hebbrun.engine.cli import run_config

    cfg = OmegaConf.create({
        "experiment_name": "counting", "repeats": 1, "arms": {arm: {}},
        "env": {"name": "counting_env"}, "agent": {"name": "counting_agent"},
        "modulation": {"name": "counting_modulation"}, "protocol": {"name": "counting"},
        "runner": {"results_dir": str(tmp_path / "results"), "progress": False}})
    with pytest.raises(ConfigError) as refused:
        run_config(cfg)
    assert str(refused.value) == message
    assert listing(tmp_path) == []


# --------------------------------------------------------------------------- the environment


def command(args: list[str], cwd: Path, **env: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", *args], cwd=cwd, capture_output=True,
                          text=True, timeout=300, env={**os.environ, **env})


def test_a_plugin_module_that_cannot_be_imported_is_one_line(tmp_path):
    """HEBBRUN_PLUGINS names modules to import; a typo is bad input naming the variable,
    for hebbrun and hebbrun-report alike."""
    done = command(["hebbrun.engine.cli", "runner.dry_run=true"], tmp_path,
                   HEBBRUN_PLUGINS="nope")
    assert (done.returncode, done.stderr) == (
        2, "hebbrun: error: HEBBRUN_PLUGINS: cannot import 'nope' (No module named 'nope')\n")
    fixtures = ROOT / "tests" / "fixtures" / "report" / "results"
    report = command(["hebbrun.report.cli", str(fixtures), "--out", str(tmp_path / "out")],
                     tmp_path, HEBBRUN_PLUGINS="plugins.counting_protocol,nope")
    assert (report.returncode, report.stderr) == (
        2, "hebbrun-report: error: HEBBRUN_PLUGINS: cannot import 'nope' (No module named "
           "'nope')\n")
    assert listing(tmp_path) == []


@pytest.mark.parametrize("args, message", [
    (["agent.etaa=0.1"], "agent.etaa: unknown key for agent 'raahn' "),
    (["sed=3"], "sed: unknown key (did you mean 'seed'?) "),
    (["repeats=0"], "repeats: must be >= 1, got 0"),
])
def test_hydra_full_error_in_the_environment_keeps_the_one_line_contract(tmp_path, args,
                                                                         message):
    """HYDRA_FULL_ERROR=1 (a user's Hydra habit) does not turn bad input into a traceback:
    still one line and exit code 2 (a bug prints its traceback whatever it says)."""
    done = command(["hebbrun.engine.cli", "runner.progress=false", *args], tmp_path,
                   HYDRA_FULL_ERROR="1")
    assert done.returncode == 2, done.stderr
    lines = done.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"hebbrun: error: {message}"), lines
    assert listing(tmp_path) == []


# --------------------------------------------------------------------------- sweeps


def test_a_dead_sweep_worker_fails_only_its_own_point(tmp_path):
    """A joblib multirun whose worker process is killed (SIGKILL, as by the OOM killer)
    runs the other points and lists the dead one as failed (loky's TerminatedWorkerError
    used to stop the sweep, kill the sibling and never run the rest)."""
    done = command(["hebbrun.engine.cli", "-m", *COUNTING, "repeats=1", "protocol.sleep_s=1",
                    "protocol.die_repeat=-1,0,-1", "hydra/launcher=joblib",
                    "hydra.launcher.n_jobs=2"], tmp_path)
    assert done.returncode == 1, done.stderr[-2000:]
    lines = done.stderr.splitlines()  # (and Python's note of the dead worker's semaphores)
    summary = lines.index("hebbrun: 1 of 3 sweep point(s) failed:")
    assert lines[summary:summary + 2] == [
        "hebbrun: 1 of 3 sweep point(s) failed:",
        "  #1 protocol.die_repeat=0: the worker process running this point died "
        "(TerminatedWorkerError: exit codes {SIGKILL(-9)})"]
    statuses = [json.loads((run / "manifest.json").read_text())["status"]
                for run in (tmp_path / "results" / "counting").iterdir()]
    assert statuses.count("complete") == 2
