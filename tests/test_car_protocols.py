"""Car protocols with the real sim and learners: determinism, batch independence, schema."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest
from hydra import compose, initialize_config_dir

from hebbrun.engine.cli import CONFIG_DIR, run_config


def compose_cfg(overrides: list[str]):
    with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
        return compose(config_name="config", overrides=overrides)


def run_bytes(tmp_path: Path, overrides: list[str]) -> dict[str, bytes]:
    cfg = compose_cfg([*overrides, f"runner.results_dir={tmp_path}", "runner.progress=false"])
    run_dir = run_config(cfg)
    return {name: (run_dir / name).read_bytes() for name in ("episodes.csv", "runs.csv")}


TINY_CRASH_COUNT = ["experiment=crash_count", "repeats=3", "protocol.min_ticks=40",
                    "protocol.success_ticks=120", "protocol.max_episodes=3"]


@pytest.mark.parametrize("overrides", [
    ["experiment=laps_original", "repeats=3", "protocol.ticks=300"],
    TINY_CRASH_COUNT,
])
def test_batching_and_workers_leave_every_number_unchanged(tmp_path, overrides):
    together = run_bytes(tmp_path, overrides)
    assert run_bytes(tmp_path, [*overrides, "runner.batch_size=1"]) == together
    assert run_bytes(tmp_path, [*overrides, "runner.workers=2"]) == together


def test_a_different_root_seed_changes_the_numbers(tmp_path):
    overrides = ["experiment=laps_original", "repeats=2", "protocol.ticks=300"]
    assert run_bytes(tmp_path, overrides) != run_bytes(tmp_path, [*overrides, "seed=1"])


def test_crash_count_rows_follow_the_schema(tmp_path):
    cfg = compose_cfg([*TINY_CRASH_COUNT, f"runner.results_dir={tmp_path}",
                       "runner.progress=false"])
    run_dir = run_config(cfg)
    episodes = pd.read_csv(run_dir / "episodes.csv")
    assert list(episodes.columns) == [
        "arm", "repeat", "episode", "ticks", "laps", "crashes", "blocked_ticks", "mean_reward",
        "mean_speed", "success", "mean_modulation", "sd_modulation", "weight_norm_output",
        "weight_norm_encoder", "reconstruction_error", "buffer_fill"]
    runs = pd.read_csv(run_dir / "runs.csv")
    assert list(runs.columns) == ["arm", "repeat", "seed", "status", "episodes_to_success",
                                  "success", "final_laps", "total_crashes"]
    for (arm, repeat), group in episodes.groupby(["arm", "repeat"]):
        run = runs[(runs.arm == arm) & (runs.repeat == repeat)].iloc[0]
        assert len(group) <= 3 and group.success.sum() == run.success
        assert run.total_crashes == group.crashes.sum()
        if run.success:
            assert run.episodes_to_success == len(group)
            assert run.final_laps == group.laps.iloc[-1]
        # only the last episode of a run may be a success, and it has no crash
        assert not group.success.iloc[:-1].any()
    hebbian = episodes[episodes.arm == "hebbian"]
    assert hebbian.weight_norm_encoder.isna().all() and hebbian.buffer_fill.isna().all()
    assert episodes[episodes.arm == "raahn"].buffer_fill.notna().all()


def test_reference_map_runs_through_env_track(tmp_path, reference_map):
    cfg = compose_cfg(["experiment=laps_original", "repeats=1", "protocol.ticks=200",
                       f"env.track={reference_map}", f"runner.results_dir={tmp_path}",
                       "runner.progress=false"])
    run_dir = run_config(cfg)
    assert (pd.read_csv(run_dir / "runs.csv").status == "complete").all()
    assert str(reference_map) in (run_dir / "config.yaml").read_text()


def test_laps_artifacts_hold_the_first_repeats_trajectory(tmp_path):
    import numpy as np

    cfg = compose_cfg(["experiment=laps_original", "repeats=2", "protocol.ticks=150",
                       f"runner.results_dir={tmp_path}", "runner.progress=false"])
    run_dir = run_config(cfg)
    with np.load(run_dir / "artifacts" / "raahn_r0.npz") as data:
        assert data["position"].shape == (150, 2) and data["crashed"].shape == (150,)
    assert not (run_dir / "artifacts" / "raahn_r1.npz").exists()


def test_a_seed_whose_weights_become_non_finite_stops_with_status_diverged(tmp_path,
                                                                            monkeypatch):
    """One seed's weights are poisoned mid-run: it stops, says why, the other seeds go on."""
    import numpy as np

    from hebbrun.agents.car_learner import CarStructureLearner

    original_act = CarStructureLearner.act
    ticks: dict[int, int] = {}

    def poisoned_act(self, observation, learning):
        ticks[id(self)] = ticks.get(id(self), 0) + 1
        if ticks[id(self)] == 101 and self.batch_size == 3:
            self.output[1] = np.nan  # repeat 1's Hebbian layer, at tick 100
        return original_act(self, observation, learning)

    monkeypatch.setattr(CarStructureLearner, "act", poisoned_act)
    cfg = compose_cfg(["agent=hebbian", "protocol=laps", "repeats=3", "protocol.ticks=300",
                       f"runner.results_dir={tmp_path}", "runner.progress=false"])
    run_dir = run_config(cfg)
    runs = pd.read_csv(run_dir / "runs.csv")
    assert runs.status.tolist() == ["complete", "diverged", "complete"]
    assert runs.ticks.tolist()[1] < 300 <= runs.ticks.tolist()[0]
    assert "repeat 1" in (run_dir / "run.log").read_text()
    assert "non-finite" in (run_dir / "run.log").read_text()
