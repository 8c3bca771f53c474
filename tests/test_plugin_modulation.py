"""A plugin modulation (tests/plugins/speed_change.py + conf/modulation/speed_change.yaml) and a
plugin particular reward (tests/plugins/speed_reward.py, no YAML) run through the real command
line on the car with no edit to hebbrun, and are refused in one line where they do not fit."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

ROOT = Path(__file__).resolve().parents[1]
PLUGIN_CONF = ROOT / "tests" / "plugins" / "conf"
PLUGINS = "plugins.speed_change,plugins.speed_reward"


def _hebbrun(tmp_path: Path, *overrides: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "HEBBRUN_PLUGINS": PLUGINS,
           "PYTHONPATH": os.pathsep.join(filter(None, [str(ROOT / "tests"),
                                                        os.environ.get("PYTHONPATH", "")]))}
    return subprocess.run([sys.executable, "-m", "hebbrun.engine.cli", "-cd", str(PLUGIN_CONF),
                           "repeats=2", "runner.progress=false", *overrides],
                          cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)


def _episodes(tmp_path: Path, protocol: str) -> pd.DataFrame:
    [run_dir] = [p for p in (tmp_path / "results" / protocol).iterdir() if p.is_dir()]
    return pd.read_csv(run_dir / "episodes.csv")


def test_a_plugin_modulation_trains_steering_and_speed_on_the_car(tmp_path):
    done = _hebbrun(tmp_path, "protocol=laps", "protocol.ticks=300", "agent=global_reward",
                    "env.controls=2", "modulation=speed_change",
                    "env.track=cross")
    assert done.returncode == 0, done.stderr[-3000:]
    episodes = _episodes(tmp_path, "laps")
    assert len(episodes) == 2
    # the car speeds up and slows down (two outputs): a non-zero mean modulation per repeat
    assert (episodes.mean_modulation.abs() > 0).all()


def test_a_plugin_reward_drives_the_global_reward_modulation(tmp_path):
    done = _hebbrun(tmp_path, "protocol=laps", "protocol.ticks=300", "agent=global_reward",
                    "env.controls=2", "modulation=global_reward",
                    "modulation.reward=speed", "env.track=cross")
    assert done.returncode == 0, done.stderr[-3000:]
    episodes = _episodes(tmp_path, "laps")
    assert np.isfinite(episodes.mean_modulation).all() and len(episodes) == 2


@pytest.mark.parametrize("overrides,message", [
    (["env=cartpole", "protocol=cartpole_solve", "agent=hebbian", "modulation=speed_change"],
     "arms.hebbian.modulation.name: 'speed_change' does not work with agent 'hebbian' on env "
     "'cartpole' (use episodic, global_reward, none)"),
    (["experiment=cartpole_solve", "arms.car_structure.modulation.reward=speed"],
     "arms.car_structure.modulation.reward: 'speed' does not apply to env 'cartpole' "
     "(use auto or state_norm)"),
    (["protocol=laps", "agent=global_reward", "env.controls=2", "modulation=global_reward",
      "modulation.reward=sped"],
     "modulation.reward: 'sped' is not one of 'auto', 'distance_speed', 'front_distance', "
     "'state_norm', 'speed' (did you mean 'speed'?)"),
])
def test_a_plugin_that_does_not_fit_is_refused_in_one_line(tmp_path, overrides, message):
    done = _hebbrun(tmp_path, *overrides)
    assert done.returncode == 2, done.stderr[-3000:]
    [line] = done.stderr.strip().splitlines()
    assert message in line
    assert not (tmp_path / "results").exists()
