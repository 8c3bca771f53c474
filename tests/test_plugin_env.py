"""A plugin env is one Python file + one YAML (tests/plugins/acrobot.py,
tests/plugins/conf/env/acrobot.yaml): through the real command line it runs under
cartpole_solve (with the threshold it declares) and evaluate with the agents whose
declarations fit it, and the protocols that need what it does not declare refuse it in one
line, exit 2, before anything is created."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

ROOT = Path(__file__).resolve().parent.parent
PLUGIN_CONF = ROOT / "tests" / "plugins" / "conf"
PLUGIN = ["-cd", str(PLUGIN_CONF), "env=acrobot", "runner.progress=false", "repeats=2"]
TINY_PPO = ["agent=ppo", "modulation=none", "agent.n_envs=1", "agent.n_steps=64",
            "agent.batch_size=64", "agent.n_epochs=1", "agent.net_arch_pi=[8]",
            "agent.net_arch_vf=[8]"]
SOLVE = ["protocol=cartpole_solve", "protocol.max_episodes=3", "protocol.window=2"]


def run_cli(cases: list[dict]) -> list[dict]:
    """Run the ``hebbrun`` entry point for each case (tests/cli_harness.py) with the plugin
    loaded the way users load theirs (HEBBRUN_PLUGINS)."""
    env = {**os.environ,
           "HEBBRUN_PLUGINS": ",".join(filter(None, [os.environ.get("HEBBRUN_PLUGINS"),
                                                     "plugins.acrobot"]))}
    table = Path(cases[0]["cwd"]).parent / "cases.json"
    table.write_text(json.dumps(cases))
    done = subprocess.run([sys.executable, str(ROOT / "tests" / "cli_harness.py"), str(table)],
                          capture_output=True, text=True, timeout=900, env=env)
    assert done.returncode == 0, done.stderr[-3000:]
    return json.loads(done.stdout)


def only_run(results: Path) -> Path:
    [experiment] = [p for p in results.iterdir() if p.is_dir() and not p.name.startswith(".")]
    [run_dir] = [p for p in experiment.iterdir() if p.is_dir() and not p.name.startswith(".")]
    return run_dir


@pytest.fixture(scope="module")
def solved_and_evaluated(tmp_path_factory):
    """cartpole_solve with PPO on the plugin env (its own threshold, and a lower one that
    two episodes reach), then evaluate on the saved agents."""
    root = tmp_path_factory.mktemp("plugin")
    folders = {name: root / name for name in ("solve", "lenient", "evaluate")}
    for folder in folders.values():
        folder.mkdir()
    cases = [{"args": [*PLUGIN, *TINY_PPO, *SOLVE], "cwd": str(folders["solve"])},
             {"args": [*PLUGIN, *TINY_PPO, *SOLVE, "env.solve_threshold=-600"],
              "cwd": str(folders["lenient"])}]
    outcomes = run_cli(cases)
    for outcome in outcomes:
        assert outcome["code"] == 0, outcome["stderr"][-3000:]
    trained = only_run(folders["solve"] / "results")
    [evaluated] = run_cli([{"args": [*PLUGIN, *TINY_PPO, "protocol=evaluate",
                                     f"protocol.agents={trained}", "protocol.episodes=2"],
                            "cwd": str(folders["evaluate"])}])
    assert evaluated["code"] == 0, evaluated["stderr"][-3000:]
    return {name: only_run(folder / "results") for name, folder in folders.items()}


def test_cartpole_solve_runs_the_plugin_env_with_its_threshold(solved_and_evaluated):
    runs = pd.read_csv(solved_and_evaluated["solve"] / "runs.csv")
    episodes = pd.read_csv(solved_and_evaluated["solve"] / "episodes.csv")
    assert (runs.status == "complete").all() and len(runs) == 2
    # an untrained acrobot is far from gymnasium's -100: not solved in 3 episodes
    assert not runs.solved.any() and (runs.episodes == 3).all()
    assert (runs.best_mean_return_100 < -100).all()
    # a return is the sum of the env's rewards: -1 per step, 0 on the terminating step
    assert ((episodes["return"] <= -(episodes.steps - 1))
            & (episodes["return"] >= -episodes.steps)).all()
    assert (episodes.steps <= 500).all()
    lenient = pd.read_csv(solved_and_evaluated["lenient"] / "runs.csv")
    assert lenient.solved.all() and (lenient.episodes_to_solve == 2).all()


def test_evaluate_drives_the_saved_agents_on_the_plugin_env(solved_and_evaluated):
    run_dir = solved_and_evaluated["evaluate"]
    episodes = pd.read_csv(run_dir / "episodes.csv")
    runs = pd.read_csv(run_dir / "runs.csv")
    # one row per saved agent: the trained arm ppo driven where the one arm ppo says
    assert runs.arm.tolist() == ["ppo@ppo"] * 2 and runs.trained_repeat.tolist() == [0, 1]
    assert (runs.trained_env == "acrobot").all() and (runs.env == "acrobot").all()
    assert (runs.episodes == 2).all() and len(episodes) == 2
    assert runs.mean_return.between(-500, 0).all()
    assert "laps" not in runs.columns  # no car column on an episodic env
    contract = json.loads((run_dir / "manifest.json").read_text())["contract"]
    assert contract["headline"] == ["balanced_share", "mean_return"]
    # the plugin env declares no reward range: its returns stay unbounded
    assert contract["ranges"]["mean_return"] == [None, None]
    solve = json.loads((solved_and_evaluated["solve"] / "manifest.json").read_text())
    assert solve["contract"]["ranges"]["return"] == [None, None]


REFUSED = [
    ("angle_sweep", [*TINY_PPO, "protocol=angle_sweep"],
     "arms.ppo.env.name: protocol 'angle_sweep' needs an env with a start state that can be "
     "set (settable_start); env 'acrobot' declares episodic, step_reward"),
    ("laps", ["agent=ppo_car", "modulation=none", "protocol=laps"],
     "arms.ppo.env.name: protocol 'laps' needs an env with a batched tick simulation the "
     "protocol drives (tick_sim); the signal speed; the signal heading; the signal "
     "feeler_wall; the static walls; env 'acrobot' declares episodic, step_reward"),
    ("sign-net", ["agent=sign_net", "modulation=episodic", *SOLVE],
     "arms.sign_net.agent.name: agent 'sign_net' rounds one logistic output to an action "
     "among 2 actions; env 'acrobot' has 3"),
]


@pytest.mark.parametrize("case_id, args, expected", REFUSED, ids=[c[0] for c in REFUSED])
def test_protocols_that_need_more_refuse_the_plugin_in_one_line(tmp_path, case_id, args,
                                                                   expected):
    [outcome] = run_cli([{"args": [*PLUGIN, *args], "cwd": str(tmp_path)}])
    assert outcome["code"] == 2, outcome
    lines = outcome["stderr"].strip().splitlines()
    assert len(lines) == 1, outcome["stderr"]
    assert lines[0] == "hebbrun: error: " + expected
    assert not any(tmp_path.iterdir())  # no run folder, no results folder
