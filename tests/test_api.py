"""``hebbrun.run``: the Python API composes like the command, returns the run folder, raises
ConfigError on bad input (nothing created); the README's notebook example runs as printed."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

import hebbrun
from hebbrun.core.config import ConfigError

ROOT = Path(__file__).resolve().parent.parent
PLUGIN_CONF = ROOT / "tests" / "plugins" / "conf"
COUNTING = ["protocol=counting", "env=counting_env", "agent=counting_agent",
            "modulation=counting_modulation"]


def readme_example() -> str:
    """The Python block of the README's "From Python" section."""
    section = (ROOT / "README.md").read_text().split("### From Python", 1)[1]
    return re.search(r"```python\n(.*?)```", section, re.S).group(1)


def test_the_readme_notebook_example_runs(tmp_path):
    code = readme_example()
    assert len(code.strip().splitlines()) == 5
    # a notebook shows the value of the last line: print it
    *body, last = code.strip().splitlines()
    script = "\n".join([*body, f"print({last.split('  #')[0]})"])
    done = subprocess.run([sys.executable, "-c", script], cwd=tmp_path, capture_output=True,
                          text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    [run_dir] = (tmp_path / "results" / "crash_count").iterdir()
    assert (run_dir / "runs.csv").is_file()
    table = done.stdout.strip().splitlines()[-5:]
    assert table[0].split() == ["success", "final_laps"] and table[1].split() == ["arm"]
    assert sorted(line.split()[0] for line in table[2:]) == ["global_reward", "hebbian", "raahn"]
    # the end-of-run summary came first
    assert f"next: hebbrun-report {run_dir}" in done.stdout


def test_run_returns_the_run_folder_and_composes_like_the_command(tmp_path):
    run_dir = hebbrun.run(None, [*COUNTING, "repeats=2", "seed=3"], config_dir=PLUGIN_CONF,
                          cwd=tmp_path)
    assert isinstance(run_dir, Path) and run_dir.parent == tmp_path / "results" / "counting"
    config = yaml.safe_load((run_dir / "config.yaml").read_text())
    assert (config["seed"], config["repeats"], config["agent"]["name"]) == (3, 2, "counting_agent")
    assert config["runner"]["progress"] is False  # progress bars off by default
    again = hebbrun.run(None, [*COUNTING, "repeats=2", "seed=3"], config_dir=PLUGIN_CONF,
                        cwd=tmp_path)
    assert (again / "runs.csv").read_bytes() == (run_dir / "runs.csv").read_bytes()


def test_progress_is_asked_for_or_overridden(tmp_path):
    def progress(**kwargs) -> bool:
        run_dir = hebbrun.run(None, [*COUNTING, "repeats=1", *kwargs.pop("overrides", [])],
                              config_dir=PLUGIN_CONF, cwd=tmp_path, **kwargs)
        return yaml.safe_load((run_dir / "config.yaml").read_text())["runner"]["progress"]

    assert progress(progress=True) is True
    assert progress(overrides=["runner.progress=true"]) is True


def test_a_preset_by_name_and_a_dry_run(tmp_path, capsys):
    assert hebbrun.run("crash_count", ["runner.dry_run=true"], cwd=tmp_path) is None
    assert "experiment crash_count: protocol crash_count, 3 arm(s) x 5 repeat(s)" in \
        capsys.readouterr().out
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("experiment, overrides, message", [
    ("crash_cont", [], "experiment: no option 'crash_cont' (did you mean 'crash_count'?) "
                       "(options: "),
    ("crash_count", ["agent.learning_rat=0.1"], "agent.learning_rat: unknown key for agent "),
    ("crash_count", ["repeats=["], "repeats=[: not an override of the form key=value"),
    ("crash_count", ["repeats=0"], "repeats: must be >= 1, got 0"),
    ("crash_count", ["objective=final_lap:mean"],
     "objective: 'final_lap' is not a runs.csv column of protocol crash_count (did you mean "
     "'final_laps'?)"),
    ("crash_count", "repeats=2", "overrides: a list of overrides, not the string 'repeats=2'"),
])
def test_bad_input_raises_config_error_and_creates_nothing(tmp_path, experiment, overrides,
                                                           message):
    with pytest.raises(ConfigError) as caught:
        hebbrun.run(experiment, overrides, cwd=tmp_path)
    assert str(caught.value).startswith(message)
    assert list(tmp_path.iterdir()) == []


def test_a_missing_config_dir_is_bad_input(tmp_path):
    with pytest.raises(ConfigError, match=f"^config_dir: {tmp_path}/nowhere is not a folder$"):
        hebbrun.run(None, COUNTING, config_dir=tmp_path / "nowhere", cwd=tmp_path)


def test_the_callers_hydra_stays_initialised(tmp_path):
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    from hebbrun.engine.cli import CONFIG_DIR

    with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
        hebbrun.run(None, [*COUNTING, "repeats=1"], config_dir=PLUGIN_CONF, cwd=tmp_path)
        assert GlobalHydra.instance().is_initialized()
        assert compose("config", overrides=["repeats=4"]).repeats == 4


def test_an_objective_may_name_a_column_its_protocol_config_switches_on(tmp_path, capsys):
    """ticks_to_frozen_success exists in runs.csv only with protocol.eval_every > 0: it is an
    objective then, and refused (with the columns the run has) when the evaluation is off."""
    frozen = ["objective=ticks_to_frozen_success:median", "runner.dry_run=true"]
    assert hebbrun.run("crash_count", [*frozen, "protocol.eval_every=2500"], cwd=tmp_path) is None
    with pytest.raises(ConfigError, match="^objective: 'ticks_to_frozen_success' is not a "
                                          "runs.csv column of protocol crash_count"):
        hebbrun.run("crash_count", frozen, cwd=tmp_path)
    assert list(tmp_path.iterdir()) == []
