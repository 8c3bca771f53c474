"""Every experiment preset composes, validates and runs at a tiny scale (glob smoke test)."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest
from hydra import compose, initialize_config_dir

from hebbrun.engine.cli import CONFIG_DIR, run_config

PRESETS = sorted(p.stem for p in (Path(CONFIG_DIR) / "experiment").glob("*.yaml"))

# Tiny budgets per protocol: a preset whose protocol is missing here fails loudly.
TINY = {
    "laps": ["protocol.ticks=40"],
    "train_eval": ["protocol.train_ticks=30", "protocol.eval_ticks=20"],
    "convergence": ["protocol.episodes=2", "protocol.ticks_per_episode=25"],
    "crash_count": ["protocol.min_ticks=10", "protocol.success_ticks=30",
                    "protocol.max_episodes=3"],
    "cartpole_solve": ["protocol.max_episodes=4"],
    "angle_sweep": ["protocol.max_steps=600", "protocol.checkpoints=[2,4]",
                    "protocol.max_episodes=4", "protocol.eval_episodes=2",
                    "protocol.accuracy_window=2"],
    "evaluate": ["protocol.ticks=20"],
}
#: evaluate presets drive the saved agents of this preset's newest run (run first, tiny)
TRAINED_BY = {"versus_generalise": "versus_car"}


def compose_preset(name: str, overrides: list[str]):
    with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
        return compose(config_name="config", overrides=[f"experiment={name}", *overrides])


@pytest.mark.parametrize("preset", PRESETS)
def test_preset_runs_at_tiny_scale(preset, tmp_path):
    protocol = compose_preset(preset, []).protocol.name
    assert protocol in TINY, f"add tiny overrides for protocol '{protocol}' to TINY"
    if protocol == "evaluate":
        trained = TRAINED_BY[preset]
        run_config(compose_preset(trained, [
            "repeats=1", f"runner.results_dir={tmp_path}", "runner.progress=false",
            *TINY[compose_preset(trained, []).protocol.name]]))
    cfg = compose_preset(preset, ["repeats=1", f"runner.results_dir={tmp_path}",
                                  "runner.progress=false", *TINY[protocol]])
    run_dir = run_config(cfg)
    runs = pd.read_csv(run_dir / "runs.csv")
    arms = list(cfg.arms) or [cfg.agent.name]
    if protocol == "evaluate":  # one arm per (trained arm, place), one saved agent each
        trained_arms = list(compose_preset(TRAINED_BY[preset], []).arms)
        arms = [f"{t}@{place}" for place in arms for t in trained_arms]
    assert list(runs.arm) == arms
    assert runs.status.isin(["complete", "diverged"]).all()
    episodes = pd.read_csv(run_dir / "episodes.csv")
    assert set(episodes.arm) == set(arms)


def test_presets_exist_for_every_thesis_experiment():
    expected = {"laps_original", "train_eval", "convergence", "crash_count", "cartpole_solve",
                "ppo_angle_sweep"}
    assert expected <= set(PRESETS)
