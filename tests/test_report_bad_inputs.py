"""Bad input through the real ``hebbrun-report`` command and ``hebbrun.load``: one line, exit
code 2, nothing created; and reports that are replaced whole.

The CSVs of a run are checked against what the run wrote (the sha256 its manifest records,
the CSV rebuilt from its checksummed parts to name the first difference): a hand-edited
CSV is refused naming the file, or with ``--allow-edited`` reported marked "edited". A
report is written beside ``--out`` and swapped in (hebbrun.report.output): a report killed
mid-way leaves the previous one, stale tables of a previous report do not survive, two
reports into one folder do not interleave, and ``--out`` is never a file or inside a run.
"""

from __future__ import annotations

import fcntl
import json
import shutil
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

import hebbrun
from hebbrun.report import build
from hebbrun.report.cli import main
from hebbrun.report.load import ReportInputError

ROOT = Path(__file__).resolve().parent.parent
PLUGIN_CONF = ROOT / "tests" / "plugins" / "conf"
FIXTURES = ROOT / "tests" / "fixtures" / "report" / "results"
COUNTING = ["protocol=counting", "env=counting_env", "agent=counting_agent",
            "modulation=counting_modulation", "+arms.a.agent.rate=0.25",
            "+arms.b.agent.rate=0.75", "repeats=2"]
HINT = ("(to report it marked 'edited': hebbrun-report --allow-edited, "
        "hebbrun.load(..., allow_edited=True))")


@pytest.fixture(scope="module")
def counting_run(tmp_path_factory) -> Path:
    """A real run of the counting protocol: arms a and b, 2 repeats each (4 jobs)."""
    cwd = tmp_path_factory.mktemp("counting")
    return hebbrun.run(None, COUNTING, config_dir=PLUGIN_CONF, cwd=cwd)


def listing(folder: Path) -> list[str]:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


def lines_of(run: Path, name: str) -> list[str]:
    return (run / name).read_text().splitlines()


def write_lines(run: Path, name: str, lines: list[str]) -> None:
    (run / name).write_text("\n".join(lines) + "\n")


def drop_row(run: Path) -> None:
    write_lines(run, "runs.csv", lines_of(run, "runs.csv")[:-1])


def repeat_row(run: Path) -> None:
    lines = lines_of(run, "runs.csv")
    write_lines(run, "runs.csv", [*lines, lines[1], lines[2]])


def swap_header(run: Path) -> None:
    lines = lines_of(run, "runs.csv")
    lines[0] = "arm,repeat,status,seed,total"
    write_lines(run, "runs.csv", lines)


def set_cell(value: str) -> Callable[[Path], None]:
    def edit(run: Path) -> None:
        lines = lines_of(run, "runs.csv")
        cells = lines[1].split(",")
        cells[-1] = value
        lines[1] = ",".join(cells)
        write_lines(run, "runs.csv", lines)
    return edit


def rename_arm(run: Path) -> None:
    write_lines(run, "runs.csv", [line.replace("b,", "phantom,", 1) if line.startswith("b,")
                                  else line for line in lines_of(run, "runs.csv")])


def edit_without_parts(run: Path) -> None:
    shutil.rmtree(run / ".parts")
    set_cell("0.5")(run)


def old_manifest_repeated_row(run: Path) -> None:
    manifest = json.loads((run / "manifest.json").read_text())
    del manifest["csvs"]  # as written before the runner recorded the CSVs' sha256
    (run / "manifest.json").write_text(json.dumps(manifest))
    repeat_row(run)


def total(run: Path, row: int) -> str:
    return lines_of(run, "runs.csv")[row].split(",")[-1]


# (id, edit, expected message after "hebbrun-report: error: {run}/"; {total} is the first
# row's total as the run wrote it)
CASES = [
    ("row-removed", drop_row,
     f"runs.csv: not the CSV the run wrote: 3 rows, the run wrote 4 (no row of arm 'b' "
     f"repeat 1) {HINT}"),
    ("row-repeated", repeat_row,
     f"runs.csv: not the CSV the run wrote: 6 rows, the run wrote 4 (the row of arm 'a' "
     f"repeat 0 appears 2 times) {HINT}"),
    ("header-swapped", swap_header,
     f"runs.csv: not the CSV the run wrote: columns seed and status swapped in the header "
     f"{HINT}"),
    ("value-changed", set_cell("0.5"),
     f"runs.csv: not the CSV the run wrote: row 1, column total: '0.5', the run wrote "
     f"'{{total}}' {HINT}"),
    ("not-a-number", set_cell("abc"),
     "runs.csv: column total, row 1: 'abc' is not a number (the contract's type float)"),
    ("infinite", set_cell("inf"), "runs.csv: column total, row 1: 'inf' is not a finite number"),
    ("arm-renamed", rename_arm,
     f"runs.csv: not the CSV the run wrote: arm 'phantom' is not an arm of the run (a, b) "
     f"{HINT}"),
    ("edited-without-parts", edit_without_parts,
     "runs.csv: not the CSV the run wrote: sha256 ..."),
    ("old-manifest-row-repeated", old_manifest_repeated_row,
     "runs.csv: not the CSV the run wrote: 6 rows, the run has 4 jobs (the row of arm 'a' "
     f"repeat 0 appears 2 times) {HINT}"),
]


@pytest.mark.parametrize("case_id, edit, expected", CASES, ids=[c[0] for c in CASES])
def test_an_edited_csv_is_refused_in_one_line(counting_run, tmp_path, capsys, case_id, edit,
                                              expected):
    run = tmp_path / "run"
    shutil.copytree(counting_run, run)
    written = total(run, 1)
    edit(run)
    before = listing(tmp_path)
    assert main([str(run), "--out", str(tmp_path / "out")]) == 2
    line = capsys.readouterr().err.splitlines()
    expected = f"hebbrun-report: error: {run}/" + expected.format(total=written)
    assert len(line) == 1
    if expected.endswith("..."):
        assert line[0].startswith(expected[:-3]), line[0]
    else:
        assert line[0] == expected
    with pytest.raises(ReportInputError) as refused:
        hebbrun.load(run)
    assert f"hebbrun-report: error: {refused.value}" == line[0]
    assert listing(tmp_path) == before


def test_the_genuine_run_is_read_as_it_is(counting_run, tmp_path):
    manifest = json.loads((counting_run / "manifest.json").read_text())
    assert set(manifest["csvs"]) == {"episodes.csv", "runs.csv", "timings.csv"}
    assert main([str(counting_run), "--out", str(tmp_path / "out")]) == 0
    assert "(edited)" not in (tmp_path / "out" / "index.md").read_text()
    assert len(hebbrun.load(counting_run)) == 4


def test_allow_edited_reports_the_run_marked_edited(counting_run, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(counting_run, run)
    drop_row(run)
    out = tmp_path / "out"
    assert main([str(run), "--out", str(out), "--allow-edited"]) == 0
    index = (out / "index.md").read_text()
    assert "| complete (edited) |" in index
    note = (f"EDITED: built from CSVs that are not the ones the runs wrote: {run.name}: "
            "runs.csv: 3 rows, the run wrote 4 (no row of arm 'b' repeat 1)")
    assert note in index
    tables = sorted((out / "tables").glob("*.md"))
    assert tables and all(note in t.read_text() and "(edited)" in t.read_text()
                          for t in tables)
    frame = hebbrun.load(run, allow_edited=True)
    assert len(frame) == 3 and frame["edited"].all()
    assert not hebbrun.load(counting_run, allow_edited=True)["edited"].any()


def test_allow_edited_still_refuses_what_no_report_can_use(counting_run, tmp_path, capsys):
    run = tmp_path / "run"
    shutil.copytree(counting_run, run)
    set_cell("inf")(run)
    assert main([str(run), "--out", str(tmp_path / "out"), "--allow-edited"]) == 2
    assert capsys.readouterr().err == (f"hebbrun-report: error: {run}/runs.csv: column total, "
                                       "row 1: 'inf' is not a finite number\n")
    assert not (tmp_path / "out").exists()


# --------------------------------------------------------------------------- --out


def a_file(out: Path) -> None:
    out.write_text("mine\n")


def a_folder_of_mine(out: Path) -> None:
    out.mkdir()
    (out / "notes.txt").write_text("mine\n")


OUT_CASES = [
    ("out-is-a-file", "afile", a_file, "{out}: is a file, not a report folder (--out names a "
                                       "folder)"),
    ("out-holds-no-report", "mine", a_folder_of_mine,
     "{out}: is a folder that holds no report (no index.md); a report replaces its folder "
     "whole, so choose a new or empty one"),
]


@pytest.mark.parametrize("case_id, name, setup, expected", OUT_CASES,
                         ids=[c[0] for c in OUT_CASES])
def test_an_out_that_may_not_be_replaced_is_refused(counting_run, tmp_path, capsys, case_id,
                                                    name, setup, expected):
    out = tmp_path / name
    setup(out)
    before = {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()}
    assert main([str(counting_run), "--out", str(out)]) == 2
    assert capsys.readouterr().err == f"hebbrun-report: error: {expected.format(out=out)}\n"
    assert {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()} == before


def test_an_out_inside_a_run_folder_is_refused(counting_run, tmp_path, capsys):
    run = tmp_path / "run"
    shutil.copytree(counting_run, run)
    before = listing(run)
    for out, flags in ((run / "report", []), (run / "artifacts" / "replay", ["--replay"])):
        args = ["--replay", str(run), "--out", str(out)] if flags else \
            [str(run), "--out", str(out)]
        assert main(args) == 2
        assert capsys.readouterr().err == (
            f"hebbrun-report: error: {out}: is inside the run folder {run}: a finished run is "
            "never written to (choose --out outside it)\n")
    assert listing(run) == before


def test_a_second_report_into_the_same_out_fails_at_once(counting_run, tmp_path, capsys):
    out = tmp_path / "out"
    with open(tmp_path / ".out.lock", "w") as held:  # what a running report holds
        fcntl.flock(held, fcntl.LOCK_EX)
        held.write("4242\n")
        held.flush()
        assert main([str(counting_run), "--out", str(out)]) == 2
    assert capsys.readouterr().err == (f"hebbrun-report: error: {out}: another hebbrun-report "
                                       "is writing it (pid 4242); wait for it to end\n")
    assert sorted(p.name for p in tmp_path.iterdir()) == [".out.lock"]


def test_a_report_of_another_protocol_replaces_the_old_one_whole(counting_run, tmp_path):
    out = tmp_path / "out"
    assert main([str(counting_run), "--out", str(out)]) == 0
    assert (out / "tables" / "counting_summary.csv").is_file()
    assert main([str(FIXTURES / "crash_count"), "--out", str(out)]) == 0
    names = [p.name for p in (out / "tables").iterdir()] + \
        [p.name for p in (out / "figures").iterdir()]
    assert names and not [name for name in names if name.startswith("counting")]
    assert "counting" not in (out / "index.md").read_text()
    assert sorted(p.name for p in tmp_path.iterdir()) == [".out.lock", "out"]


def test_a_report_killed_midway_leaves_the_previous_report(counting_run, tmp_path,
                                                            monkeypatch):
    out = tmp_path / "out"
    assert main([str(counting_run), "--out", str(out)]) == 0
    before = {str(p.relative_to(out)): p.read_bytes() for p in out.rglob("*") if p.is_file()}

    def killed(*args, **kwargs):  # after the tables and figures, before the index
        raise KeyboardInterrupt

    monkeypatch.setattr(build, "write_index", killed)
    with pytest.raises(KeyboardInterrupt):
        main([str(FIXTURES / "crash_count"), "--out", str(out)])
    after = {str(p.relative_to(out)): p.read_bytes() for p in out.rglob("*") if p.is_file()}
    assert after == before
    assert sorted(p.name for p in tmp_path.iterdir()) == [".out.lock", "out"]


# --------------------------------------------------------------------------- --replay


@pytest.mark.parametrize("content, problem", [
    (b"garbage", "unreadable (not an .npz of arrays: no zip archive)"),
    (None, "not a trajectory: position (3,), heading (3,), crashed (3,) (expected (T, 2), "
           "(T,), (T,))"),
])
def test_a_garbage_replay_artifact_is_one_line(counting_run, tmp_path, capsys, content,
                                               problem):
    run = tmp_path / "run"
    shutil.copytree(counting_run, run)
    (run / "artifacts").mkdir(exist_ok=True)
    artifact = run / "artifacts" / "a_r0.npz"
    if content is None:
        np.savez(artifact, position=np.zeros(3), heading=np.zeros(3), crashed=np.zeros(3))
    else:
        artifact.write_bytes(content)
    config = (run / "config.yaml").read_text()
    (run / "config.yaml").write_text(config.replace("name: counting_env",
                                                    "name: counting_env\n  track: raahn", 1))
    before = listing(tmp_path)
    assert main(["--replay", str(run), "--out", str(tmp_path / "out")]) == 2
    assert capsys.readouterr().err == f"hebbrun-report: error: {artifact}: {problem}\n"
    assert listing(tmp_path) == before
