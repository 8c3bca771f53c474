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


def generalise_runs() -> pd.DataFrame:
    """An evaluate run's runs.csv: two trained arms (hebbian, ppo) x two places, two saved
    agents each."""
    places = ["oval"] * 4 + ["cross"] * 4
    trained = ["hebbian", "hebbian", "ppo", "ppo"] * 2
    return pd.DataFrame({
        "arm": [f"{t}@{p}" for t, p in zip(trained, places)], "repeat": [0, 1] * 4,
        "seed": ["0:0"] * 8, "status": ["complete"] * 8, "place": places,
        "trained_arm": trained, "trained_repeat": [0, 1] * 4,
        "trained_root_seed": [0] * 8, "agent": trained, "trained_env": ["raahn"] * 8,
        "env": places, "steps": [100] * 8, "laps": [1.0, 3.0, 0.0, 0.5, 2.0, 2.0, 0.1, 0.3],
        "crashes": [0, 2, 5, 7, 1, 1, 3, 3], "blocked_ticks": [0] * 8})


def test_the_generalisation_matrix_is_the_mean_over_saved_agents_of_one_trained_arm():
    from hebbrun.protocols.evaluate import evaluate_contract
    from hebbrun.report.context import context_for

    runs = generalise_runs()
    episodes = runs[["arm", "repeat", "steps", "laps", "crashes", "blocked_ticks"]].assign(
        episode=0)
    evaluation = sample("versus_generalise", "evaluate", {"episodes": episodes, "runs": runs})
    evaluation.members[0].contract = evaluate_contract(("ticks",))  # as the run records it
    [matrix, summary] = evaluate.evaluate_tables(
        evaluation, context_for(evaluation, References(load_suites(DEFAULT_SUITES_DIR))))
    rows = {row["trained_arm"]: row for row in matrix.rows}
    assert rows["hebbian"]["laps_oval"] == 2.0 and rows["hebbian"]["crashes_oval"] == 1.0
    assert rows["ppo"]["laps_cross"] == 0.2 and rows["ppo"]["trained_env"] == "raahn"
    assert rows["ppo"]["agents"] == 2
    # a car run: no balanced share or return column
    assert [c.key for c in matrix.columns][3:] == ["laps_oval", "crashes_oval", "laps_cross",
                                                   "crashes_cross"]
    # the summary: per trained arm and place, n = its saved agents, never two arms pooled
    laps = {row["arm"]: row for row in summary.rows if row["metric"] == "laps"}
    assert list(laps) == ["hebbian@oval", "ppo@oval", "hebbian@cross", "ppo@cross"]
    hebbian = laps["hebbian@oval"]
    assert hebbian["n"] == 2 and hebbian["value"] == 2.0 and hebbian["median"] == 2.0
    # t interval, 2 - 1 d.f.: 2 +- 12.706 * sqrt(2) / sqrt(2), cut at 0 laps
    assert hebbian["ci_low"] == 0.0
    assert abs(hebbian["ci_high"] - (2.0 + 12.706204736174707)) < 1e-9
    # stuck: fewer than 1 lap in the drive (definitions.stuck_laps)
    assert laps["ppo@oval"]["stuck"].startswith("2 of 2") and \
        laps["hebbian@cross"]["stuck"].startswith("0 of 2")
    assert any(note.startswith("Stuck: fewer than 1 lap(s) in the drive") for note in
               summary.notes)


def test_a_generalisation_run_that_pooled_trained_arms_still_reports_its_matrix():
    """A run written before evaluate compared one arm per trained arm kept its saved agents
    in episodes.csv (its arm the place) and a mean over all of them in runs.csv: its matrix
    is drawn from episodes.csv, and no summary pools trained arms."""
    episodes = pd.DataFrame({
        "arm": ["oval"] * 4, "repeat": [0] * 4, "episode": list(range(4)),
        "trained_arm": ["hebbian", "hebbian", "ppo", "ppo"], "trained_repeat": [0, 1, 0, 1],
        "agent": ["hebbian", "hebbian", "ppo", "ppo"], "trained_env": ["raahn"] * 4,
        "env": ["oval"] * 4, "steps": [100] * 4, "laps": [1.0, 3.0, 0.0, 0.5],
        "crashes": [0, 2, 5, 7], "balanced_share": [np.nan] * 4})
    runs = pd.DataFrame({"arm": ["oval"], "repeat": [0], "status": ["complete"],
                         "agents": [4], "mean_laps": [1.125]})
    evaluation = sample("versus_generalise", "evaluate", {"episodes": episodes, "runs": runs})
    [matrix] = evaluate.evaluate_tables(evaluation, object())
    rows = {row["trained_arm"]: row for row in matrix.rows}
    assert rows["hebbian"]["laps_oval"] == 2.0 and rows["ppo"]["laps_oval"] == 0.25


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
