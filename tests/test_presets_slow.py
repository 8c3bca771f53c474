"""Reduced-scale thesis experiments with outcome assertions (``pytest -m slow``).

Each runs a preset at a fraction of its published scale on the built-in track and checks
the qualitative outcome the thesis reports; full-scale figures are in the issue notes and
the README.
"""

from __future__ import annotations

import pandas as pd
import pytest
from hydra import compose, initialize_config_dir

from hebbrun.engine.cli import CONFIG_DIR, run_config

pytestmark = pytest.mark.slow


def run_preset(tmp_path, overrides):
    with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
        cfg = compose(config_name="config", overrides=[
            *overrides, f"runner.results_dir={tmp_path}", "runner.progress=false"])
    run_dir = run_config(cfg)
    return pd.read_csv(run_dir / "episodes.csv"), pd.read_csv(run_dir / "runs.csv")


def test_laps_original_both_agents_learn_to_drive_laps(tmp_path):
    _, runs = run_preset(tmp_path, ["experiment=laps_original", "repeats=20"])
    laps = runs.groupby("arm").laps.median()
    assert laps["hebbian"] > 8.0 and laps["raahn"] > 8.0  # thesis means: 9.2 / 8.8


def test_train_eval_drives_laps_with_learning_off(tmp_path):
    episodes, runs = run_preset(tmp_path, ["experiment=train_eval", "repeats=5"])
    assert set(episodes.phase) == {"train", "eval"}
    assert runs.groupby("arm").eval_laps.median().min() > 9.0  # thesis: 9.86 / 9.91


def test_convergence_global_reward_learns_steering_and_acceleration(tmp_path):
    """The preset at its own scale (30 runs, seconds). One run's outcome is bimodal (a
    third of the runs spend part of the last episode pinned against a wall), so the test
    reads medians and shares over the 30 runs. Measured (root seed 0, original map): the
    median reward rises from 4.8 in episode 0 to 6.97 in episode 14 and the median speed
    from 14.7 to 19.1 (top speed 19.21: it learned to accelerate); 10 of 30 final episodes
    are >= 10 % blocked; the steering-only arm ends at 7.00 with 3 of 30."""
    episodes, runs = run_preset(tmp_path, ["experiment=convergence"])
    assert (runs.optimum_reward.round(4) == 7.0628).all()
    both = episodes[episodes.arm == "global_reward"]
    first, last = both[both.episode == 0], both[both.episode == 14]
    assert len(last) == 30
    assert first.mean_reward.median() < 5.5 and last.mean_reward.median() > 6.8
    assert last.mean_speed.median() > 18.5
    assert (last.blocked_ticks / last.ticks >= 0.1).mean() < 0.5
    steering = episodes[(episodes.arm == "steering_only") & (episodes.episode == 14)]
    assert steering.mean_reward.median() > 6.8


def test_crash_count_every_algorithm_learns_crash_free_episodes(tmp_path):
    _, runs = run_preset(tmp_path, ["experiment=crash_count", "repeats=3"])
    # measured at full scale: 14 of 15 runs succeed within 50 episodes (docs/results.md)
    assert (runs.groupby("arm").success.sum() >= 2).all()
    successful = runs[runs.success == 1]
    assert (successful.final_laps > 9.0).all()  # thesis: >= 9.64 (the rule forces top speed)


def test_cartpole_sign_net_variant_solves_and_the_car_structure_does_not(tmp_path):
    _, runs = run_preset(tmp_path, ["experiment=cartpole_solve", "repeats=3"])
    # the baseline-relative variant (m = R - 1, eta 0.1; docs/cartpole.md) solves every seed
    assert runs[runs.arm == "sign_net_optimum"].solved.all()
    # the car structure fails, as the thesis reports
    assert not runs[runs.arm == "car_structure"].solved.any()
