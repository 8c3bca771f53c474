"""hebbrun-report end to end on the fixture results: files, index.md and index.html, bad
input (one line, exit 2, nothing written), --list, replay, and the runner of
``make reports`` (with a stand-in for the hebbrun subprocess)."""

from __future__ import annotations

import json
import re
import shutil
import sys
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

from hebbrun.report import make_reports
from hebbrun.report import replay as replay_module
from hebbrun.report.cli import main

FIXTURES = Path(__file__).parent / "fixtures" / "report"
RESULTS = FIXTURES / "results"
LAPS_RUN = RESULTS / "laps_original" / "20250101-000000-0000000a"


@pytest.fixture(scope="module")
def report(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("report")
    assert main([str(RESULTS), "--out", str(out)]) == 0
    return out


def test_report_writes_tables_figures_and_index(report):
    index = (report / "index.md").read_text()
    embedded = re.findall(r"!\[[^\]]*\]\((figures/[^)]+\.png)\)", index)
    assert len(embedded) == 13
    for png in embedded:
        assert (report / png).stat().st_size > 10_000
        assert (report / png).with_suffix(".svg").exists()
    for name in ("laps_original_summary", "crash_count_summary", "convergence_summary",
                 "cartpole_solve_summary", "ppo_angle_sweep_table5", "ppo_angle_sweep_table6"):
        for suffix in (".md", ".csv", ".tex"):
            assert (report / "tables" / f"{name}{suffix}").exists()
        assert f"tables/{name}.csv" in index
    # both complete crash_count runs (root seeds 0 and 1) are pooled; the one whose manifest
    # still says running (no process holds it: interrupted, hebbrun.engine.lock.run_status) is not
    assert "20250101-000000-0000000b" in index and "20250101-100000-0000001b" in index
    assert "20250102-000000-0000000c: status 'interrupted', not used" in index
    assert "| final_laps | global_reward | all | mean | 3 | 9.740 |" in index
    assert "Pooled 2 complete runs (root seeds 0, 1)" in index
    assert "Reduced scale, not comparable: 4 runs per arm" in index  # laps_original
    assert "0123456789" in index  # git commit from the manifest


class Links(HTMLParser):
    """Every img src and a href of a page, and whether the document parses as closed."""

    def __init__(self):
        super().__init__()
        self.targets: list[str] = []
        self.images: list[str] = []
        self.open: list[str] = []

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if tag == "img":
            self.images.append(attrs["src"])
        elif tag == "a":
            self.targets.append(attrs["href"])
        if tag not in ("img", "meta"):
            self.open.append(tag)

    def handle_endtag(self, tag):
        assert self.open and self.open[-1] == tag, (tag, self.open[-5:])
        self.open.pop()


def test_index_html_is_self_contained_and_every_target_exists(report):
    page = (report / "index.html").read_text()
    assert page.startswith("<!DOCTYPE html>") and "<style>" in page
    assert "<script" not in page and "http" not in page  # nothing fetched from anywhere
    parser = Links()
    parser.feed(page)
    parser.close()
    assert parser.open == []  # every element closed, in order
    markdown = (report / "index.md").read_text()
    assert parser.images == re.findall(r"!\[[^\]]*\]\((figures/[^)]+\.png)\)", markdown)
    assert len(parser.targets) > 20
    ids = set(re.findall(r' id="([^"]+)"', page))
    for target in [*parser.images, *parser.targets]:
        if target.startswith("#"):  # the contents: a section of this page
            assert target[1:] in ids, target
        elif target.endswith("/"):  # a run folder (absolute when outside the results tree)
            assert (report / target).is_dir() and (report / target / "runs.csv").is_file()
        else:  # a file of the report itself
            assert not target.startswith(("/", "file:")), target
            assert (report / target).is_file(), target
    # the same tables as the Markdown, with their notes
    assert page.count("<table>") == markdown.count("\n| ---") + markdown.count("\n|---")
    assert "Student t interval" in page and "Clopper-Pearson" in page


def test_report_is_deterministic(report, tmp_path):
    assert main([str(RESULTS / "crash_count"), "--out", str(tmp_path)]) == 0
    for name in ("crash_count_summary.md", "crash_count_summary.csv", "crash_count_summary.tex"):
        assert (tmp_path / "tables" / name).read_bytes() == (report / "tables" / name).read_bytes()
    svg = "figures/crash_count_fig5-3_final_laps.svg"
    assert (tmp_path / svg).read_bytes() == (report / svg).read_bytes()


def test_default_out_and_name(tmp_path):
    results = tmp_path / "results"
    shutil.copytree(RESULTS / "convergence", results / "convergence")
    assert main([str(results / "convergence")]) == 0
    assert (results / "reports" / "convergence" / "index.md").exists()
    assert (results / "reports" / "convergence" / "index.html").exists()


def run_copy(tmp_path: Path) -> Path:
    run = tmp_path / "results" / "laps_original" / LAPS_RUN.name
    shutil.copytree(LAPS_RUN, run)
    return run


def bad_input(argv: list[str], capsys, tmp_path: Path) -> str:
    """Run the CLI on bad input: exit 2, one line on stderr, nothing written."""
    out = tmp_path / "out"
    assert main([*argv, "--out", str(out)]) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("hebbrun-report: error: "), captured.err
    assert captured.out == "" and not out.exists()
    assert not (tmp_path / "results" / "reports").exists()
    return lines[0].removeprefix("hebbrun-report: error: ")


def test_missing_path_file_and_empty_folder(tmp_path, capsys):
    missing = tmp_path / "nowhere"
    assert bad_input([str(missing)], capsys, tmp_path) == f"{missing}: does not exist"
    afile = tmp_path / "runs.csv"
    afile.write_text("arm\n")
    assert bad_input([str(afile)], capsys, tmp_path) == (
        f"{afile}: is a file, not a run, experiment or results folder")
    empty = tmp_path / "results"
    empty.mkdir()
    assert bad_input([str(empty)], capsys, tmp_path).startswith(
        f"{empty}: no run folders in it")


@pytest.mark.parametrize(("damage", "problem"), [
    (lambda run: (run / "runs.csv").write_bytes(b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR"),
     "runs.csv: unreadable (binary data, not a CSV)"),
    (lambda run: (run / "runs.csv").write_text(""),
     "runs.csv: unreadable (empty file, no header row)"),
    (lambda run: (run / "episodes.csv").write_text(
        (run / "episodes.csv").read_text().replace("laps,", "lap_count,", 1)),
     "episodes.csv: missing columns laps"),
    (lambda run: (run / "episodes.csv").unlink(),
     "episodes.csv: missing (the run says it is complete)"),
    (lambda run: (run / "runs.csv").write_text('arm,repeat\n"hebbian,0\n'),
     "runs.csv: unreadable ("),
    (lambda run: (run / "manifest.json").write_text("{not json"),
     "manifest.json: unreadable ("),
    (lambda run: (run / "config.yaml").write_text("protocol: [unclosed"),
     "config.yaml: unreadable ("),
])
def test_unreadable_files_are_one_line(tmp_path, capsys, damage, problem):
    run = run_copy(tmp_path)
    damage(run)
    message = bad_input([str(tmp_path / "results")], capsys, tmp_path)
    assert message.startswith(f"{run / problem.split(':')[0]}:"), message
    assert problem in message, message


def test_folder_without_complete_runs(capsys, tmp_path):
    message = bad_input([str(FIXTURES / "partial")], capsys, tmp_path)
    assert message.endswith("no complete run to report (found 2 run folder(s): 1 interrupted, "
                            "1 failed)")


def test_empty_experiment_name_does_not_hide_the_others(tmp_path):
    results = tmp_path / "results"
    shutil.copytree(RESULTS / "laps_original", results / "laps_original")
    loose = results / "20250101-000000-000000ff"  # written with experiment_name=''
    shutil.copytree(RESULTS / "convergence" / "20250101-000000-0000000d", loose)
    manifest = json.loads((loose / "manifest.json").read_text())
    (loose / "manifest.json").write_text(json.dumps({**manifest, "experiment": ""}))
    assert main([str(results), "--out", str(tmp_path / "out")]) == 0
    index = (tmp_path / "out" / "index.md").read_text()
    assert "## laps_original" in index and "000000ff" in index
    assert "mean particular reward r_k" in index


def test_list_prints_an_index_of_the_runs(capsys, tmp_path):
    assert main(["--list", str(RESULTS), str(FIXTURES / "sweeps")]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].split() == ["experiment", "run", "id", "status", "root", "seed", "jobs",
                              "differs"]
    rows = {line.split()[1]: line.split() for line in out[1:]}
    assert rows["20250101-100000-0000001b"][:5] == ["crash_count", "20250101-100000-0000001b",
                                                    "complete", "1", "6/6"]
    assert rows["20250102-000000-0000000c"][2:5] == ["interrupted", "2", "0/6"]
    # the sweep's trials differ in two keys; the seed alone does not count
    tune = [line for line in out if line.startswith("tune_global_reward")]
    assert len(tune) == 4
    assert tune[0].endswith("arms.global_reward.agent.learning_rate=0.1, "
                            "arms.global_reward.modulation.horizon=5")
    assert not any("seed=" in line for line in out)
    assert not (RESULTS / "reports").exists()
    assert main(["--list", str(tmp_path / "none")]) == 2


def make_trajectory_run(tmp_path: Path) -> Path:
    run = tmp_path / "results" / "laps_original" / "20250101-000000-00000099"
    shutil.copytree(LAPS_RUN, run)
    angle = np.linspace(0, 2 * np.pi, 40)
    position = np.stack([2000 + 1500 * np.cos(angle), 1500 + 1100 * np.sin(angle)], axis=1)
    crashed = np.zeros(40, dtype=bool)
    crashed[10] = True
    (run / "artifacts").mkdir()
    np.savez(run / "artifacts" / "hebbian_r0.npz", position=position,
             heading=np.degrees(angle) + 90, crashed=crashed)
    return run


def test_replay_draws_trajectory_and_gif(tmp_path, capsys):
    run = make_trajectory_run(tmp_path)
    if replay_module.render_functions() is None:
        pytest.skip("hebbrun.envs.render not available in this checkout")
    assert main(["--replay", str(run), "--out", str(tmp_path / "replay")]) == 0
    written = capsys.readouterr().out
    assert "hebbian_r0_trajectory.png" in written and "hebbian_r0.gif" in written
    assert (tmp_path / "replay" / "hebbian_r0.gif").stat().st_size > 1000


def test_replay_titles_are_in_the_captions_unless_asked(tmp_path, capsys, monkeypatch):
    """As the report's figures: no title in the trajectory plot by default, its title is the
    caption in captions.md; --titles draws it into the image as well."""
    run = make_trajectory_run(tmp_path)
    if replay_module.render_functions() is None:
        pytest.skip("hebbrun.envs.render not available in this checkout")
    load_track, plot_trajectory, write_gif = replay_module.render_functions()
    drawn = []

    def plot(*args, **kwargs):
        figure = plot_trajectory(*args, **kwargs)
        drawn.append(figure.axes[0].get_title())
        return figure

    monkeypatch.setattr(replay_module, "render_functions",
                        lambda: (load_track, plot, write_gif))
    title = "laps_original hebbian_r0: trajectory on raahn"
    for flags, out in (([], "plain"), (["--titles"], "titled")):
        assert main(["--replay", str(run), "--out", str(tmp_path / out), *flags]) == 0
        captions = (tmp_path / out / "captions.md").read_text()
        assert f"![{title}](hebbian_r0_trajectory.png)" in captions
        assert f"![{title}: replay](hebbian_r0.gif)" in captions
    assert drawn == ["", title]
    capsys.readouterr()


def test_replay_without_render_functions_says_so(tmp_path, capsys, monkeypatch):
    run = make_trajectory_run(tmp_path)
    monkeypatch.setattr(replay_module, "render_functions", lambda: None)
    assert main(["--replay", str(run)]) == 0
    assert replay_module.RENDER_UNAVAILABLE in capsys.readouterr().out
    empty = tmp_path / "results" / "laps_original" / LAPS_RUN.name
    shutil.copytree(LAPS_RUN, empty)
    assert main(["--replay", str(empty)]) == 0
    assert "no <arm>_r<repeat>.npz" in capsys.readouterr().out
    assert main(["--replay", str(tmp_path / "missing")]) == 2


SUITE = """suite: demo
title: Demo suite
experiments:
  - name: laps_original
    protocol: laps
    scales: {smoke: ["repeats=2"]}
    published_scale: {runs: 4, config: {protocol.ticks: 10000}}
    published:
      - {metric: laps, arms: [hebbian], statistic: mean, value: 9.2, source: "MSc 2-2-4"}
  - name: train_eval
    protocol: train_eval
    scales: {full: []}
"""


def test_make_reports_runs_missing_experiments_then_renders(tmp_path, monkeypatch):
    (tmp_path / "suites").mkdir()
    (tmp_path / "suites" / "demo.yaml").write_text(SUITE)
    results = tmp_path / "results"
    calls = []
    real_command = make_reports.run_command

    def stand_in(spec, scale, results_dir, seed):
        # what `hebbrun experiment=... experiment_name=<name>_<scale> seed=<seed>` leaves
        target = Path(results_dir) / f"{spec.name}_{scale}" / f"20250101-000000-0000004{seed}"
        calls.append(real_command(spec, scale, results_dir, seed))
        return [sys.executable, "-c",
                f"import json, shutil; shutil.copytree({str(LAPS_RUN)!r}, {str(target)!r}); "
                f"m = json.load(open({str(target / 'manifest.json')!r})); m['root_seed'] = {seed}; "
                f"json.dump(m, open({str(target / 'manifest.json')!r}, 'w'))"]

    monkeypatch.setattr(make_reports, "run_command", stand_in)
    argv = ["--scale", "smoke", "--results", str(results), "--suites-dir", str(tmp_path / "suites")]
    assert make_reports.main(argv) == 0
    assert calls[0][1:4] == ["-m", "hebbrun.engine.cli", "experiment=laps_original"]
    assert "repeats=2" in calls[0] and "experiment_name=laps_original_smoke" in calls[0]
    assert [c for c in calls[0] if c.startswith("seed=")] == ["seed=0"]
    index = (results / "reports" / "demo_smoke" / "index.md").read_text()
    assert "| laps | hebbian | 0 | mean | 4 | 9.250 |" in index
    assert "| 9.20 | 0.050 | MSc 2-2-4 |" in index  # at this suite's published scale
    assert "experiment `train_eval_smoke`: no results" in index
    assert "no scale 'smoke'" in index
    assert (results / "reports" / "demo_smoke" / "index.html").exists()
    # second pass: the complete run is found, nothing is run again
    calls.clear()
    assert make_reports.main(argv) == 0
    assert calls == []


def test_make_reports_runs_every_root_seed_of_the_scale(tmp_path, monkeypatch):
    (tmp_path / "suites").mkdir()
    (tmp_path / "suites" / "demo.yaml").write_text(
        SUITE.replace("    scales: {smoke:", "    seeds: {smoke: [0, 3]}\n    scales: {smoke:", 1))
    calls = []

    def stand_in(spec, scale, results_dir, seed):
        calls.append(seed)
        target = Path(results_dir) / f"{spec.name}_{scale}" / f"20250101-000000-0000004{seed}"
        return [sys.executable, "-c",
                f"import json, shutil; shutil.copytree({str(LAPS_RUN)!r}, {str(target)!r}); "
                f"m = json.load(open({str(target / 'manifest.json')!r})); m['root_seed'] = {seed}; "
                f"json.dump(m, open({str(target / 'manifest.json')!r}, 'w'))"]

    monkeypatch.setattr(make_reports, "run_command", stand_in)
    argv = ["--scale", "smoke", "--results", str(tmp_path / "results"), "--suites-dir",
            str(tmp_path / "suites")]
    assert make_reports.main(argv) == 0
    assert calls == [0, 3]
    calls.clear()
    assert make_reports.main(argv) == 0 and calls == []  # both seeds found complete


def test_make_reports_lists_an_unreadable_experiment_and_goes_on(tmp_path):
    (tmp_path / "suites").mkdir()
    (tmp_path / "suites" / "demo.yaml").write_text(SUITE)
    results = tmp_path / "results"
    run = results / "laps_original_smoke" / LAPS_RUN.name
    shutil.copytree(LAPS_RUN, run)
    (run / "runs.csv").write_text("")
    argv = ["--scale", "smoke", "--results", str(results), "--suites-dir",
            str(tmp_path / "suites"), "--no-run"]
    assert make_reports.main(argv) == 0
    index = (results / "reports" / "demo_smoke" / "index.md").read_text()
    assert f"{run / 'runs.csv'}: unreadable (empty file, no header row)" in index
    assert "No results to report." in index
