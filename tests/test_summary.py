"""A run ends by saying what happened: the end-of-run table (hebbrun.engine.summary), printed and in
run.log; published values only at the published scale (the report's rule, applied to a run
folder written by hand at that scale, so no full-scale run is needed)."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import pytest
from scipy import stats as scipy_stats

import hebbrun
from hebbrun.engine.summary import METHOD, run_summary, wall_time_text

ROOT = Path(__file__).resolve().parent.parent
PLUGIN_CONF = ROOT / "tests" / "plugins" / "conf"
COUNTING = ["protocol=counting", "env=counting_env", "agent=counting_agent",
            "modulation=counting_modulation"]
HEADLINE = ("success", "episodes_to_success", "final_laps")
# per arm: (episodes_to_success, success, final_laps) of 5 repeats; hebbian's last run never
# reached a crash-free episode (empty fields)
RUNS = {"hebbian": [(3, 1, 9.7), (5, 1, 9.8), (4, 1, 9.6), (6, 1, 9.9), ("", 0, "")],
        "raahn": [(2, 1, 9.7), (2, 1, 9.75), (3, 1, 9.8), (3, 1, 9.85), (4, 1, 9.9)],
        "global_reward": [(10, 1, 9.7), (12, 1, 9.72), (14, 1, 9.74), (16, 1, 9.76),
                          (18, 1, 9.78)]}


def crash_count_folder(tmp_path: Path, overrides: list[str]) -> Path:
    """A complete crash_count run folder with the preset's real config.yaml (plus
    ``overrides``) and the runs.csv of :data:`RUNS`, as the runner writes them."""
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    from hebbrun.engine.cli import CONFIG_DIR
    from hebbrun.engine.experiment import build_experiment

    with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
        cfg = compose("config", overrides=["experiment=crash_count", *overrides])
    experiment = build_experiment(cfg, tmp_path)
    run = tmp_path / "results" / "crash_count" / "20250101-000000-00000001"
    run.mkdir(parents=True)
    (run / "config.yaml").write_text(OmegaConf.to_yaml(experiment.config, resolve=True))
    (run / "manifest.json").write_text(json.dumps(
        {"experiment": "crash_count", "status": "complete", "root_seed": 0,
         "wall_time_s": 83.4, "objective": {"spec": "final_laps:mean", "value": 9.77}}))
    rows = ["arm,repeat,seed,status,episodes_to_success,success,final_laps,total_crashes"]
    for arm, repeats in RUNS.items():
        for repeat, (episodes, success, laps) in enumerate(repeats):
            rows.append(f"{arm},{repeat},0:1-{repeat},complete,{episodes},{success},{laps},3")
    (run / "runs.csv").write_text("\n".join(rows) + "\n")
    return run


def test_at_the_published_scale_the_published_values_stand_beside_ours(tmp_path):
    run = crash_count_folder(tmp_path, [])  # the preset is the published protocol
    assert run_summary(run, HEADLINE, ("success",)).splitlines() == [
        "crash_count 20250101-000000-00000001: 3 arm(s) x 5 repeat(s), complete, "
        "wall time 1 min 23 s",
        "arm              metric                value  95 % CI           n  published",
        "hebbian          success              4 of 5  [28 %, 99 %]      5",
        "hebbian          episodes_to_success   4.500  [2.446, 6.554]    4",
        "hebbian          final_laps            9.750  [9.545, 9.955]    4",
        "raahn            success              5 of 5  [48 %, 100 %]     5",
        "raahn            episodes_to_success   2.800  [1.761, 3.839]    5",
        "raahn            final_laps            9.800  [9.702, 9.898]    5",
        "global_reward    success              5 of 5  [48 %, 100 %]     5",
        "global_reward    episodes_to_success  14.000  [10.074, 17.926]  5",
        "global_reward    final_laps            9.740  [9.701, 9.779]    5  9.73",
        "hebbian + raahn  final_laps (min)      9.600                    9  9.64 (min)",
        METHOD,
        "at the published scale: published values beside ours",
        "  the published scale: 5 runs per arm, protocol.min_ticks = 2,500, "
        "protocol.success_ticks = 10,000, protocol.max_episodes = 50, env.track = raahn",
        "objective final_laps:mean: 9.77",
        f"results: {run}",
        f"next: hebbrun-report {run}",
    ]
    # the intervals are the textbook ones: t(0.975, 3) for hebbian's 4 episode counts,
    # Beta quantiles (Clopper-Pearson) for 4 successes of 5
    half = scipy_stats.t.ppf(0.975, 3) * scipy_stats.tstd([3, 5, 4, 6]) / 2
    assert (f"{4.5 - half:.3f}", f"{4.5 + half:.3f}") == ("2.446", "6.554")
    assert (round(100 * scipy_stats.beta.ppf(0.025, 4, 2)),
            round(100 * scipy_stats.beta.ppf(0.975, 5, 1))) == (28, 99)


def test_at_a_reduced_scale_there_is_no_published_column(tmp_path):
    run = crash_count_folder(tmp_path, ["protocol.max_episodes=10", "env.track=cross"])
    lines = run_summary(run, HEADLINE, ("success",), wall_time_s=8.44).splitlines()
    assert lines[0].endswith("complete, wall time 8.4 s")
    assert lines[1].split() == ["arm", "metric", "value", "95", "%", "CI", "n"]
    assert "9.73" not in "\n".join(lines) and "9.64" not in "\n".join(lines)
    assert len(lines) == 1 + 1 + 9 + 1 + 2 + 3  # title, header, 9 rows, method, scale, end
    assert lines[12:14] == [
        "reduced scale and another setup: no published comparison (protocol.max_episodes = 10; "
        "env.track = cross)",
        "  the published scale: 5 runs per arm, protocol.min_ticks = 2,500, "
        "protocol.success_ticks = 10,000, protocol.max_episodes = 50, env.track = raahn"]


def test_a_real_run_prints_the_table_and_writes_it_to_run_log(tmp_path, capsys):
    run_dir = hebbrun.run(None, [*COUNTING, "repeats=3"], config_dir=PLUGIN_CONF, cwd=tmp_path)
    printed = capsys.readouterr().out
    manifest = json.loads((run_dir / "manifest.json").read_text())
    totals = [float(line.split(",")[-1])
              for line in (run_dir / "runs.csv").read_text().splitlines()[1:]]
    mean = sum(totals) / 3
    half = scipy_stats.t.ppf(0.975, 2) * scipy_stats.tstd(totals) / math.sqrt(3)
    lines = printed.strip().splitlines()
    assert lines[0] == (f"counting {run_dir.name}: 1 arm(s) x 3 repeat(s), complete, wall time "
                        f"{wall_time_text(manifest['wall_time_s'])}")
    assert re.split(r"\s{2,}", lines[1]) == ["arm", "metric", "value", "95 % CI", "n"]
    assert re.split(r"\s{2,}", lines[2]) == [
        "counting_agent", "total", f"{mean:.3f}", f"[{mean - half:.3f}, {mean + half:.3f}]", "3"]
    assert lines[3:] == [METHOD, "no published values for this experiment",
                         f"objective total:mean: {manifest['objective']['value']:.6g}",
                         f"results: {run_dir}", f"next: hebbrun-report {run_dir}"]
    assert manifest["objective"] == {"spec": "total:mean", "value": pytest.approx(mean)}
    log = (run_dir / "run.log").read_text()
    assert log.rstrip().endswith("summary\n" + printed.strip())


def test_binary_columns_are_the_contracts_bool_columns():
    """A 0/1 headline column is summarised as k of n because the contract types it bool."""
    from hebbrun.core.registry import load_all
    from hebbrun.protocols.base import PROTOCOLS

    load_all()
    assert PROTOCOLS["crash_count"].contract.binary == ("success",)
    assert PROTOCOLS["cartpole_solve"].contract.binary == ("solved",)
    assert PROTOCOLS["laps"].contract.binary == ()


@pytest.mark.parametrize("seconds, text", [(8.44, "8.4 s"), (185, "3 min 05 s"),
                                           (7620, "2 h 07 min")])
def test_wall_time_text(seconds, text):
    assert wall_time_text(seconds) == text


def test_a_censored_time_to_success_gets_its_kaplan_meier_median(tmp_path):
    """episodes_to_success is empty for a run that never succeeded: its mean is over the runs
    that did (hebbian: 4.5 over 4), so the table adds the Kaplan-Meier median over all 5, the
    failed run censored at the budget of 50 episodes (hebbian 3, 4, 5, 6, 50+: S falls to 0.4
    at 5 episodes, so the median is 5, not the 4.5 of the successes)."""
    from hebbrun.core.comparisons import km_median
    from hebbrun.protocols.crash_count import CrashCountProtocol

    run = crash_count_folder(tmp_path, [])
    manifest = json.loads((run / "manifest.json").read_text())
    manifest["contract"] = CrashCountProtocol.contract.to_manifest()
    (run / "manifest.json").write_text(json.dumps(manifest))
    lines = run_summary(run, HEADLINE, ("success",)).splitlines()
    rows = {tuple(re.split(r"\s{2,}", line)[:2]): re.split(r"\s{2,}", line)[2:]
            for line in lines[2:lines.index(METHOD)]}
    hebbian = km_median([3, 5, 4, 6, 50], [True, True, True, True, False])
    assert hebbian.median == 5.0
    assert rows[("hebbian", "episodes_to_success (KM median)")] == [
        "5.000", f"[{hebbian.low:.3f}, {'-' if hebbian.high is None else f'{hebbian.high:.3f}'}]",
        "5 (4)"]
    assert rows[("hebbian", "episodes_to_success")] == ["4.500", "[2.446, 6.554]", "4"]
    assert rows[("raahn", "episodes_to_success (KM median)")][0] == "3.000"
    assert rows[("global_reward", "episodes_to_success (KM median)")][0] == "14.000"
    assert ("(KM median): Kaplan-Meier median over all complete runs, a run without its event "
            "censored at its budget (episodes_to_success: protocol.max_episodes = 50)"
            ) in "\n".join(lines)
