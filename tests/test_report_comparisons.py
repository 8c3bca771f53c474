"""The comparison tables of the versus report on hand-made runs.csv / episodes.csv frames:
Kaplan-Meier medians of censored times, medians with distribution-free intervals, Fisher on
shares, Holm over one table, the rliable-style aggregate, the sensor degradation tests per
cell, and the published-scale rule kept."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from hebbrun.core import comparisons
from hebbrun.core.published import DEFAULT_SUITES_DIR, References, load_suites
from hebbrun.protocols.reports import car
from hebbrun.report.build import build_sections
from hebbrun.report.comparison_tables import (
    SHARE,
    TIME,
    VALUE,
    Outcome,
    Scores,
    Times,
    aggregate_table,
    comparison_table,
)
from hebbrun.report.load import RunData, registered_contract
from hebbrun.report.pool import Sample, pool_tables

# Arm a (the reference: listed first) and arm b, three runs each, at most 3 episodes.
#   a0: one 10,000-tick crash-free episode                  -> success at 10,000 ticks
#   a1: 5,000 ticks with 2 crashes, then success            -> success at 15,000 ticks
#   a2: three failed episodes of 5,000 ticks                -> censored at 15,000 ticks
#   b0: 4,000 ticks with 1 crash, then success              -> success at 14,000 ticks
#   b1, b2: three failed episodes of 3,000 ticks            -> censored at 9,000 ticks
EPISODES = pd.DataFrame({
    "arm": ["a"] * 6 + ["b"] * 8,
    "repeat": [0, 1, 1, 2, 2, 2, 0, 0, 1, 1, 1, 2, 2, 2],
    "episode": [0, 0, 1, 0, 1, 2, 0, 1, 0, 1, 2, 0, 1, 2],
    "ticks": [10000, 5000, 10000, 5000, 5000, 5000, 4000, 10000, 3000, 3000, 3000, 3000,
              3000, 3000],
    "laps": [9.5, 4.0, 9.0, 2.0, 2.0, 2.0, 3.0, 8.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0],
    "crashes": [0, 2, 0, 1, 1, 3, 1, 0, 1, 2, 1, 4, 1, 1],
    "success": [1, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0]})
RUNS = pd.DataFrame({
    "arm": ["a"] * 3 + ["b"] * 3, "repeat": [0, 1, 2] * 2, "status": ["complete"] * 6,
    "episodes_to_success": [1, 2, None, 2, None, None], "success": [1, 1, 0, 1, 0, 0],
    "final_laps": [9.5, 9.0, None, 8.0, None, None], "total_crashes": [0, 2, 5, 1, 4, 6]})
CONFIG = {"protocol": {"name": "crash_count", "min_ticks": 2500, "success_ticks": 10000,
                       "max_episodes": 3},
          "arms": {"a": {"agent": {"name": "hebbian"}, "modulation": {"name": "none"}},
                   "b": {"agent": {"name": "ppo"}, "modulation": {"name": "ppo"}}}}


def sample(experiment: str, protocol: str, tables: dict[str, pd.DataFrame],
           config: dict) -> Sample:
    config = {"experiment_name": experiment, "agent": {"name": "hebbian"},
              "modulation": {"name": "none"}, "env": {"name": "car_track"}, **config}
    run = RunData(path=Path("/nowhere") / experiment / "r1", experiment=experiment,
                  run_id="r1", protocol=protocol, status="complete", config=config,
                  manifest={"root_seed": 0}, tables=tables,
                  contract=registered_contract(protocol))
    return Sample(experiment=experiment, protocol=protocol, members=[run],
                  tables=pool_tables([run]))


def crash_sample(runs: pd.DataFrame = RUNS):
    return sample("versus_car", "crash_count", {"episodes": EPISODES, "runs": runs},
                  config=CONFIG)


def by_outcome(table, prefix: str) -> dict[str, dict]:
    """arm label -> row of the first outcome whose label starts with ``prefix``."""
    return {row["arm"]: row for row in table.rows if row["outcome"].startswith(prefix)}


def test_censored_times_get_kaplan_meier_medians_and_log_rank():
    table = car.car_statistics(crash_sample(), None)
    ticks = by_outcome(table, "ticks to the first crash-free")
    a, b = ticks["a (hebbian + none)"], ticks["b (ppo)"]
    # A run that used up its episodes is censored at the tick budget (3 x 10,000), not at
    # the fewer ticks it drove. a: events at 10,000 (3 at risk) and 15,000 (2 at risk):
    # S = 2/3, then 1/3 -> the median is 15,000 (the first S <= 1/2), never the mean of
    # the two successes (12,500)
    assert a["estimate"] == 15000 and a["events"] == "2 of 3" and a["n"] == 3
    # b: its only success at 14,000 with all 3 at risk: S = 2/3, the median not reached
    # (censored at the 9,000 ticks they drove, b would wrongly reach S = 0 at 14,000)
    assert math.isnan(b["estimate"]) and b["events"] == "1 of 3"
    assert a["test"] == "reference" and b["test"] == "log-rank"
    want = stats.logrank(stats.CensoredData(uncensored=[14000.0], right=[30000.0, 30000.0]),
                         stats.CensoredData(uncensored=[10000.0, 15000.0], right=[30000.0]))
    assert b["p"] == pytest.approx(want.pvalue)
    # episodes: a reaches S = 1/3 at 2 episodes; b stays at 2/3 (median not reached: empty)
    episodes = by_outcome(table, "episodes to the first")
    assert episodes["a (hebbian + none)"]["estimate"] == 2
    assert math.isnan(episodes["b (ppo)"]["estimate"]) and episodes["b (ppo)"]["events"] == "1 of 3"
    assert "not bounded" in episodes["b (ppo)"]["ratio"]  # no ratio without an interval


def test_counts_get_order_statistic_intervals_and_mann_whitney():
    table = car.car_statistics(crash_sample(), None)
    crashes = by_outcome(table, "crashes in all episodes")
    a, b = crashes["a (hebbian + none)"], crashes["b (ppo)"]
    # n = 3: the interval is the range (coverage 1 - 2^(1-3) = 0.75)
    assert (a["estimate"], a["low"], a["high"], a["coverage"]) == (2, 0, 5, 0.75)
    assert (b["estimate"], b["low"], b["high"]) == (4, 1, 6)
    # U of b over a: 1 > 0; 4 > 0, 2; 6 > 0, 2, 5 -> 6 of 9 pairs; the exact two-sided
    # p for 3 and 3 runs: P(U >= 6) = 7/20, doubled
    assert b["p"] == pytest.approx(0.7)
    assert b["better"] == pytest.approx(1 - 6 / 9)  # fewer crashes is better
    final = by_outcome(table, "laps of the crash-free")
    assert final["a (hebbian + none)"]["n"] == 2 and final["b (ppo)"]["estimate"] == 8.0
    success = by_outcome(table, "runs with a crash-free")
    assert success["a (hebbian + none)"]["events"] == "2 of 3"
    assert success["b (ppo)"]["p"] == pytest.approx(1.0)  # Fisher: 2/3 against 1/3


def test_every_p_of_the_table_is_holm_adjusted_together():
    table = car.car_statistics(crash_sample(), None)
    tested = [row for row in table.rows if "p" in row]
    assert len(tested) == 5  # ticks, episodes (log-rank), crashes, final laps (MW), success
    p = sorted(row["p"] for row in tested)
    # Holm by hand: the i-th smallest times (5 - i), running maximum, at most 1
    want, running = [], 0.0
    for i, value in enumerate(p):
        running = max(running, min(1.0, (5 - i) * value))
        want.append(running)
    got = sorted((row["p"], row["p_holm"]) for row in tested)
    assert [h for _, h in got] == pytest.approx(want)
    assert any("adjusted together for its 5 comparisons" in note for note in table.notes)


def test_intervals_are_cut_to_the_declared_range():
    # A value outside the quantity's range (a corrupt -3 crash count) cannot pull the
    # interval below 0; a share's interval is [0, 1] at k = 0 and k = n.
    outcomes = [Outcome("crashes", "crashes", VALUE, {"x": np.array([-3.0, 1.0, 2.0]),
                                                      "y": np.array([0.0, 0.0, 1.0])},
                        bounds=(0.0, None)),
                Outcome("ok", "succeeded", SHARE, {"x": np.ones(4, bool),
                                                   "y": np.zeros(4, bool)}),
                Outcome("t", "time", TIME, {"x": Times(np.array([5.0, 7.0]),
                                                       np.array([True, True])),
                                            "y": Times(np.array([9.0, 9.0]),
                                                       np.array([False, False]))},
                        bounds=(0.0, 8.0))]
    table = comparison_table("t", "t", outcomes, ["x", "y"], {}, "x")
    rows = {(r["outcome"], r["arm"]): r for r in table.rows}
    assert rows[("crashes", "x")]["low"] == 0.0 and rows[("crashes", "x")]["high"] == 2.0
    assert (rows[("succeeded", "x")]["low"], rows[("succeeded", "x")]["high"]) == (
        pytest.approx(0.3976, abs=1e-4), 1.0)
    assert (rows[("succeeded", "y")]["low"], rows[("succeeded", "y")]["high"])[0] == 0.0
    assert rows[("succeeded", "y")]["p"] == pytest.approx(1 / 35)  # Fisher 4/4 vs 0/4
    assert rows[("time", "x")]["estimate"] == 5.0
    assert math.isnan(rows[("time", "y")]["estimate"])  # never succeeded: not reached


def test_the_frozen_policy_column_is_censored_where_empty():
    runs = RUNS.assign(ticks_to_frozen_success=[7500, None, None, 12500, 5000, None])
    table = car.car_statistics(crash_sample(runs), None)
    frozen = by_outcome(table, "ticks to the first crash-free frozen")
    # a: 7,500 (event), a1 and a2 censored at the tick budget 30,000 -> S = 2/3: median not
    # reached; b: 5,000 and 12,500, b2 censored at 30,000 -> S 2/3, then 1/3
    assert math.isnan(frozen["a (hebbian + none)"]["estimate"])
    assert frozen["a (hebbian + none)"]["events"] == "1 of 3"
    assert frozen["b (ppo)"]["estimate"] == 12500 and frozen["b (ppo)"]["events"] == "2 of 3"
    assert frozen["b (ppo)"]["test"] == "log-rank"


def test_aggregate_iqm_and_probability_of_improvement():
    tasks = [Scores("one", {"r": np.array([1.0, 2.0, 3.0, 4.0]),
                            "x": np.array([2.0, 3.0, 4.0, 5.0])}),
             Scores("two", {"r": np.array([0.0, 0.0]), "x": np.array([1.0, 0.0])})]
    table = aggregate_table("agg", "agg", tasks, ["r", "x"], {}, "r", bounds=(0.0, None))
    rows = {(r["task"], r["arm"]): r for r in table.rows}
    # IQM of 1, 2, 3, 4: the mean of the middle two = 2.5
    assert rows[("one", "r")]["iqm"] == pytest.approx(2.5)
    # P(x > r) on task one: pairs 16, x > r in 10, ties 3 -> (10 + 1.5) / 16
    assert rows[("one", "x")]["improvement"] == pytest.approx(11.5 / 16)
    # over both tasks: the mean of 11.5/16 and (task two: 1 > 0 twice, ties 2 -> 3/4)
    both = rows[("all tasks (stratified)", "x")]
    assert both["improvement"] == pytest.approx((11.5 / 16 + 0.75) / 2)
    assert 0.0 <= both["improvement_low"] <= both["improvement"] <= both["improvement_high"] <= 1
    assert rows[("one", "r")]["improvement_text"] == "reference"
    # reproducible: the bootstrap is seeded
    again = aggregate_table("agg", "agg", tasks, ["r", "x"], {}, "r")
    assert again.rows[-1]["iqm_low"] == table.rows[-1]["iqm_low"]


def test_profiles_are_shares_above_tau():
    share = comparisons.profile([[1.0, 2.0, 3.0, 4.0], [0.0, 5.0]], [0.5, 2.5, 4.5])
    # task one: 4/4, 2/4, 0/4 above; task two: 1/2, 1/2, 1/2 -> averaged
    np.testing.assert_allclose(share, [0.75, 0.5, 0.25])
    point, low, high = comparisons.bootstrap_profile([[1.0, 2.0, 3.0, 4.0]], [2.5])
    assert point[0] == 0.5 and 0.0 <= low[0] <= 0.5 <= high[0] <= 1.0


def test_the_ratio_of_medians_comes_with_its_interval_or_not_at_all():
    ratio, low, high = comparisons.bootstrap_median_ratio(
        [20.0, 22.0, 24.0, 26.0, 28.0], [True] * 5, [10.0, 11.0, 12.0, 13.0, 14.0], [True] * 5)
    assert ratio == pytest.approx(24 / 12) and low <= ratio <= high
    censored = comparisons.bootstrap_median_ratio([5.0, 5.0, 5.0], [False] * 3,
                                                  [1.0, 2.0, 3.0], [True] * 3)
    assert all(math.isnan(v) for v in censored)


def test_the_versus_section_has_the_statistics_aggregate_and_profile():
    sections = build_sections([crash_sample()], References(load_suites(DEFAULT_SUITES_DIR)))
    versus = sections[-1]
    assert [t.name for t in versus.tables] == ["versus_car_statistics", "versus_car_aggregate",
                                               "versus_car"]
    assert [f.name for f in versus.figures] == ["versus_car_curves", "versus_car_profile"]
    aggregate = {row["arm"]: row for row in versus.tables[1].rows}
    # scores: final laps, 0 for a run without a crash-free episode: a 9.5, 9.0, 0; b 8, 0, 0
    assert aggregate["a (hebbian + none)"]["iqm"] == pytest.approx(stats.trim_mean([9.5, 9, 0],
                                                                              0.25))
    statistics = versus.tables[0]
    scale = next(note for note in statistics.notes if note.startswith("Scale pooled"))
    assert "protocol.success_ticks = 10,000" in scale and "3 runs per arm" in scale
    assert "root seed 0" in scale
    assert all(row["root_seeds"] == "0" for row in statistics.rows)


def test_a_reduced_scale_sample_is_never_set_beside_a_published_number():
    # msc's crash_count publishes final laps at 5 runs and 50 episodes; 3 runs at 3 episodes
    # are a reduced scale: no published column in its summary, none in the comparison table
    references = References(load_suites(DEFAULT_SUITES_DIR))
    reduced = sample("crash_count", "crash_count", {"episodes": EPISODES, "runs": RUNS},
                     config={**CONFIG, "env": {"name": "car_track", "track": "raahn"}})
    section = build_sections([reduced], references)[0]
    summary, statistics = section.tables
    assert "published" not in [c.key for c in summary.columns]
    assert any(note.startswith("Reduced scale, not comparable") for note in summary.notes)
    assert any(note.startswith("Reduced scale, not comparable") for note in statistics.notes)
    assert "published" not in [c.key for c in statistics.columns]


def test_frozen_policy_runs_are_censored_at_their_last_checkpoint():
    runs = RUNS.assign(ticks_to_frozen_success=[7500, None, None, 12500, 5000, None])
    # frozen_eval.csv: a drive every 2,500 run ticks; b2's last checkpoint was at 7,500
    frozen = pd.DataFrame({"arm": ["b"] * 4, "repeat": [2] * 4, "checkpoint": range(4),
                           "learn_tick": [0, 2500, 5000, 7500], "laps": [0.0] * 4,
                           "crashes": [3, 2, 1, 1], "blocked_share": [0.0] * 4})
    # without a tick budget in the config (no protocol.max_episodes) a run is censored at
    # its last checkpoint, else at the ticks it drove (a1: 15,000)
    unbudgeted = {**CONFIG, "protocol": {"name": "crash_count", "success_ticks": 10000}}
    with_table = sample("versus_car", "crash_count",
                        {"episodes": EPISODES, "runs": runs, "frozen_eval": frozen},
                        config=unbudgeted)
    outcome = next(o for o in car.crash_outcomes(with_table) if o.key == car.FROZEN_SUCCESS)
    assert outcome.data["b"].times.tolist() == [12500, 5000, 7500]
    assert outcome.data["b"].events.tolist() == [True, True, False]
    assert outcome.data["a"].times.tolist() == [7500, 15000, 15000]
    # with the budget (3 x 10,000 ticks) every run without the event is censored there
    budgeted = sample("versus_car", "crash_count",
                      {"episodes": EPISODES, "runs": runs, "frozen_eval": frozen}, config=CONFIG)
    outcome = next(o for o in car.crash_outcomes(budgeted) if o.key == car.FROZEN_SUCCESS)
    assert outcome.data["b"].times.tolist() == [12500, 5000, 30000]


def test_an_ablation_arm_is_its_own_series_compared_with_the_usual_arm():
    """Arms of one agent that differ in a setting (an ablation's FIFO buffer) are never pooled
    as that agent: each is its own series, compared with the other agent of the claim and
    with its agent's usual arm."""
    from hebbrun.report.build import degradation_section

    laps = {"hebbian_len350": [9.0, 9.2, 9.4], "raahn_len350": [9.5, 9.6, 9.7],
            "hebbian_len500": [3.0, 3.5, 4.0], "raahn_len500": [8.0, 8.5, 9.0],
            "raahn_fifo_len500": [8.1, 8.4, 8.9]}
    runs = pd.DataFrame({"arm": [a for a in laps for _ in range(3)],
                         "repeat": [0, 1, 2] * len(laps), "status": ["complete"] * 3 * len(laps),
                         "laps": [v for values in laps.values() for v in values],
                         "crashes": [1] * 3 * len(laps)})
    arms = {arm: {"agent": {"name": arm.split("_")[0],
                            "buffer": "fifo" if "fifo" in arm else "novelty"},
                  "modulation": {"name": "wall_avoidance"},
                  "env": {"sensor_length": int(arm[-3:])}} for arm in laps}
    laps_sample = sample("sensor_degradation_ablation", "laps", {"runs": runs},
                         config={"protocol": {"name": "laps"}, "arms": arms})
    references = References(load_suites(DEFAULT_SUITES_DIR))
    section = degradation_section([laps_sample], references)
    cells = next(t for t in section.tables if not t.name.endswith("_tests"))
    assert [(row["series"], row["n"]) for row in cells.rows if row["value"] == "500"] == [
        ("hebbian", 3), ("raahn", 3), ("raahn [agent.buffer=fifo]", 3)]
    tests = next(t for t in section.tables if t.name.endswith("_tests"))
    assert [(row["a"], row["b"]) for row in tests.rows if row["value"] == "500"] == [
        ("raahn", "hebbian"), ("raahn [agent.buffer=fifo]", "hebbian"),
        ("raahn [agent.buffer=fifo]", "raahn")]
