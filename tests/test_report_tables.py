"""Golden numbers of the report tables on the fixture CSVs (tests/fixtures/report/results).

The expected values are worked out by hand from the fixture values written in
tests/fixtures/report/make_fixtures.py; the CI bounds are checked against an independent
plain-Python bootstrap with the same generator.
"""

from __future__ import annotations

import math
from pathlib import Path

import pandas as pd
import pytest
from test_report_stats import loop_bootstrap

from hebbrun.report.load import choose_run
from hebbrun.report.metrics import TABLE_BUILDERS
from hebbrun.report.published import DEFAULT_SUITES_DIR, References, load_suites, thesis_minutes
from hebbrun.report.tables import Column, Table, to_latex, to_markdown, write_table

RESULTS = Path(__file__).parent / "fixtures" / "report" / "results"


@pytest.fixture(scope="module")
def references() -> References:
    return References(load_suites(DEFAULT_SUITES_DIR))


def tables_of(experiment: str, references: References) -> list[Table]:
    run = choose_run(RESULTS / experiment, [])
    return TABLE_BUILDERS[run.protocol](run, references.spec_for(run.experiment, run.protocol))


def row(table: Table, **keys) -> dict:
    matches = [r for r in table.rows if all(r.get(k) == v for k, v in keys.items())]
    assert len(matches) == 1, (keys, table.rows)
    return matches[0]


def test_laps_original_against_hand_computation(references):
    (table,) = tables_of("laps_original", references)
    hebbian = row(table, metric="laps", arm="hebbian")
    assert hebbian["n"] == 4
    assert hebbian["value"] == pytest.approx(9.25)
    assert hebbian["sd"] == pytest.approx(math.sqrt(1.25 / 3))
    low, high = loop_bootstrap([9.0, 9.5, 8.5, 10.0])
    assert (hebbian["ci_low"], hebbian["ci_high"]) == pytest.approx((low, high))
    assert hebbian["published"] == 9.2
    assert hebbian["difference"] == pytest.approx(0.05)
    assert "2-2-4" in hebbian["source"]
    raahn = row(table, metric="laps", arm="raahn")
    # 8.0 9.0 8.8 9.2: mean 8.75, squared deviations sum 0.83
    assert raahn["value"] == pytest.approx(8.75)
    assert raahn["sd"] == pytest.approx(math.sqrt(0.83 / 3))
    assert raahn["published"] == 8.8 and raahn["difference"] == pytest.approx(-0.05)
    crashes = row(table, metric="crashes", arm="raahn")
    assert crashes["value"] == pytest.approx(3.0) and pd.isna(crashes.get("published"))


def test_crash_count_final_laps(references):
    (table,) = tables_of("crash_count", references)
    # The newer run of crash_count is still running: the complete one must be used.
    raahn = row(table, metric="final_laps", arm="raahn", statistic="mean")
    # raahn repeat 3 diverged: excluded, so n = 3 (9.9, 9.66, 9.75)
    assert raahn["n"] == 3 and raahn["value"] == pytest.approx((9.9 + 9.66 + 9.75) / 3)
    reward = row(table, metric="final_laps", arm="global_reward", statistic="mean")
    # the capped run has an empty final_laps: mean of 9.72 and 9.80
    assert reward["n"] == 2 and reward["value"] == pytest.approx(9.76)
    assert reward["published"] == 9.73 and reward["difference"] == pytest.approx(0.03)
    assert (reward["ci_low"], reward["ci_high"]) == pytest.approx(loop_bootstrap([9.72, 9.80]))
    pooled = row(table, metric="final_laps", arm="hebbian + raahn", statistic="min")
    assert pooled["n"] == 6 and pooled["value"] == pytest.approx(9.64)
    assert pooled["published"] == 9.64 and pooled["difference"] == pytest.approx(0.0)
    steps = row(table, metric="episodes_to_success", arm="hebbian")
    assert steps["value"] == pytest.approx(3.0) and steps["sd"] == pytest.approx(1.0)
    assert any("raahn: 1 diverged" in note for note in table.notes)
    assert any("global_reward 2 of 3" in note for note in table.notes)


def test_convergence_and_cartpole(references):
    (table,) = tables_of("convergence", references)
    final = row(table, metric="final_mean_reward", arm="global_reward")
    assert final["value"] == pytest.approx((6.9 + 7.0 + 6.8) / 3)
    assert final["sd"] == pytest.approx(0.1) and final["published"] == 6.9
    assert any("7.062" in note for note in table.notes)
    (cartpole,) = tables_of("cartpole_solve", references)
    solve = row(cartpole, metric="episodes_to_solve", arm="sign_net")
    runs = pd.read_csv(next((RESULTS / "cartpole_solve").glob("*/runs.csv")))
    solved = runs["episodes_to_solve"].dropna()
    assert solve["n"] == len(solved) == 2
    assert solve["value"] == pytest.approx(solved.mean())
    assert solve["difference"] == pytest.approx(solved.mean() - 343.3)


def test_angle_sweep_in_bsc_layouts(references):
    overall, checkpoints = tables_of("ppo_angle_sweep", references)
    # Table 6 layout: every published checkpoint appears (7 pairs x 5), ours beside it
    assert len(checkpoints.rows) == 35
    first = row(checkpoints, theta=0.05, phi=0.05, episodes=100)
    assert first["n"] == 2
    assert first["cumulative_reward"] == pytest.approx(21000)
    assert first["train_accuracy"] == pytest.approx(61.0)
    assert first["eval_accuracy"] == pytest.approx(72.0)
    assert first["time_min"] == pytest.approx((30 + 36) / 2 / 60)
    assert first["thesis_reward"] == 720 and first["thesis_accuracy"] == 72.0
    assert first["thesis_time_min"] == pytest.approx(14 / 60)  # printed 0.14 = 0 min 14 s
    assert first["accuracy_diff"] == pytest.approx(0.0)
    assert first["time_diff"] == pytest.approx(0.55 - 14 / 60)
    not_run = row(checkpoints, theta=0.10, phi=0.10, episodes=10000)
    assert not_run["n"] == 0 and not_run["thesis_reward"] == 62919
    # Table 5 layout: one row per start pair, the last checkpoint (500 episodes here)
    assert len(overall.rows) == 7
    pair = row(overall, theta=0.05, phi=0.05)
    assert pair["episodes"] == 500 and pair["cumulative_reward"] == pytest.approx(115000)
    assert pair["time_min"] == pytest.approx((150 + 174) / 2 / 60)
    assert pair["eval_accuracy"] == pytest.approx(82.0)
    assert pair["averaged_accuracy"] == pytest.approx(66.0)  # (65 + 67) / 2
    assert pair["thesis_reward"] == 72728 and pair["thesis_accuracy"] == 70.12
    assert pair["thesis_time_min"] == pytest.approx(29 + 14 / 60)
    assert pair["accuracy_diff"] == pytest.approx(66.0 - 70.12)


def test_published_values_as_printed(references):
    def value(experiment, metric, arms, statistic="mean"):
        spec = references.spec_for(experiment, None)
        return next(p.value for p in spec.published
                    if p.metric == metric and p.arms == arms and p.statistic == statistic)
    assert value("laps_original", "laps", ("hebbian",)) == 9.2
    assert value("laps_original", "laps", ("raahn",)) == 8.8
    assert value("train_eval", "eval_laps", ("hebbian",)) == 9.86
    assert value("train_eval", "eval_laps", ("raahn",)) == 9.91
    assert value("train_eval", "eval_laps", ("raahn",), "min") == 9.81
    assert value("train_eval", "eval_laps", ("raahn",), "max") == 10.04
    assert value("convergence", "final_mean_reward", ("global_reward",)) == 6.9
    assert value("crash_count", "final_laps", ("hebbian", "raahn"), "min") == 9.64
    assert value("crash_count", "final_laps", ("global_reward",)) == 9.73
    assert value("cartpole_solve_smoke", "episodes_to_solve", ("sign_net",)) == 343.3
    # a freely named run falls back to its protocol's entry
    assert references.spec_for("my_sweep", "angle_sweep").name == "ppo_angle_sweep"


def test_bsc_tables_are_consistent_with_each_other(references):
    """Table 5's averaged accuracy is the mean of Table 6's five checkpoints (to 0.01)."""
    spec = references.spec_for("ppo_angle_sweep", None)
    table6 = pd.DataFrame(spec.extras["published_checkpoints"]["rows"])
    table5 = pd.DataFrame(spec.extras["published_overall"]["rows"])
    assert len(table6) == 35 and len(table5) == 7
    averaged = table6.groupby(["theta", "phi"])["accuracy"].mean()
    for _, entry in table5.iterrows():
        assert averaged[(entry["theta"], entry["phi"])] == pytest.approx(entry["accuracy"],
                                                                         abs=0.006)
    # Table 6 accuracy = reward / (10 games x episodes), to the printed rounding, except
    # the two misprints noted in hebbrun/suites/bsc.yaml
    ratio = table6["reward"] / (10 * table6["episodes"]) * 100
    off = table6[(ratio - table6["accuracy"]).abs() > 0.006]
    assert [tuple(r) for r in off[["theta", "phi", "episodes"]].itertuples(index=False)] == [
        (0.05, 0.05, 10000), (0.05, 0.10, 500)]


def test_thesis_minutes_are_minutes_dot_seconds():
    assert thesis_minutes("29.14") == pytest.approx(29 + 14 / 60)
    assert thesis_minutes("23.4") == pytest.approx(23 + 40 / 60)  # Appendix B.5: 00:23:40
    assert thesis_minutes("0.52") == pytest.approx(52 / 60)
    with pytest.raises(ValueError):
        thesis_minutes("1.75")


def test_writers(tmp_path):
    table = Table("demo_table", "Demo: laps_x & 50%", [Column("arm", "arm"),
                                                     Column("value", "laps", 2)],
                  rows=[{"arm": "hebbian_1", "value": 9.256}, {"arm": "raahn", "value": None}],
                  notes=["a note"])
    markdown = to_markdown(table)
    assert "| arm | laps |" in markdown and "| hebbian_1 | 9.26 |" in markdown
    assert "| raahn |  |" in markdown and "- a note" in markdown
    latex = to_latex(table)
    assert r"\toprule" in latex and r"hebbian\_1 & 9.26 \\" in latex
    assert r"laps\_x \& 50\%" in latex
    paths = write_table(table, tmp_path)
    frame = pd.read_csv(paths["csv"])
    assert list(frame.columns) == ["arm", "value"] and frame["value"][0] == 9.256
