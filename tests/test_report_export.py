"""``hebbrun-report <runs> --export parquet``: the complete runs' CSVs as typed Parquet
files that read back equal to the CSVs, with the run columns and the runs' metadata; bad
input ends in one line, exit 2, nothing written."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pandas as pd
import pytest

from hebbrun.report import cli
from hebbrun.report.cli import main

RESULTS = Path(__file__).parent / "fixtures" / "report" / "results"
CRASH = RESULTS / "crash_count"
NO_PYARROW = "--export parquet needs pyarrow (the [parquet] extra), not installed here"


@pytest.fixture
def pq():
    """pyarrow.parquet; the test is skipped where pyarrow is not installed."""
    return pytest.importorskip("pyarrow.parquet", reason=NO_PYARROW)


def test_export_writes_typed_parquet_equal_to_the_csvs(tmp_path, capsys, pq):
    out = tmp_path / "export"
    assert main([str(CRASH), "--export", "parquet", "--out", str(out)]) == 0
    files = capsys.readouterr().out.split()
    assert files == [str(out / "crash_count" / f"{t}.parquet")
                     for t in ("episodes", "runs", "timings")]
    episodes = pd.read_parquet(out / "crash_count" / "episodes.parquet")
    # the two complete runs stacked (the interrupted one is not exported)
    csvs = [pd.read_csv(CRASH / run / "episodes.csv")
            for run in ("20250101-000000-0000000b", "20250101-100000-0000001b")]
    assert len(episodes) == sum(len(c) for c in csvs)
    assert list(episodes.columns[:4]) == ["experiment", "run_id", "root_seed", "protocol"]
    assert list(episodes.columns[4:]) == list(csvs[0].columns)
    assert set(episodes["run_id"]) == {"20250101-000000-0000000b", "20250101-100000-0000001b"}
    assert episodes["root_seed"].tolist() == [0] * len(csvs[0]) + [1] * len(csvs[1])
    # types from the contract: counts as integers, the success flag as boolean
    assert str(episodes["crashes"].dtype) == "Int64" and str(episodes["ticks"].dtype) == "Int64"
    assert str(episodes["success"].dtype) == "boolean"
    assert str(episodes["laps"].dtype) == "float64" and str(episodes["arm"].dtype) == "string"
    first = episodes[episodes["run_id"] == "20250101-000000-0000000b"].reset_index(drop=True)
    assert first["crashes"].astype(int).tolist() == csvs[0]["crashes"].tolist()
    assert first["success"].astype(bool).tolist() == csvs[0]["success"].astype(bool).tolist()
    assert first["laps"].tolist() == pytest.approx(csvs[0]["laps"].tolist())
    runs = pd.read_parquet(out / "crash_count" / "runs.parquet")
    assert runs["final_laps"].isna().sum() == sum(
        pd.read_csv(CRASH / r / "runs.csv")["final_laps"].isna().sum()
        for r in ("20250101-000000-0000000b", "20250101-100000-0000001b"))
    meta = json.loads(pq.read_schema(out / "crash_count" / "runs.parquet").metadata[b"hebbrun"])
    assert meta["experiment"] == "crash_count" and meta["table"] == "runs"
    assert [r["run_id"] for r in meta["runs"]] == ["20250101-000000-0000000b",
                                                   "20250101-100000-0000001b"]
    assert meta["runs"][0]["git_commit"] == "0123456789abcdef"
    assert meta["runs"][0]["contract"]["runs"]["total_crashes"] == "int"
    index = (out / "index.md").read_text()
    assert "| [crash_count/episodes.parquet](crash_count/episodes.parquet) |" in index
    # a second export replaces the folder whole
    assert main([str(RESULTS / "laps_original"), "--export", "parquet", "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["index.md", "laps_original"]


def test_export_needs_pyarrow(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(cli, "parquet_available", lambda: False)
    out = tmp_path / "export"
    assert main([str(CRASH), "--export", "parquet", "--out", str(out)]) == 2
    assert capsys.readouterr().err == (
        "hebbrun-report: error: --export parquet: needs pyarrow, which is not installed "
        "(pip install 'hebbrun[parquet]' (pyarrow))\n")
    assert not out.exists()


def test_export_refuses_an_out_inside_a_run(tmp_path, capsys, pq):
    results = tmp_path / "results"
    shutil.copytree(CRASH, results / "crash_count")
    run = results / "crash_count" / "20250101-000000-0000000b"
    before = sorted(p.name for p in run.iterdir())
    assert main([str(run), "--export", "parquet", "--out", str(run / "x")]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"hebbrun-report: error: {run / 'x'}: is inside the run folder ")
    assert err.count("\n") == 1
    assert sorted(p.name for p in run.iterdir()) == before


def test_export_format_is_checked(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main([str(CRASH), "--export", "feather"])
    assert exit_info.value.code == 2
    assert "argument --export: invalid choice: 'feather'" in capsys.readouterr().err


def test_default_export_folder(tmp_path, capsys, pq):
    results = tmp_path / "results"
    shutil.copytree(RESULTS / "laps_original", results / "laps_original")
    assert main([str(results / "laps_original"), "--export", "parquet"]) == 0
    assert (results / "exports" / "laps_original" / "laps_original" / "runs.parquet").is_file()
