"""The pendulum comparison's table of learners against the policies that do not learn
(hebbrun/protocols/reports/angle_sweep.py) on hand-made tables."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from scipy import stats

from hebbrun.protocols.reports import angle_sweep
from hebbrun.report.load import RunData, registered_contract
from hebbrun.report.pool import Sample

PAIR = {"start_theta": 0.1, "start_phi": 0.1}


def _sample() -> Sample:
    config = {"experiment_name": "versus_pendulum", "protocol": {"name": "angle_sweep"},
              "agent": {"name": "ppo"}, "modulation": {"name": "none"},
              "env": {"name": "double_pendulum"},
              "arms": {"heb": {"agent": {"name": "hebbian"},
                               "modulation": {"name": "episodic"}},
                       "heb_bias": {"agent": {"name": "hebbian", "bias_input": True},
                                    "modulation": {"name": "episodic"}},
                       "rand": {"agent": {"name": "random"}},
                       "push": {"agent": {"name": "constant"}}}}
    # heb: 150 training episodes in one run, the last 100 of length 5 (the first 50: 90,
    # which must not count); heb_bias: the last 100 of length 30; rand: 20 evaluation
    # episodes of 8 and 12; push: 20 of length 3
    episodes = pd.DataFrame({
        "arm": ["heb"] * 150 + ["heb_bias"] * 100 + ["rand"] * 20 + ["push"] * 20,
        "repeat": 0, **PAIR,
        "length": [90] * 50 + [5] * 100 + [30] * 100 + [8, 12] * 10 + [3] * 20})
    runs = pd.DataFrame({"arm": ["heb", "heb_bias", "rand", "push"], "repeat": 0, **PAIR,
                         "status": "complete", "episodes": [150, 100, 0, 0],
                         "steps": [4000, 3000, 0, 0],
                         "final_eval_accuracy": [0.0, 0.0, 0.0, 0.0]})
    tables = {"episodes": episodes, "runs": runs}
    run = RunData(path=Path("/nowhere/versus_pendulum/r1"), experiment="versus_pendulum",
                  run_id="r1", protocol="angle_sweep", status="complete", config=config,
                  manifest={"root_seed": 0}, tables=tables,
                  contract=registered_contract("angle_sweep"))
    return Sample(experiment="versus_pendulum", protocol="angle_sweep", members=[run],
                  tables=tables)


def test_every_learner_against_every_non_learning_policy_of_its_pair():
    table = angle_sweep.baseline_table(_sample())
    rows = {(row["agent"], row["reference"]): row for row in table.rows}
    plain, bias = "hebbian + episodic", "hebbian + episodic (bias input)"
    assert set(rows) == {(plain, "random + none"), (plain, "constant + none"),
                         (bias, "random + none"), (bias, "constant + none")}
    below = rows[(plain, "random + none")]
    assert below["length"] == 5.0 and below["reference_length"] == 10.0  # last 100 only
    assert below["improvement"] == 0.0
    p = stats.mannwhitneyu([5] * 100, [8, 12] * 10, alternative="two-sided").pvalue
    assert np.isclose(below["p_value"], p)
    # Holm over the table's 4 rows: the i-th smallest p (from 0) times 4 - i, running max
    raw = [row["p_value"] for row in table.rows]
    order = np.argsort(raw, kind="stable")
    expected = np.maximum.accumulate([min(1.0, (4 - i) * raw[j]) for i, j in enumerate(order)])
    for i, j in enumerate(order):
        assert np.isclose(table.rows[j]["p_holm"], expected[i])
    assert below["verdict"] == "shorter episodes"
    assert rows[(bias, "random + none")]["verdict"] == "longer episodes"
    assert rows[(plain, "constant + none")]["verdict"] == "longer episodes"
