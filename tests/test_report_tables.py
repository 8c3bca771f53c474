"""Golden numbers of the report tables on the fixture CSVs (tests/fixtures/report/results).

The expected values are worked out by hand from the fixture values written in
tests/fixtures/report/make_fixtures.py; the t intervals are the scipy values stored in
tests/test_report_stats.py.
"""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import pandas as pd
import pytest
import yaml
from test_report_stats import T_INTERVALS

from hebbrun.core.published import DEFAULT_SUITES_DIR, References, load_suites
from hebbrun.protocols.reports.angle_sweep import thesis_minutes
from hebbrun.report.build import protocol_report
from hebbrun.report.context import context_for
from hebbrun.report.load import collect
from hebbrun.report.pool import group_runs
from hebbrun.report.tables import Column, Table, to_latex, to_markdown, write_table

RESULTS = Path(__file__).parent / "fixtures" / "report" / "results"
CI = dict((tuple(values), interval) for values, interval in T_INTERVALS)


@pytest.fixture(scope="module")
def references() -> References:
    return References(load_suites(DEFAULT_SUITES_DIR))


def tables_of(folder: Path, references: References) -> list[Table]:
    (sample,) = group_runs(collect([folder]).runs)
    return protocol_report(sample.protocol).tables(sample, context_for(sample, references))


def row(table: Table, **keys) -> dict:
    matches = [r for r in table.rows if all(r.get(k) == v for k, v in keys.items())]
    assert len(matches) == 1, (keys, table.rows)
    return matches[0]


def headers(table: Table) -> list[str]:
    return [c.header for c in table.columns]


def test_laps_original_at_reduced_scale(references):
    (table,) = tables_of(RESULTS / "laps_original", references)
    assert table.title == ("laps_original: laps and crashes per run in 10,000 ticks with "
                           "learning on")
    hebbian = row(table, metric="laps", arm="hebbian")
    assert hebbian["n"] == 4 and hebbian["root_seed"] == "0"
    assert hebbian["value"] == pytest.approx(9.25)
    assert hebbian["sd"] == pytest.approx(math.sqrt(1.25 / 3))
    assert (hebbian["ci_low"], hebbian["ci_high"]) == pytest.approx(CI[(9.0, 9.5, 8.5, 10.0)])
    assert hebbian["median"] == pytest.approx(9.25)
    assert hebbian["stuck"] == "0 of 4 (0 %; 0-60 %)"
    raahn = row(table, metric="laps", arm="raahn")
    # 8.0 9.0 8.8 0.4: one run below 1 lap is stuck; the median 8.4 is not pulled down
    assert raahn["value"] == pytest.approx(6.55) and raahn["median"] == pytest.approx(8.4)
    # laps cannot be negative: the t interval (-0.010, 13.110) is cut at 0 (hebbrun.core.stats)
    assert CI[(8.0, 9.0, 8.8, 0.4)][0] < 0
    assert (raahn["ci_low"], raahn["ci_high"]) == pytest.approx(
        (0.0, CI[(8.0, 9.0, 8.8, 0.4)][1]))
    assert raahn["stuck"].startswith("1 of 4 (25 %;")
    # 4 runs per arm against the published 200: no published values, no difference column
    assert "published" not in headers(table) and "ours - published" not in headers(table)
    assert all("published" not in r for r in table.rows)
    assert any(n.startswith("Reduced scale, not comparable: 4 runs per arm") for n in table.notes)
    assert any("Student t interval" in n for n in table.notes)
    assert any("Clopper-Pearson" in n for n in table.notes)
    assert "Pooled 1 complete run (root seed 0): 4 runs per arm (2 arms)." in table.notes


def test_title_says_what_ran_not_what_the_preset_says(tmp_path, references):
    """A 200-tick run of 2 repeats is not "10,000 ticks (200 runs)"."""
    run = tmp_path / "laps_original" / "20250101-000000-0000000a"
    shutil.copytree(RESULTS / "laps_original" / "20250101-000000-0000000a", run)
    config = yaml.safe_load((run / "config.yaml").read_text())
    config["protocol"]["ticks"] = 200
    (run / "config.yaml").write_text(yaml.safe_dump(config))
    runs = pd.read_csv(run / "runs.csv")
    runs = runs[runs["repeat"] < 2].assign(ticks=200)
    runs.to_csv(run / "runs.csv", index=False)
    (table,) = tables_of(tmp_path / "laps_original", references)
    assert "in 200 ticks" in table.title and "10,000" not in table.title
    reduced = next(n for n in table.notes if n.startswith("Reduced scale"))
    assert "protocol.ticks = 200" in reduced and "2 runs per arm" in reduced
    assert row(table, metric="laps", arm="hebbian")["n"] == 2


def test_crash_count_pools_two_root_seeds_at_the_published_scale(references):
    table, statistics = tables_of(RESULTS / "crash_count", references)
    assert table.title == ("crash_count: laps of the first 10,000-tick crash-free episode (at "
                           "most 50 episodes)")
    assert "Pooled 2 complete runs (root seeds 0, 1): runs per arm: hebbian 5, raahn 6, " \
           "global_reward 5." in table.notes
    assert any(n.startswith("At the published scale") for n in table.notes)
    hebbian = row(table, metric="final_laps", arm="hebbian", root_seed="all")
    assert hebbian["n"] == 5 and hebbian["value"] == pytest.approx(48.54 / 5)
    assert hebbian["median"] == pytest.approx(9.7)
    # raahn: repeat 3 of seed 0 diverged (excluded); seed 1 repeat 0 ended with 0.5 laps
    raahn = row(table, metric="final_laps", arm="raahn", root_seed="all")
    assert raahn["n"] == 5 and raahn["value"] == pytest.approx(39.61 / 5)
    assert raahn["median"] == pytest.approx(9.75) and raahn["stuck"].startswith("1 of 5")
    assert row(table, metric="final_laps", arm="raahn", root_seed="1")["stuck"].startswith(
        "1 of 2")
    reward = row(table, metric="final_laps", arm="global_reward", root_seed="all")
    # the capped runs have empty final_laps: mean of 9.72, 9.80 and 9.7; 2 of 5 failed
    assert reward["n"] == 3 and reward["value"] == pytest.approx(9.74)
    assert reward["failed"] == "2 of 5 (40 %; 5-85 %)"
    assert reward["published"] == 9.73 and reward["difference"] == pytest.approx(0.01)
    per_seed = row(table, metric="final_laps", arm="global_reward", root_seed="0")
    assert per_seed["n"] == 2 and per_seed["value"] == pytest.approx(9.76)
    assert (per_seed["ci_low"], per_seed["ci_high"]) == pytest.approx(CI[(9.72, 9.80)])
    assert per_seed["failed"].startswith("1 of 3") and "published" not in per_seed
    pooled = row(table, metric="final_laps", arm="hebbian + raahn", statistic="min")
    assert pooled["n"] == 10 and pooled["value"] == pytest.approx(0.5)
    assert pooled["published"] == 9.64 and pooled["difference"] == pytest.approx(0.5 - 9.64)
    # episodes to success are censored data: the comparison table, never a mean of the
    # runs that succeeded (hebbian 3, 2, 4, 2, 3: S falls to 1/5 at 3 episodes)
    assert "episodes_to_success" not in set(r["metric"] for r in table.rows)
    steps = {r["arm"]: r for r in statistics.rows if r["outcome"].startswith("episodes")}
    hebbian_steps = steps["hebbian + wall_avoidance"]
    assert hebbian_steps["estimate"] == 3 and hebbian_steps["events"] == "5 of 5"
    assert steps["global_reward"]["events"] == "3 of 5"
    assert steps["global_reward"]["test"] == "log-rank"
    assert steps["hebbian + wall_avoidance"]["root_seeds"] == "0, 1"
    assert any("raahn: 1 diverged" in note for note in table.notes)
    assert any("global_reward 3 of 5" in note for note in table.notes)
    assert "ours - published" in headers(table)


def test_convergence_median_and_stuck_runs(references):
    (table,) = tables_of(RESULTS / "convergence", references)
    assert "(4 episodes of 1,200 ticks, agent kept)" in table.title
    final = row(table, metric="final_mean_reward", arm="global_reward")
    assert final["value"] == pytest.approx(6.58) and final["median"] == pytest.approx(6.9)
    assert (final["ci_low"], final["ci_high"]) == pytest.approx(CI[(6.9, 7.0, 6.8, 7.0, 5.2)])
    # repeat 4 has 300 of 1,200 ticks blocked in its last episode (25 %), repeat 1 60 (5 %):
    # stuck at >= 10 % (definitions.stuck_blocked_share)
    assert final["stuck"] == "1 of 5 (20 %; 1-72 %)"
    assert any("at least 10% of its ticks blocked" in n for n in table.notes)
    # protocol.episodes = 4 is not the published 15
    assert "published" not in final
    assert any("protocol.episodes = 4" in n for n in table.notes)
    # the optimum of eq. 5-1 from the run's own weights and speed limits
    assert any("1.3 * 1 + 0.3 * |(15, 12)| = 7.063" in note for note in table.notes)


def test_the_eq_5_1_optimum_follows_the_runs_weights_and_speed_limits(tmp_path, references):
    """A run with other eq. 5-1 weights and another top speed gets its own optimum."""
    shutil.copytree(RESULTS / "convergence", tmp_path / "convergence")
    (config_file,) = (tmp_path / "convergence").glob("*/config.yaml")
    config = yaml.safe_load(config_file.read_text())
    config["arms"]["global_reward"]["modulation"].update(distance_weight=2.0, speed_weight=0.5)
    config["env"]["max_speed"] = 10.0
    config_file.write_text(yaml.safe_dump(config))
    (table,) = tables_of(tmp_path / "convergence", references)
    assert any("2 * 1 + 0.5 * |(10, 8)| = 8.403" in note for note in table.notes)


def test_cartpole_failures(references):
    (table,) = tables_of(RESULTS / "cartpole_solve", references)
    assert table.title.endswith("mean return of 100 episodes reached 195 (budget 150 episodes)")
    solve = row(table, metric="episodes_to_solve", arm="sign_net")
    runs = pd.read_csv(next((RESULTS / "cartpole_solve").glob("*/runs.csv")))
    solved = runs["episodes_to_solve"].dropna()
    assert solve["n"] == len(solved) == 2
    assert solve["value"] == pytest.approx(solved.mean())
    assert solve["failed"].startswith("1 of 3")
    assert "published" not in solve  # 3 runs and a 150-episode budget: reduced scale


def test_angle_sweep_in_bsc_layouts(references):
    overall, checkpoints = tables_of(RESULTS / "ppo_angle_sweep", references)
    # Table 6 layout: every published checkpoint appears (7 pairs x 5), ours beside it
    assert len(checkpoints.rows) == 35
    assert "checkpoints 100, 500" in checkpoints.title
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


def test_angle_sweep_at_reduced_scale_shows_ours_only(tmp_path, references):
    run = tmp_path / "ppo_angle_sweep" / "20250101-000000-0000000f"
    shutil.copytree(RESULTS / "ppo_angle_sweep" / "20250101-000000-0000000f", run)
    config = yaml.safe_load((run / "config.yaml").read_text())
    config["protocol"]["checkpoints"] = [100, 500]
    (run / "config.yaml").write_text(yaml.safe_dump(config))
    overall, checkpoints = tables_of(tmp_path / "ppo_angle_sweep", references)
    assert len(checkpoints.rows) == 4 and len(overall.rows) == 2  # our 2 pairs x 2 checkpoints
    for table in (overall, checkpoints):
        assert not any(h.startswith("BSc") or "- BSc" in h for h in headers(table))
        assert any("protocol.checkpoints = [100, 500]" in n for n in table.notes)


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


def test_suite_definitions_and_published_scales(references):
    assert references.definitions["stuck_laps"] == 1
    assert references.definitions["failure_laps"] == 9
    assert "93 %" in references.definitions["failure_justification"]
    assert references.spec_for("laps_original", None).published_scale == {
        "runs": 200, "config": {"protocol.ticks": 10000, "protocol.learning": True,
                                "env.track": "raahn"}}
    assert references.spec_for("crash_count", None).published_scale["runs"] == 5
    # shared with published_from
    assert references.spec_for("lqr_angle_sweep", None).published_scale["runs"] == 1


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
    assert r"laps\_x \& 50\%" in latex.replace(r"\allowbreak{}", "")  # breaks after _ allowed
    paths = write_table(table, tmp_path)
    frame = pd.read_csv(paths["csv"])
    assert list(frame.columns) == ["arm", "value"] and frame["value"][0] == 9.256
