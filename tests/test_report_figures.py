"""The report figures have the expected axes, series and reference lines (fixture CSVs)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hebbrun.core.published import DEFAULT_SUITES_DIR, References, load_suites
from hebbrun.report.build import degradation_section, protocol_report
from hebbrun.report.context import context_for
from hebbrun.report.load import collect
from hebbrun.report.pool import group_runs
from hebbrun.report.tuning import tuning_section

FIXTURES = Path(__file__).parent / "fixtures" / "report"
RESULTS = FIXTURES / "results"


@pytest.fixture(scope="module")
def references() -> References:
    return References(load_suites(DEFAULT_SUITES_DIR))


@pytest.fixture(scope="module")
def figures_by_experiment(references) -> dict[str, dict]:
    out = {}
    for experiment in ("laps_original", "convergence", "crash_count", "cartpole_solve",
                       "ppo_angle_sweep"):
        (sample,) = group_runs(collect([RESULTS / experiment]).runs)
        ctx = context_for(sample, references)
        out[experiment] = {e.name: e.figure
                           for e in protocol_report(sample.protocol).figures(sample, ctx)}
    return out


@pytest.fixture(scope="module")
def sweep_sections(references) -> dict[str, object]:
    degradation = degradation_section(
        group_runs(collect([FIXTURES / "sweeps" / "sensor_degradation"]).runs), references)
    tune = tuning_section(
        group_runs(collect([FIXTURES / "sweeps" / "tune_global_reward"]).runs), references)
    return {"degradation": degradation, "tune": tune}


def offsets(collection) -> np.ndarray:
    return np.asarray(collection.get_offsets(), dtype=float)


def errorbar_lines(ax) -> dict:
    """label -> the data line of each errorbar series"""
    return {c.get_label(): c.lines[0] for c in ax.containers if hasattr(c, "has_yerr")}


def line_labels(ax) -> list[str]:
    return [line.get_label() for line in ax.get_lines() if not line.get_label().startswith("_")]


def assert_readable(figure) -> None:
    """Every axes with data has both axis labels, and the figure has a title and a legend."""
    titles = [ax.get_title() for ax in figure.axes] + [figure.get_suptitle()]
    assert any(titles)
    for ax in figure.axes:
        if ax.get_lines() or ax.patches or ax.collections:
            assert ax.get_ylabel()
    assert any(ax.get_xlabel() for ax in figure.axes)
    assert any(ax.get_legend() is not None for ax in figure.axes)


def test_every_figure_is_labelled(figures_by_experiment):
    for figures in figures_by_experiment.values():
        for figure in figures.values():
            assert_readable(figure)


def test_fig_5_1_convergence(figures_by_experiment):
    figure = figures_by_experiment["convergence"]["fig5-1_convergence"]
    ax, strip = figure.axes
    assert "Fig. 5-1" in ax.get_title() and "4 episodes x 1,200 ticks" in ax.get_title()
    assert "episode" in ax.get_xlabel() and "eq. 5-1" in ax.get_ylabel()
    labels = line_labels(ax)
    assert labels[:2] == ["global_reward: median of 5 runs", "global_reward: mean"]
    optimum = next(line for line in ax.get_lines() if line.get_label().startswith("optimum"))
    assert optimum.get_ydata()[0] == pytest.approx(7.062)
    # reduced scale (4 episodes, not 15): no published 6.9 line
    assert not any("MSc Fig. 5-1: converges" in label for label in labels)
    median, mean = ax.get_lines()[0], ax.get_lines()[1]
    assert list(median.get_xdata()) == [1, 2, 3, 4]
    assert median.get_ydata() == pytest.approx([5.0, 6.0, 6.7, 6.9])
    assert mean.get_ydata()[-1] == pytest.approx(6.58)
    band = ax.collections[0]  # interquartile band
    assert band.get_label() == "interquartile range"
    # strip plot: one dot per run's last episode, the stuck run (25 % blocked) as a cross
    stuck = next(c for c in strip.collections if c.get_label() == "stuck run")
    assert offsets(stuck)[:, 1].tolist() == pytest.approx([5.2])
    runs = next(c for c in strip.collections if c.get_label() == "run")
    assert sorted(offsets(runs)[:, 1]) == pytest.approx([6.8, 6.9, 7.0, 7.0])


def test_fig_5_2_crashes(figures_by_experiment):
    figure = figures_by_experiment["crash_count"]["fig5-2_crashes"]
    top, bottom = figure.axes
    assert "Fig. 5-2" in top.get_title() and "crashes" in top.get_ylabel()
    # two root seeds pooled; the diverged raahn run left out
    # arm labels from the arms' configs (agent + modulation), colours by arm order
    assert line_labels(top) == ["hebbian + wall_avoidance (mean of 5 runs)",
                                "raahn + wall_avoidance (mean of 5 runs)",
                                "global_reward (mean of 5 runs)"]
    assert [line.get_color() for line in top.get_lines()[:3]] == ["tab:blue", "tab:orange",
                                                                  "tab:green"]
    hebbian = top.get_lines()[0]
    # crashes [4,1,0], [3,0], [5,2,1,0] (seed 0) and [2,0], [3,1,0] (seed 1); finished
    # runs count 0: 17/5, 4/5, 1/5, 0, 0
    assert hebbian.get_ydata() == pytest.approx([3.4, 0.8, 0.2, 0, 0])
    still = bottom.get_lines()[0]
    assert still.get_ydata() == pytest.approx([100, 100, 60, 20, 0])
    assert "%" in bottom.get_ylabel() and ">= 2,500 ticks" in bottom.get_xlabel()


def test_fig_5_3_final_laps(figures_by_experiment):
    figure = figures_by_experiment["crash_count"]["fig5-3_final_laps"]
    (ax,) = figure.axes
    assert "Fig. 5-3" in ax.get_title() and "laps" in ax.get_ylabel()
    threshold = next(line for line in ax.get_lines() if "threshold" in line.get_label())
    assert threshold.get_ydata()[0] == pytest.approx(9.64)
    assert [t.get_text().split("\n")[0] for t in ax.get_xticklabels()] == [
        "hebbian + wall_avoidance", "raahn + wall_avoidance", "global_reward"]
    assert len(ax.patches) == 3  # one box per arm
    # at the published scale the published mean is marked
    marker = next(c for c in ax.collections if c.get_label() == "published mean")
    assert marker.get_offsets()[0][1] == pytest.approx(9.73)


def test_no_published_markers_at_reduced_scale(figures_by_experiment):
    (ax,) = figures_by_experiment["laps_original"]["laps_box"].axes
    assert not any(c.get_label() == "published mean" for c in ax.collections)
    assert "10,000 ticks" in ax.get_title()


def test_cartpole_and_diagnostics(figures_by_experiment):
    ax, share_ax = figures_by_experiment["cartpole_solve"]["cartpole_learning"].axes
    labels = line_labels(ax)
    assert len(labels) == 2 and "median over runs still training" in labels[0]
    assert not any("MSc sec. 5-2" in label for label in labels)  # 3 runs: reduced scale
    assert "return" in ax.get_ylabel() and "solved" in share_ax.get_ylabel()
    # the share of runs solved never decreases and ends in [0, 100]
    for line in share_ax.get_lines():
        y = line.get_ydata()
        if len(y) > 1:
            assert (np.diff(y) >= 0).all() and 0 <= y[-1] <= 100
    diagnostics = figures_by_experiment["crash_count"]["diagnostics"]
    ylabels = [ax.get_ylabel() for ax in diagnostics.axes]
    assert len(ylabels) == 4 and "Hebbian layer" in ylabels[0] and "modulation" in ylabels[2]
    # the encoder panel has no Hebbian line: its column is empty for pure Hebbian
    assert line_labels(diagnostics.axes[1]) == ["raahn + wall_avoidance", "global_reward"]


def test_single_episode_diagnostics_are_distributions_over_runs(figures_by_experiment):
    figure = figures_by_experiment["laps_original"]["diagnostics"]
    assert "end of each run" in figure.get_suptitle()
    first = figure.axes[0]
    assert "Hebbian layer" in first.get_ylabel()
    assert [t.get_text() for t in first.get_xticklabels()][:2] == [
        "hebbian + wall_avoidance", "raahn + wall_avoidance"]


def test_bsc_figures(figures_by_experiment):
    figures = figures_by_experiment["ppo_angle_sweep"]
    ours, thesis = figures["fig10_reward"].axes
    assert "Fig. 10" in figures["fig10_reward"].get_suptitle()
    assert len(ours.get_lines()) == 2 and len(thesis.get_lines()) == 7
    time_ax = figures["fig11_time"].axes[0]
    assert "Fig. 11" in time_ax.get_title() and "min" in time_ax.get_ylabel()
    assert len(time_ax.get_lines()) == 2 + 7
    accuracy = figures["accuracy"].axes[0]
    assert "%" in accuracy.get_ylabel()
    bars = figures["fig12_cumulative"].axes
    assert "Fig. 12" in bars[0].get_title() and len(bars) == 2  # ours and BSc units differ
    total = figures["fig13_total_time"].axes
    assert "Fig. 13" in total[0].get_title() and len(total) == 1
    assert len(total[0].patches) == 14  # 7 pairs x (ours, thesis)


def test_degradation_figures(sweep_sections):
    section = sweep_sections["degradation"]
    names = [entry.name for entry in section.figures]
    assert names == ["sensor_degradation_degradation_sensor_length",
                     "sensor_degradation_laps_distribution_sensor_length",
                     "sensor_degradation_degradation_sensor_noise",
                     "sensor_degradation_laps_distribution_sensor_noise",
                     "sensor_degradation_degradation_dead_sensors",
                     "sensor_degradation_laps_distribution_dead_sensors"]
    length = section.figures[0].figure
    top, bottom = length.axes
    assert_readable(length)
    assert bottom.get_xlabel() == "rangefinder length (units)"
    assert "Clopper-Pearson" in top.get_ylabel() and "t CI" in bottom.get_ylabel()
    lines = {**errorbar_lines(top), **{line.get_label(): line for line in top.get_lines()}}
    # Hebbian at 350: 8.8 < 9 (1 of 5 failed); at 450: 7.5, 8.1, 0.5, 6.0 (4 of 5)
    assert lines["hebbian: failed (< 9 laps)"].get_ydata() == pytest.approx([20, 80])
    assert lines["raahn: failed (< 9 laps)"].get_ydata() == pytest.approx([20, 20])
    assert lines["hebbian: stuck (< 1 lap)"].get_ydata() == pytest.approx([0, 20])
    thesis = lines["thesis protocol: 350"]
    assert thesis.get_xdata()[0] == pytest.approx(350)
    means = errorbar_lines(bottom)
    assert means["hebbian: mean laps"].get_ydata() == pytest.approx([9.32, 6.24])
    dead = section.figures[4].figure.axes[1]
    assert [t.get_text() for t in dead.get_xticklabels()] == ["none", "5"]
    assert not any(line.get_label().startswith("thesis") for line in dead.get_lines())
    claim, source = section.claims[0]
    assert claim.startswith("novelty-Raahn performs better when degrading the quality")
    assert "sec. 2-2-4" in source


def test_laps_distribution_figures(sweep_sections):
    figure = sweep_sections["degradation"].figures[1].figure
    assert_readable(figure)
    (ax,) = figure.axes
    assert ax.get_xlabel() == "rangefinder length (units)"
    assert [t.get_text() for t in ax.get_xticklabels()] == ["350", "450"]
    medians = {c.get_label(): offsets(c)[:, 1] for c in ax.collections
               if c.get_label().endswith(": median")}
    assert medians["hebbian: median"] == pytest.approx([9.4, 7.5])
    assert medians["raahn: median"] == pytest.approx([9.5, 9.2])
    thresholds = {line.get_label(): line.get_ydata()[0] for line in ax.get_lines()}
    assert thresholds["failure threshold (9 laps)"] == 9
    assert thresholds["stuck threshold (1 lap)"] == 1
    # every run's laps as a point: 5 per cell
    points = [c for c in ax.collections if not c.get_label().endswith(": median")
              and len(offsets(c)) == 5]
    assert len(points) >= 4


def test_degradation_tests_per_cell(sweep_sections):
    tests = sweep_sections["degradation"].tables[1]
    assert tests.name == "sensor_degradation_degradation_sensor_length_tests"
    assert [(r["value"], r["a"], r["b"]) for r in tests.rows] == [
        ("350", "raahn", "hebbian"), ("450", "raahn", "hebbian")]
    cell = tests.rows[1]
    # raahn 9.0, 9.2, 8.6, 9.3, 9.4 against hebbian 7.5, 8.1, 0.5, 9.1, 6.0: raahn ahead in
    # 23 of 25 pairs; exact two-sided p = 2 * (1 + 1 + 2) / C(10, 5)
    assert cell["better"] == pytest.approx(23 / 25)
    assert cell["p_laps"] == pytest.approx(8 / 252)
    # failed 1 of 5 against 4 of 5: Fisher p = (1 + 25 + 25 + 1) / 252
    assert cell["p_failed"] == pytest.approx(52 / 252)
    assert cell["stuck_b"].startswith("1 of 5") and cell["p_stuck"] == pytest.approx(1.0)
    # Holm over the 6 p-values of the table: the smallest times 6, the next times 5 (cut at 1)
    assert cell["p_laps_holm"] == pytest.approx(6 * 8 / 252)
    assert cell["p_failed_holm"] == 1.0
    assert any("the 6 p-values of this table adjusted together" in n for n in tests.notes)
    headers = [c.header for c in tests.columns]
    assert "failed A (< 9 laps)" in headers and "stuck A (< 1 lap)" in headers


def test_degradation_tables(sweep_sections):
    length, _, noise, _, dead, _ = sweep_sections["degradation"].tables
    assert [(r["series"], r["value"]) for r in length.rows] == [
        ("hebbian", "350"), ("hebbian", "450"), ("raahn", "350"),
        ("raahn", "450")]
    hebbian = length.rows[1]
    assert hebbian["n"] == 5 and hebbian["mean"] == pytest.approx(6.24)
    assert hebbian["median"] == pytest.approx(7.5)
    # n = 5: the order-statistic interval is the range (coverage 1 - 2^-4)
    assert (hebbian["median_low"], hebbian["median_high"]) == (0.5, 9.1)
    assert hebbian["coverage"] == pytest.approx(0.9375)
    headers = [c.header for c in length.columns]
    assert "failed (< 9 laps): k of n (share; 95% CI)" in headers
    assert hebbian["failed"] == "4 of 5 (80 %; 28-99 %)"
    assert hebbian["stuck"] == "1 of 5 (20 %; 1-72 %)"
    # the arm degrading length and noise at once is in neither sweep, and says so
    assert any("raahn_len450_noise0.1" in n for n in length.notes)
    assert [r["value"] for r in noise.rows] == ["0", "0.1", "0", "0.1"]
    assert dead.rows[1]["value"] == "5" and dead.rows[1]["failed"].startswith("4 of 5")
    assert any("93 %" in n for n in length.notes)
    assert any("Clopper-Pearson" in n for n in length.notes)


def test_tune_figure(sweep_sections):
    section = sweep_sections["tune"]
    (table,) = section.tables
    assert [c.header for c in table.columns][:3] == [
        "sample", "arms.global_reward.agent.learning_rate",
        "arms.global_reward.modulation.horizon"]
    # best first; trial 1 pools its two root seeds (4 runs: 6.0, 6.2, 6.4, 6.6)
    assert [(r["trial"], r["n"]) for r in table.rows] == [(2, 2), (1, 4), (3, 2)]
    assert [r["objective"] for r in table.rows] == pytest.approx([6.85, 6.3, 5.25])
    figure = section.figures[0].figure
    rate, horizon = figure.axes
    assert rate.get_xlabel() == "arms.global_reward.agent.learning_rate"
    assert "final_mean_reward:mean" in rate.get_ylabel()
    trials = next(c for c in horizon.collections if c.get_label() == "trial")
    points = sorted(map(tuple, offsets(trials).tolist()))
    assert [x for x, _ in points] == [5, 10, 20]
    assert [y for _, y in points] == pytest.approx([6.3, 6.85, 5.25])
    best = next(c for c in rate.collections if c.get_label() == "highest objective")
    assert offsets(best)[0].tolist() == pytest.approx([0.5, 6.85])


def test_tune_best_trial_follows_the_recorded_direction():
    import numpy as np

    from hebbrun.report.tuning import best_trial

    values = np.array([6.1, np.nan, 6.9, 5.2])
    assert best_trial(values, "maximize") == 2 and best_trial(values, None) == 2
    assert best_trial(values, "minimize") == 3
    assert best_trial(np.array([np.nan]), "maximize") is None
