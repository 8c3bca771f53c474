"""Every protocol is reported from its contract: the run records the contract in its
manifest, ``hebbrun-report`` and ``hebbrun.load`` read it from there (or from the registered
protocol for run folders written before), a protocol without report code gets the generic
section, and a plugin's own table builder (one file) shows its table."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

import hebbrun
from hebbrun.protocols.base import ReportContract, ShareRule, columns
from hebbrun.protocols.evaluate import EvaluateProtocol
from hebbrun.report.cli import main

ROOT = Path(__file__).resolve().parent.parent
PLUGIN_CONF = ROOT / "tests" / "plugins" / "conf"
FIXTURES = ROOT / "tests" / "fixtures" / "report" / "results"
COUNTING = ["protocol=counting", "env=counting_env", "agent=counting_agent",
            "modulation=counting_modulation"]


@pytest.fixture(scope="module")
def counting_run(tmp_path_factory) -> Path:
    """A real run of the test plugin's counting protocol (no report code of its own)."""
    cwd = tmp_path_factory.mktemp("counting")
    return hebbrun.run(None, [*COUNTING, "repeats=3"], config_dir=PLUGIN_CONF, cwd=cwd)


def test_the_manifest_records_the_contract(counting_run):
    manifest = json.loads((counting_run / "manifest.json").read_text())
    assert manifest["protocol"] == "counting"
    assert manifest["contract"] == {
        "episodes": {"value": "float", "flag": "bool"}, "runs": {"total": "float"},
        "tables": {}, "headline": ["total"], "binary": [], "objective": "total:mean",
        "rules": [], "ranges": {}, "censored": {}}
    header = (counting_run / "episodes.csv").read_text().splitlines()[0]
    assert header == "arm,repeat,episode,value,flag"


def test_a_protocol_without_report_code_gets_the_generic_section(counting_run, tmp_path):
    out = tmp_path / "report"
    assert main([str(counting_run), "--out", str(out)]) == 0
    table = pd.read_csv(out / "tables" / "counting_summary.csv")
    totals = pd.read_csv(counting_run / "runs.csv")["total"]
    assert table["metric"].tolist() == ["total"] and table["arm"].tolist() == ["counting_agent"]
    assert table["n"].tolist() == [3]
    assert table["value"].iloc[0] == pytest.approx(totals.mean())
    index = (out / "index.md").read_text()
    assert "counting: total per run (protocol counting" in index
    assert "t interval" in index
    assert "figures/counting_episode_curves.png" in index  # value per episode (flag is 0/1)
    assert (out / "figures" / "counting_episode_curves.svg").is_file()


def test_a_plugin_run_beside_a_crash_count_run_reports_both(counting_run, tmp_path):
    results = tmp_path / "results"
    shutil.copytree(FIXTURES / "crash_count", results / "crash_count")
    shutil.copytree(counting_run, results / "counting" / counting_run.name)
    out = tmp_path / "report"
    assert main([str(results), "--out", str(out)]) == 0
    assert (out / "tables" / "crash_count_summary.md").is_file()
    assert (out / "tables" / "counting_summary.md").is_file()
    runs = hebbrun.load(results)
    assert set(runs["experiment"]) == {"crash_count", "counting"}
    assert runs.loc[runs["experiment"] == "counting", "total"].notna().all()
    assert runs.loc[runs["experiment"] == "crash_count", "final_laps"].notna().any()


def evaluate_folder(root: Path) -> Path:
    """An evaluate run folder as written before the runner recorded contracts (no contract in
    its manifest): the report takes the registered protocol's."""
    run = root / "versus_generalise" / "20250101-000000-00000099"
    run.mkdir(parents=True)
    (run / "config.yaml").write_text("experiment_name: versus_generalise\nseed: 0\n"
                                     "protocol: {name: evaluate, ticks: 1000}\n"
                                     "agent: {name: hebbian}\nmodulation: {name: none}\n"
                                     "env: {name: car_track, track: oval}\n")
    (run / "manifest.json").write_text(json.dumps({"experiment": "versus_generalise",
                                                   "status": "complete", "root_seed": 0}))
    contract = EvaluateProtocol.contract
    metrics = {"steps": 1000, "laps": 1.5, "crashes": 2, "blocked_ticks": 0, "episodes": "",
               "balanced_share": "", "mean_return": ""}
    pd.DataFrame([{"arm": "hebbian@oval", "repeat": 0, "episode": 0, **metrics}],
                 columns=contract.columns("episodes")).to_csv(run / "episodes.csv", index=False)
    pd.DataFrame([{"arm": "hebbian@oval", "repeat": 0, "seed": "0:0", "status": "complete",
                   "place": "oval", "trained_arm": "hebbian", "trained_repeat": 0,
                   "trained_root_seed": 0,
                   "agent": "hebbian", "trained_env": "raahn", "env": "oval", **metrics}],
                 columns=contract.columns("runs")).to_csv(run / "runs.csv", index=False)
    return run


def test_hebbrun_load_works_in_a_fresh_process(counting_run, tmp_path):
    """No report module needs importing first: an evaluate run (contract of the registered
    protocol) and a plugin's run whose plugin is not loaded (contract from its manifest)."""
    evaluate = evaluate_folder(tmp_path)
    code = ("import sys, hebbrun\n"
            "runs = hebbrun.load(sys.argv[1])\n"
            "print(runs['laps'].tolist(), runs['env'].tolist())\n"
            "print(hebbrun.load(sys.argv[2])['total'].notna().sum())\n")
    env = {**os.environ, "HEBBRUN_PLUGINS": ""}  # the counting plugin is not loaded
    done = subprocess.run([sys.executable, "-c", code, str(evaluate), str(counting_run)],
                          capture_output=True, text=True, env=env, timeout=300)
    assert done.returncode == 0, done.stderr
    assert done.stdout.splitlines() == ["[1.5] ['oval']", "3"]


def test_an_unknown_protocol_without_a_recorded_contract_is_one_line(tmp_path, capsys):
    run = evaluate_folder(tmp_path)
    (run / "config.yaml").write_text("protocol: {name: nowhere}\n")
    assert main([str(run), "--out", str(tmp_path / "out")]) == 2
    error = capsys.readouterr().err.strip()
    assert error == (f"hebbrun-report: error: {run / 'manifest.json'}: protocol 'nowhere' has "
                     "no contract: the manifest records none and no registered protocol has "
                     "that name (a plugin's protocol: set HEBBRUN_PLUGINS)")
    assert not (tmp_path / "out").exists()


def test_a_value_of_the_wrong_type_names_file_column_and_row(counting_run, tmp_path, capsys):
    run = tmp_path / counting_run.name
    shutil.copytree(counting_run, run)
    lines = (run / "episodes.csv").read_text().splitlines()
    cells = lines[2].split(",")
    cells[-1] = "2"  # flag is bool: 0 or 1
    lines[2] = ",".join(cells)
    (run / "episodes.csv").write_text("\n".join(lines) + "\n")
    assert main([str(run), "--out", str(tmp_path / "out")]) == 2
    assert capsys.readouterr().err.strip() == (
        f"hebbrun-report: error: {run / 'episodes.csv'}: column flag, row 2: '2' is not 0 or 1 "
        "(the contract's type bool)")


def test_a_plugin_protocol_with_its_own_table_in_one_module(tmp_path):
    """plugins/tally_protocol.py + conf/protocol/tally.yaml: run it and report it through the
    commands, the way a user adds a protocol (HEBBRUN_PLUGINS)."""
    env = {**os.environ, "HEBBRUN_PLUGINS": "plugins.counting_protocol,plugins.tally_protocol"}
    run = subprocess.run(
        [sys.executable, "-m", "hebbrun.engine.cli", "-cd", str(PLUGIN_CONF), "protocol=tally",
         "env=counting_env", "agent=counting_agent", "modulation=counting_modulation",
         "repeats=4", f"runner.results_dir={tmp_path / 'results'}", "runner.progress=false"],
        capture_output=True, text=True, env=env, cwd=tmp_path, timeout=300)
    assert run.returncode == 0, run.stderr
    (run_dir,) = (tmp_path / "results" / "tally").iterdir()
    report = subprocess.run(
        [sys.executable, "-m", "hebbrun.report.cli", str(run_dir), "--out",
         str(tmp_path / "report")], capture_output=True, text=True, env=env, timeout=300)
    assert report.returncode == 0, report.stderr
    index = (tmp_path / "report" / "index.md").read_text()
    assert "**tally: mean heads per episode**" in index  # the plugin's own table
    per_episode = pd.read_csv(tmp_path / "report" / "tables" / "tally_heads_per_episode.csv")
    episodes = pd.read_csv(run_dir / "episodes.csv")
    assert per_episode["heads"].tolist() == pytest.approx(
        episodes.groupby("episode")["heads"].mean().tolist())
    summary = pd.read_csv(tmp_path / "report" / "tables" / "tally_summary.csv")
    share = summary[summary["metric"] == "all_majority"]
    majority = pd.read_csv(run_dir / "runs.csv")["all_majority"]
    assert share["statistic"].tolist() == ["share"]  # a bool column: k of n, Clopper-Pearson
    assert share["share"].iloc[0].startswith(f"{int(majority.sum())} of 4 ")
    assert "Failed: an episode without a majority of heads." in index  # the contract's rule
    assert "figures/tally_episode_curves.png" in index  # the figures stay generic


def test_a_contract_reads_back_from_its_manifest_form():
    contract = ReportContract(
        episodes=columns("ticks", "laps", ticks=int), runs=columns("laps", "ok", ok=bool),
        tables={"extra": columns("x")}, headline=("laps", "ok"), objective="laps:mean",
        rules=(ShareRule.stuck_below("laps", "stuck_laps", "fewer than {threshold:g}"),))
    data = json.loads(json.dumps(contract.to_manifest()))
    assert ReportContract.from_manifest(data) == contract
    assert data["binary"] == ["ok"] and contract.columns("extra") == ("arm", "repeat", "x")
    with pytest.raises(ValueError, match=r"contract.runs.ok: type 'boolean'"):
        ReportContract.from_manifest({**data, "runs": {"ok": "boolean"}})
    with pytest.raises(TypeError, match="missing not runs.csv columns"):
        ReportContract(runs=columns("laps"), headline=("missing",))


def test_a_censored_column_round_trips_through_the_manifest_and_is_checked():
    from hebbrun.protocols.base import ReportContract, columns
    from hebbrun.protocols.crash_count import CrashCountProtocol

    contract = CrashCountProtocol.contract
    again = ReportContract.from_manifest(json.loads(json.dumps(contract.to_manifest())))
    assert again.censored == {"episodes_to_success": ("success", "protocol.max_episodes")}
    with pytest.raises(ValueError, match=r"^contract.censored.episodes_to_success: not "):
        ReportContract.from_manifest({**contract.to_manifest(),
                                      "censored": {"episodes_to_success": "success"}})
    with pytest.raises(TypeError, match="censored.days: needs a runs.csv column and a bool"):
        ReportContract(runs=columns("days", "done", days=int), censored={"days": ("done", "x")})
