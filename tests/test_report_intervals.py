"""Intervals never leave the range of their quantity: a count's t interval is cut at 0, a
fraction's at 0 and 1, a share's Clopper-Pearson interval lies in [0, 1]; the contract
declares the ranges (int columns are counts) and the report and Fig. 5-2 use them.

Hand-computed example (crashes of 5 runs: 0, 0, 0, 12, 30): mean 8.4, SD = sqrt(691.2 / 4)
= sqrt(172.8) = 13.14534138, t(0.975, 4) = 2.776445105, half width = 2.776445105 *
13.14534138 / sqrt(5) = 16.32209714: the t interval is (-7.92209714, 24.72209714), of
which (0, 24.72209714) is where a mean count can lie.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from hebbrun.core.stats import clip_interval, clopper_pearson, per_group, summarize, t_interval
from hebbrun.protocols.base import NONNEGATIVE, ReportContract
from hebbrun.protocols.crash_count import CrashCountProtocol
from hebbrun.protocols.reports.car import crashes_per_episode

CRASHES = [0, 0, 0, 12, 30]
HALF = 2.7764451051977934 * math.sqrt(172.8) / math.sqrt(5)


def test_count_interval_is_cut_at_zero_by_hand():
    assert HALF == pytest.approx(16.32209714, abs=1e-8)
    assert t_interval(CRASHES) == pytest.approx((8.4 - HALF, 8.4 + HALF), abs=1e-12)
    assert t_interval(CRASHES)[0] == pytest.approx(-7.92209714, abs=1e-8)
    assert t_interval(CRASHES, bounds=NONNEGATIVE) == pytest.approx((0.0, 8.4 + HALF), abs=1e-12)
    summary = summarize(CRASHES, bounds=NONNEGATIVE)
    assert (summary.mean, summary.ci_low, summary.ci_high) == pytest.approx(
        (8.4, 0.0, 24.72209714), abs=1e-8)


def test_fraction_interval_is_cut_at_one():
    # 0.9, 1, 1, 0.95: mean 0.9625, SD 0.04787136, t(0.975, 3) 3.182446305: (0.88633, 1.03867)
    values = [0.9, 1.0, 1.0, 0.95]
    low, high = t_interval(values)
    assert (low, high) == pytest.approx((0.8863259909585594, 1.0386740090414406), abs=1e-12)
    assert t_interval(values, bounds=(0.0, 1.0)) == pytest.approx((low, 1.0), abs=1e-12)


def test_clip_interval_edges():
    assert clip_interval(-3.0, -1.0, (0.0, None)) == (0.0, 0.0)  # all of it below: at 0
    assert clip_interval(2.0, 5.0, (0.0, 1.0)) == (1.0, 1.0)
    assert clip_interval(0.2, 0.4, (0.0, 1.0)) == (0.2, 0.4)
    low, high = clip_interval(math.nan, math.nan, (0.0, None))
    assert math.isnan(low) and math.isnan(high)
    # n = 1: no interval, whatever the bounds
    assert all(math.isnan(x) for x in t_interval([3.0], bounds=(0.0, None)))


@pytest.mark.parametrize(("k", "n"), [(0, 5), (1, 5), (5, 5), (0, 1), (3, 200)])
def test_share_interval_is_inside_zero_and_one(k, n):
    share = clopper_pearson(k, n)
    assert 0.0 <= share.low <= share.value <= share.high <= 1.0


def test_per_group_cuts_every_group():
    curve = per_group({0: np.array(CRASHES, float), 1: np.array([1.0, 2.0, 3.0])}, NONNEGATIVE)
    assert curve["ci_low"][0] == 0.0
    # 1, 2, 3: mean 2, SD 1, t(0.975, 2) = 4.302652730: (-2.30265, 6.30265) cut at 0
    assert curve["ci_low"][1] == 0.0
    assert curve["ci_high"][1] == pytest.approx(2 + 4.302652729749464 / math.sqrt(3), abs=1e-9)


def test_contract_declares_ranges_and_ints_are_counts():
    contract = CrashCountProtocol.contract
    assert contract.range_of("crashes") == (0.0, None)  # int: a count
    assert contract.range_of("laps") == (0.0, None)  # float, declared
    assert contract.range_of("final_laps") == (0.0, None)
    assert contract.range_of("mean_reward") == (None, None)
    again = ReportContract.from_manifest(contract.to_manifest())
    assert again.ranges == contract.ranges and again.range_of("final_laps") == (0.0, None)


def test_contract_refuses_bad_ranges():
    with pytest.raises(TypeError, match="contract ranges: nope not metric columns"):
        ReportContract(runs={"x": float}, ranges={"nope": (0.0, None)})
    with pytest.raises(TypeError, match=r"contract ranges.x: lowest 2.0 above highest 1.0"):
        ReportContract(runs={"x": float}, ranges={"x": (2.0, 1.0)})
    with pytest.raises(ValueError, match=r"contract.ranges.x: not \[lowest, highest\]"):
        ReportContract.from_manifest({"runs": {"x": "float"}, "ranges": {"x": [0]}})


def test_fig_5_2_band_never_below_zero_crashes():
    rows = [{"arm": "raahn", "repeat": r, "episode": 0, "crashes": c}
            for r, c in enumerate(CRASHES)]
    figure = crashes_per_episode(pd.DataFrame(rows))
    top = figure.axes[0]
    bands = [c for c in top.collections if len(c.get_paths()) and
             c.get_paths()[0].vertices.size]
    lows = [p.vertices[:, 1].min() for c in bands for p in c.get_paths()]
    highs = [p.vertices[:, 1].max() for c in bands for p in c.get_paths()]
    assert min(lows) == pytest.approx(0.0, abs=1e-12)  # uncut: -7.92
    assert max(highs) == pytest.approx(8.4 + HALF, abs=1e-9)


def test_accuracies_and_shares_of_the_other_protocols_are_declared_in_their_range():
    """The BSc accuracies are percentages, evaluate's balanced share a fraction; returns are
    unbounded in the registered contracts (a plugin env such as Acrobot has negative rewards):
    a run records the range its envs declare (test_cartpole_returns_are_cut_at_the_horizon)."""
    from hebbrun.protocols.angle_sweep import AngleSweepProtocol
    from hebbrun.protocols.evaluate import EvaluateProtocol

    assert AngleSweepProtocol.contract.range_of("final_eval_accuracy") == (0.0, 100.0)
    assert AngleSweepProtocol.contract.range_of("eval_accuracy") == (0.0, 100.0)
    assert AngleSweepProtocol.contract.range_of("return") == (None, None)  # set per run
    assert EvaluateProtocol.contract.range_of("balanced_share") == (0.0, 1.0)
    assert EvaluateProtocol.contract.range_of("laps") == (0.0, None)
    assert EvaluateProtocol.contract.range_of("mean_return") == (None, None)


def test_cartpole_returns_are_cut_at_the_horizon(tmp_path):
    """A run records the range of its returns from what its env declares: at most horizon x
    the highest step reward (CartPole-v0: 200 steps of reward 1), so the report cuts the t
    interval of returns 195 and 200 at 200 instead of 200 + 31.8."""
    import json

    from hydra import compose, initialize_config_dir

    from hebbrun.engine.cli import CONFIG_DIR, run_config

    with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
        cfg = compose(config_name="config", overrides=[
            "protocol=cartpole_solve", "env=cartpole", "agent=hebbian",
            "modulation=global_reward", "protocol.max_episodes=2", "protocol.window=1",
            "repeats=1", f"runner.results_dir={tmp_path}", "runner.progress=false"])
    run_dir = run_config(cfg)
    recorded = json.loads((run_dir / "manifest.json").read_text())["contract"]
    assert recorded["ranges"]["return"] == [0.0, 200.0]
    assert recorded["ranges"]["best_mean_return_100"] == [0.0, 200.0]
    contract = ReportContract.from_manifest(recorded)
    uncut = summarize([195.0, 200.0])
    assert uncut.ci_high == pytest.approx(197.5 + 12.706204736174707 * 2.5)
    cut = summarize([195.0, 200.0], contract.range_of("return"))
    assert (cut.ci_low, cut.ci_high) == (uncut.ci_low, 200.0)
    episodes = pd.read_csv(run_dir / "episodes.csv")
    assert episodes["return"].between(0, 200).all()


def test_pendulum_returns_are_cut_at_the_horizon(tmp_path):
    """angle_sweep records the range of an episode's return from its env: the double
    pendulum's horizon (500 steps) x its step reward range (0, 1)."""
    import json

    from hydra import compose, initialize_config_dir

    from hebbrun.engine.cli import CONFIG_DIR, run_config

    with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
        cfg = compose(config_name="config", overrides=[
            "experiment=lqr_angle_sweep", "repeats=1", "protocol.eval_episodes=1",
            f"runner.results_dir={tmp_path}", "runner.progress=false"])
    run_dir = run_config(cfg)
    recorded = json.loads((run_dir / "manifest.json").read_text())["contract"]
    assert recorded["ranges"]["return"] == [0.0, 500.0]
    assert recorded["ranges"]["eval_accuracy"] == [0.0, 100.0]
