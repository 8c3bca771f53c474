"""The learner and modulation interfaces: declarations, pairing checks before any run folder,
no component-name comparisons, a plugin agent under the car protocols, saved agents."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from hebbrun.agents import AGENTS
from hebbrun.core.config import ConfigError, validate_node
from hebbrun.core.declarations import env_declaration
from hebbrun.core.rng import BatchRNG
from hebbrun.engine.assembly import build_learner
from hebbrun.engine.cli import CONFIG_DIR, run_config
from hebbrun.modulation import MODULATIONS

ROOT = Path(__file__).resolve().parent.parent
PLUGIN_CONF = ROOT / "tests" / "plugins" / "conf"
NAMES = ("hebbian", "raahn", "global_reward", "sign_net", "ppo", "lqr", "wall_avoidance",
         "episodic", "none")


def test_no_module_compares_component_names():
    """The pre-stop hook's grep, plus membership tests in literal tuples/lists/sets."""
    names = "|".join(NAMES)
    equal = re.compile(rf'[!=]= *"({names})"')
    member = re.compile(rf'\bin *[(\[{{][^)\]}}]*"({names})"')
    found = []
    for package in ("agents", "protocols", "modulation"):
        for path in sorted((ROOT / "hebbrun" / package).rglob("*.py")):
            for number, line in enumerate(path.read_text().splitlines(), 1):
                if equal.search(line) or member.search(line):
                    found.append(f"{path.relative_to(ROOT)}:{number}: {line.strip()}")
    assert found == []


def test_every_agent_and_modulation_is_registered_with_its_schema():
    assert set(NAMES[:6]) <= set(AGENTS)
    assert {"wall_avoidance", "global_reward", "episodic", "none"} <= set(MODULATIONS)
    for name in NAMES[:6]:
        assert validate_node("agent", OmegaConf.create({"name": name})).name == name


def compose_cfg(overrides: list[str]):
    with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
        return compose(config_name="config", overrides=overrides)


@pytest.mark.parametrize("overrides,message", [
    (["agent=ppo_sb3", "protocol=laps"],
     r"^arms\.ppo_sb3\.agent\.n_envs: ppo_sb3 learns online on env 'car_track', from the "
     r"protocol's one env per seed, so n_envs must be 1, got 8 \(agent=ppo_car_sb3 is set up for "
     r"the car\)$"),
    (["agent=ppo_car", "agent.lr_schedule=linear", "modulation=none", "protocol=crash_count"],
     r"^arms\.ppo\.agent\.lr_schedule: 'linear' needs a step budget known in advance; learning "
     r"online on env 'car_track' there is none \(use constant\)$"),
    (["agent=ppo_car_sb3", "protocol=train_eval", "+agent.sb3_kwargs.n_step=8"],
     r"^arms\.ppo_sb3\.agent\.sb3_kwargs\.n_step: not an argument of stable_baselines3\.PPO "
     r"\(did you mean 'n_steps'\?\)$"),
    (["agent=sign_net", "modulation=episodic", "protocol=laps"],
     r"^arms\.sign_net\.agent\.name: agent 'sign_net' produces discrete actions; env "
     r"'car_track' takes 1 continuous control\(s\) \(env\.controls=1\)$"),
    (["agent=lqr", "modulation=none", "protocol=laps"], r"agent 'lqr' produces discrete actions"),
    (["agent=lqr", "modulation=none", "env=cartpole", "protocol=cartpole_solve"],
     r"^arms\.lqr\.agent\.q: needs 4 entries, one per state variable of env 'cartpole', "
     r"got 6$"),
    (["agent=raahn", "modulation=wall_avoidance", "env=cartpole", "protocol=cartpole_solve"],
     r"^arms\.raahn\.modulation\.name: 'wall_avoidance' does not work with agent 'raahn' on env "
     r"'cartpole' \(use episodic, global_reward, none\)$"),
    (["agent=global_reward", "modulation=global_reward", "env=double_pendulum",
      "protocol=angle_sweep"],
     r"^arms\.global_reward\.agent\.name: agent 'global_reward' produces continuous controls; "
     r"env 'double_pendulum' takes one discrete action of 2$"),
    (["agent=raahn", "modulation=global_reward", "env=double_pendulum", "protocol=angle_sweep"],
     r"^arms\.raahn\.modulation\.state_weights: needs 6 values \(one per state variable of env "
     r"'double_pendulum'\), got 4$"),
    (["agent=hebbian", "modulation=wall_avoidance", "env=double_pendulum",
      "protocol=angle_sweep"],
     r"'wall_avoidance' does not work with agent 'hebbian' on env 'double_pendulum' "
     r"\(use episodic, global_reward, none\)"),
    (["agent=sign_net", "modulation=episodic", "env=cartpole", "protocol=angle_sweep"],
     r"^arms\.sign_net\.env\.name: protocol 'angle_sweep' needs an env with a start state "
     r"that can be set \(settable_start\); env 'cartpole' declares episodic, step_reward$"),
])
def test_impossible_pairings_are_refused_before_a_run_folder(tmp_path, overrides, message):
    cfg = compose_cfg([*overrides, f"runner.results_dir={tmp_path / 'results'}",
                       "runner.progress=false"])
    with pytest.raises(ConfigError, match=message) as caught:
        run_config(cfg)
    assert "\n" not in str(caught.value)
    assert not (tmp_path / "results").exists()


def test_immediate_credit_is_accepted_on_cartpole():
    cfg = compose_cfg(["experiment=cartpole_solve",
                       "arms.car_structure.modulation.credit=immediate", "runner.dry_run=true"])
    from hebbrun.engine.experiment import build_experiment

    experiment = build_experiment(cfg)
    arm = next(a for a in experiment.arms if a.name == "car_structure")
    assert arm.modulation.credit == "immediate"


def _plugin_run(tmp_path: Path, protocol: str, *overrides: str) -> Path:
    env = {**os.environ, "HEBBRUN_PLUGINS": "plugins.wall_follower"}
    done = subprocess.run(
        [sys.executable, "-m", "hebbrun.engine.cli", "-cd", str(PLUGIN_CONF), "agent=wall_follower",
         "env.track=cross", "repeats=2", "runner.progress=false", f"protocol={protocol}",
         *overrides],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    [run_dir] = [p for p in (tmp_path / "results" / protocol).iterdir() if p.is_dir()]
    return run_dir


@pytest.mark.parametrize("protocol,overrides", [
    ("laps", ["protocol.ticks=300"]),
    ("crash_count", ["protocol.min_ticks=60", "protocol.success_ticks=150",
                     "protocol.max_episodes=3"]),
])
def test_a_plugin_agent_runs_under_the_car_protocols(tmp_path, protocol, overrides):
    """One file + one YAML (tests/plugins/wall_follower.py, conf/agent/wall_follower.yaml):
    no edit elsewhere, and it learns with the arm's modulation through the interface."""
    run_dir = _plugin_run(tmp_path, protocol, "modulation=wall_avoidance", *overrides)
    runs = pd.read_csv(run_dir / "runs.csv")
    episodes = pd.read_csv(run_dir / "episodes.csv")
    assert runs.arm.unique().tolist() == ["wall_follower"] and len(runs) == 2
    assert (runs.status == "complete").all()
    assert episodes.mean_modulation.notna().all()
    assert (episodes.weight_norm_output != 2.0).all()  # the gain learned
    assert episodes.weight_norm_encoder.isna().all()   # a diagnostic it does not have


def _hebbian(name: str, modulation: str, env, batch: int = 2, **agent):
    agent_cfg = validate_node("agent", OmegaConf.create({"name": name, **agent}))
    mod_cfg = validate_node("modulation", OmegaConf.create({"name": modulation}))
    return build_learner(agent_cfg, mod_cfg, env, batch,
                         BatchRNG(np.arange(1, batch + 1, dtype=np.uint64)))


@pytest.mark.parametrize("name", ["hebbian", "raahn", "sign_net"])
def test_a_saved_seed_loads_into_another_learner(tmp_path, name):
    """save(index) writes one seed's state (npz); load(index) restores it elsewhere."""
    cartpole = env_declaration(OmegaConf.create({"name": "cartpole"}))
    modulation = "episodic"
    extra = {"buffer_capacity": 20} if name == "raahn" else {}
    source = _hebbian(name, modulation, cartpole, output_noise=0.0, **extra)
    obs = np.random.default_rng(0).normal(size=(2, 4)) * 0.05
    for _ in range(30):
        source.act(obs, np.ones(2, dtype=bool))
    source.end_episode()
    path = source.save(1, tmp_path / "seed1")
    assert path.suffix == ".npz" and path.is_file()
    target = _hebbian(name, modulation, cartpole, batch=3, output_noise=0.0, **extra)
    target.load(2, path)
    state, loaded = source.state_dict(), target.state_dict()
    for key in state:
        np.testing.assert_array_equal(loaded[key][2], state[key][1])
    assert not np.array_equal(loaded[next(iter(state))][0], state[next(iter(state))][1])
    np.testing.assert_array_equal(target.act(obs[[1, 1, 1]], np.zeros(3, bool))[2],
                                  source.act(obs, np.zeros(2, bool))[1])
