"""The comparison report parts (hebbrun/protocols/reports: car, evaluate) on hand-made tables:
ticks to the first crash-free episode, the laps arm, the generalisation matrix, and the
section a suite's ``sections`` combines from two experiments."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from hebbrun.core.published import DEFAULT_SUITES_DIR, References, load_suites
from hebbrun.protocols.reports import car, evaluate
from hebbrun.report.build import build_sections
from hebbrun.report.load import RunData, registered_contract
from hebbrun.report.pool import Sample


def sample(experiment: str, protocol: str, tables: dict[str, pd.DataFrame],
           config: dict | None = None) -> Sample:
    config = {"experiment_name": experiment, "protocol": {"name": protocol, "ticks": 1000},
              "agent": {"name": "hebbian"}, "modulation": {"name": "none"},
              "env": {"name": "car_track"}, **(config or {})}
    run = RunData(path=Path("/nowhere") / experiment / "r1", experiment=experiment,
                  run_id="r1", protocol=protocol, status="complete", config=config,
                  manifest={"root_seed": 0}, tables=tables,
                  contract=registered_contract(protocol))
    return Sample(experiment=experiment, protocol=protocol, members=[run], tables=tables)


CRASH_EPISODES = pd.DataFrame({
    "arm": ["hebbian"] * 4 + ["ppo"] * 2, "repeat": [0, 0, 0, 1, 0, 0],
    "episode": [0, 1, 2, 0, 0, 1], "ticks": [2500, 3000, 10000, 10000, 2600, 2700],
    "laps": [1.0, 2.0, 9.5, 9.0, 0.1, 0.2], "crashes": [3, 1, 0, 0, 9, 8],
    "success": [0, 0, 1, 1, 0, 0]})
CRASH_RUNS = pd.DataFrame({"arm": ["hebbian", "hebbian", "ppo"], "repeat": [0, 1, 0],
                           "status": ["complete"] * 3, "episodes_to_success": [3, 1, None],
                           "success": [1, 1, 0], "final_laps": [9.5, 9.0, None],
                           "total_crashes": [4, 0, 17]})
TIMINGS = pd.DataFrame({"arm": ["hebbian", "hebbian", "ppo"], "repeat": [0, 1, 0],
                        "stage": ["total"] * 3, "wall_time_s": [3.0, 2.0, 40.0],
                        "steps": [15500, 10000, 5300]})
LAPS_EPISODES = pd.DataFrame({
    "arm": ["ppo"] * 4, "repeat": [0, 0, 1, 1], "episode": [0, 1, 0, 1],
    "ticks": [10000] * 4, "laps": [0.5, 4.0, 1.0, 6.0], "crashes": [5, 0, 2, 1]})


def test_ticks_to_the_first_crash_free_episode_and_final_laps():
    crash = sample("versus_car", "crash_count", {"episodes": CRASH_EPISODES, "runs": CRASH_RUNS,
                                                 "timings": TIMINGS})
    success = car.ticks_to_success(crash)
    assert success.ticks.tolist()[:2] == [15500.0, 10000.0] and np.isnan(success.ticks[2])
    assert success.final_laps.tolist()[:2] == [9.5, 9.0]
    laps_runs = pd.DataFrame({"arm": ["ppo", "ppo"], "repeat": [0, 1],
                              "status": ["complete"] * 2})
    laps = sample("versus_car_laps", "laps", {"episodes": LAPS_EPISODES, "runs": laps_runs})
    table = car.car_table(crash, laps)
    rows = {row["arm"]: row for row in table.rows}
    hebbian = rows["hebbian + none"]  # the label: agent + modulation of the arm's config
    assert hebbian["succeeded"] == "2/2" and hebbian["wall_crash"] == 3.0
    assert hebbian["root_seeds"] == ""  # the hand-made tables are not pooled: no root_seed
    assert rows["ppo"]["succeeded"] == "0/1" and rows["ppo"]["laps_runs"] == 2
    assert rows["ppo"]["laps_ticks"] == 20000.0
    # the outcomes moved to the statistics table: censored, Kaplan-Meier, never a median
    # of the runs that succeeded only
    statistics = car.car_statistics(crash, laps)
    by = {(r["outcome"], r["arm"]): r for r in statistics.rows}
    ticks = by[("ticks to the first crash-free success episode", "hebbian + none")]
    assert ticks["estimate"] == 10000 and ticks["events"] == "2 of 2"  # S(10,000) = 1/2
    rate = by[("laps arm: laps per 10,000 ticks in the last segment", "ppo")]
    assert rate["estimate"] == 5.0  # laps per 10,000 ticks in the last segment: 4 and 6
    clean = by[("laps arm: ticks to the first crash-free segment", "ppo")]
    assert clean["events"] == "1 of 2"  # repeat 0 at 20,000; repeat 1 censored at 20,000
    curves = car.tick_curves(crash)
    assert curves.ticks_end.tolist() == [2500, 5500, 15500, 10000, 2600, 5300]
    np.testing.assert_allclose(curves.laps_per[:3], [4.0, 20.0 / 3.0, 9.5])


def test_the_generalisation_matrix_is_the_mean_over_saved_agents():
    episodes = pd.DataFrame({
        "arm": ["oval"] * 4 + ["cross"] * 4, "repeat": [0] * 8, "episode": list(range(8)),
        "trained_arm": ["hebbian", "hebbian", "ppo", "ppo"] * 2,
        "trained_repeat": [0, 1, 0, 1] * 2, "agent": ["hebbian", "hebbian", "ppo", "ppo"] * 2,
        "trained_env": ["raahn"] * 8, "env": ["oval"] * 4 + ["cross"] * 4,
        "steps": [100] * 8, "laps": [1.0, 3.0, 0.0, 0.5, 2.0, 2.0, 0.1, 0.3],
        "crashes": [0, 2, 5, 7, 1, 1, 3, 3], "balanced_share": [np.nan] * 8})
    runs = pd.DataFrame({"arm": ["oval", "cross"], "repeat": [0, 0], "status": ["complete"] * 2})
    evaluation = sample("versus_generalise", "evaluate", {"episodes": episodes, "runs": runs})
    [table] = evaluate.evaluate_tables(evaluation, None)
    rows = {row["trained_arm"]: row for row in table.rows}
    assert rows["hebbian"]["laps_oval"] == 2.0 and rows["hebbian"]["crashes_oval"] == 1.0
    assert rows["ppo"]["laps_cross"] == 0.2 and rows["ppo"]["trained_env"] == "raahn"
    assert [c.key for c in table.columns][3:] == ["laps_oval", "crashes_oval", "laps_cross",
                                                  "crashes_cross"]


def test_build_report_adds_the_comparison_sections():
    crash = sample("versus_car_smoke", "crash_count", {"episodes": CRASH_EPISODES,
                                                       "runs": CRASH_RUNS, "timings": TIMINGS})
    sections = build_sections([crash], References(load_suites(DEFAULT_SUITES_DIR)))
    assert [s.heading for s in sections] == ["versus_car_smoke",
                                             "Hebbian learning vs PPO: the car"]
    assert [t.name for t in sections[-1].tables] == ["versus_car_statistics",
                                                     "versus_car_aggregate", "versus_car"]
    assert [f.name for f in sections[-1].figures] == ["versus_car_curves", "versus_car_profile"]
    # the grouping is the suite's data: without it the two experiments stay apart
    assert [s.heading for s in build_sections([crash], References([]))] == ["versus_car_smoke"]
