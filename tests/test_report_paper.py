"""Paper-ready output without a TeX installation or a browser: the LaTeX writer (escaped,
ASCII, labels without underscores, upright / landscape / split by width), figure titles
(wrapped, out of the image by default, in the caption), plain log axes, the BSc legend,
the versus report's tick counts from the protocols' configs, rounded sample labels, and
the index's table of contents and run links."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from test_report_versus import CRASH_EPISODES, CRASH_RUNS, LAPS_EPISODES, sample

from hebbrun.protocols.reports import car
from hebbrun.protocols.reports.angle_sweep import ppo_checkpoint_comparison
from hebbrun.report import latex
from hebbrun.report.build import save_figure
from hebbrun.report.cli import main
from hebbrun.report.configs import label_digits, short_value
from hebbrun.report.document import slug
from hebbrun.report.figures import (
    PlainLogFormatter,
    figure_title,
    new_figure,
    plain_number,
    take_titles,
)
from hebbrun.report.section import FigureEntry
from hebbrun.report.tables import Column, Table, to_latex

RESULTS = Path(__file__).parent / "fixtures" / "report" / "results"


# --------------------------------------------------------------------------- LaTeX

def test_latex_escape_is_ascii_and_escapes_specials():
    assert latex.escape("a_b & 10% #1 $x {y} ~ ^") == (
        r"a\_b \& 10\% \#1 \$x \{y\} \textasciitilde{} \textasciicircum{}")
    assert latex.escape("mean \u00b1 t(0.975, n \u2212 1) \u00b7 SD / \u221an") == (
        r"mean \ensuremath{\pm} t(0.975, n - 1) \ensuremath{\cdot} SD / \ensuremath{\surd}n")
    assert latex.escape("\u03b8=0.1, \u03c6, \u0394, \u00e9, \u2264") == (
        r"\ensuremath{\theta}=0.1, \ensuremath{\phi}, \ensuremath{\Delta}, \'e, "
        r"\ensuremath{\leq}")
    assert latex.escape("\u4e2d").isascii()  # anything else: folded or "?"


def test_latex_labels_have_no_underscore():
    assert latex.label("crash_count_summary") == "tab:crash-count-summary"
    assert latex.label("versus_car+laps x") == "tab:versus-car-laps-x"


def test_latex_breakable_captions():
    assert latex.escape("arms.raahn.learning_rate=0.5", breakable=True) == (
        r"arms.\allowbreak{}raahn.\allowbreak{}learning\_\allowbreak{}rate=\allowbreak{}0.5")


def test_split_columns_repeats_the_keys():
    # keys 100 + 50 wide; 4 columns of 200 in parts of at most 550
    assert latex.split_columns([100, 50, 200, 200, 200, 200], 2, 550) == [
        [0, 1, 2, 3], [0, 1, 4, 5]]
    assert latex.split_columns([100, 50], 2, 550) == [[0, 1]]


def _table(columns: int, rows: int = 3) -> Table:
    cols = [Column("metric", "metric")] + [Column(f"c{i}", f"c{i}", 2) for i in range(columns)]
    return Table("t_x", "T", cols, [{"metric": "laps", **{f"c{i}": 1.5 for i in range(columns)}}
                                    for _ in range(rows)], notes=["n_1 = 2 \u2212 1"])


def test_narrow_tables_stay_upright_wide_ones_turn_or_split():
    upright = to_latex(_table(3))
    assert "landscape" not in upright and "part 1" not in upright
    assert r"\label{tab:t-x}" in upright and r"\toprule" in upright and "2 - 1" in upright
    turned = to_latex(_table(12))  # wider than the page, not than a landscape page
    assert "\\begin{landscape}" in turned and "part 1" not in turned
    split = to_latex(_table(60))  # 60 columns of about 30 pt: 3 landscape parts
    assert "(part 1 of 3)" in split and r"\label{tab:t-x-part3}" in split
    assert split.count(r"\begin{table}") == 3
    # every part starts with the key column
    assert all(re.search(r"\\midrule\nlaps &", part) for part in split.split(r"\begin{table}")[1:])
    long = to_latex(_table(2, rows=70))  # rows split too: a float cannot break across pages
    assert "(part 3 of 3)" in long
    for text in (upright, turned, split, long):
        assert text.isascii()
        assert text.count(r"\resizebox{\ifdim\width>\linewidth") == text.count(r"\begin{tabular}{")


def test_long_headers_stack_and_long_text_wraps():
    table = Table("h", "H", [Column("source", "where the published value comes from"),
                             Column("n", "n", 0)],
                  [{"source": "MSc thesis sec. 5-1-2 / Fig. 5-3: " + "x " * 40, "n": 3}])
    tex = to_latex(table)
    assert (r"\begin{tabular}[b]{@{}c@{}}where the \\ published \\ value comes \\ from"
            r"\end{tabular}") in tex
    assert r"\begin{tabular}{p{" in tex


# --------------------------------------------------------------------------- figures

def test_figure_titles_wrap_and_leave_the_image_into_the_caption(tmp_path):
    figure, axes = new_figure(size=(4.0, 3.0))
    long = ("Weight-norm and modulation traces (tune_global_reward (agent.learning_rate=0.0123, "
            "modulation.gain=0.3452)) (diagnostics; mirrors MSc Fig. 5-1)")
    artist = figure_title(axes[0, 0], long)
    assert "\n" in artist.get_text() and "MSc Fig. 5-1" in artist.get_text()
    assert " ".join(artist.get_text().split()) == long
    entry = FigureEntry("f", "The caption.", figure)
    save_figure(entry, tmp_path)
    assert axes[0, 0].get_title() == "" and entry.title == long
    assert entry.full_caption == long.rstrip(".") + ". The caption."
    kept, axes = new_figure()
    figure_title(kept, "Kept")
    entry = FigureEntry("g", "Caption.", kept)
    save_figure(entry, tmp_path, titles=True)
    assert kept._suptitle.get_text() == "Kept" and entry.full_caption == "Caption."
    panel, axes = new_figure()
    axes[0, 0].set_title("a panel's own title")  # not the figure's title: stays
    assert take_titles(panel) == "" and axes[0, 0].get_title() == "a panel's own title"


def test_log_axes_read_plainly():
    assert [plain_number(v) for v in (0.05, 2.0, 5.0, 10.0, 1000.0, 20000.0)] == [
        "0.05", "2", "5", "10", "1,000", "20,000"]
    figure, axes = new_figure()
    ax = axes[0, 0]
    ax.set_xscale("log")
    ax.plot([1.5, 9.0], [0, 1])
    ax.xaxis.set_minor_formatter(PlainLogFormatter(labelOnlyBase=False))
    ax.xaxis.set_major_formatter(PlainLogFormatter(labelOnlyBase=False))
    figure.canvas.draw() if hasattr(figure.canvas, "draw") else None
    labels = [t.get_text() for t in ax.xaxis.get_minorticklabels() if t.get_text()]
    assert labels and all(re.fullmatch(r"[\d,.]+", t) for t in labels), labels
    assert "2" in labels or "5" in labels


def test_the_bsc_legend_names_only_the_lines_drawn():
    ours = pd.DataFrame({"theta": [0.1, 0.1], "phi": [0.2, 0.2], "episodes": [10, 100],
                         "eval_accuracy": [20.0, 60.0]})
    thesis = pd.DataFrame({"theta": [0.1], "phi": [0.2], "episodes": [10],
                           "accuracy": [np.nan]})  # no BSc value: no dashed line
    figure = ppo_checkpoint_comparison(ours, thesis, "eval_accuracy", "accuracy", "acc", "t")
    legend = figure.axes[0].get_legend()
    assert legend.get_title().get_text() == "solid: ours"
    assert not any(line.get_linestyle() == "--" for line in figure.axes[0].lines)
    thesis = thesis.assign(accuracy=[50.0])
    figure = ppo_checkpoint_comparison(ours, thesis, "eval_accuracy", "accuracy", "acc", "t")
    assert figure.axes[0].get_legend().get_title().get_text() == "solid: ours\ndashed: BSc"


# --------------------------------------------------------------------------- versus ticks

def test_the_versus_report_says_the_protocols_tick_counts():
    runs = CRASH_RUNS
    crash = sample("versus_car", "crash_count", {"episodes": CRASH_EPISODES, "runs": runs},
                   {"protocol": {"name": "crash_count", "success_ticks": 2500}})
    laps_runs = pd.DataFrame({"arm": ["ppo", "ppo"], "repeat": [0, 1],
                              "status": ["complete"] * 2})
    laps = sample("versus_car_laps", "laps", {"episodes": LAPS_EPISODES, "runs": laps_runs},
                  {"protocol": {"name": "laps", "ticks": 20000, "segment_ticks": 5000}})
    table = car.car_table(crash, laps)
    headers = [c.header for c in table.columns]
    assert "crash-free 2,500-tick episode" in headers
    statistics = car.car_statistics(crash, laps)
    outcomes = list(dict.fromkeys(row["outcome"] for row in statistics.rows))
    assert "ticks to the first crash-free 2,500-tick episode" in outcomes
    assert "laps arm: ticks to the first crash-free 5,000-tick segment" in outcomes
    assert "laps arm: laps per 2,500 ticks in the last 5,000-tick segment" in outcomes
    scale = next(n for n in statistics.notes if n.startswith("Scale pooled"))
    assert "protocol.success_ticks = 2,500" in scale and "protocol.segment_ticks = 5,000" in scale
    text = " ".join(headers + table.notes + outcomes + statistics.notes)
    assert "10k" not in text and "10,000" not in text
    # the rate is per 2,500 ticks: 4.0 and 6.0 laps in 10,000 ticks are 1.0 and 1.5
    rate = next(row for row in statistics.rows if row["outcome"].startswith("laps arm: laps"))
    assert rate["estimate"] == pytest.approx(1.25)
    figure = car.car_curves_figure(crash, laps)
    assert figure.axes[0].get_ylabel() == "laps per 2,500 ticks"


# --------------------------------------------------------------------------- labels, index

def test_sample_labels_round_floats_but_keep_them_apart():
    assert short_value(0.0012345678901234) == "0.001235"
    assert short_value(450.0) == "450" and short_value(True) == "true"
    flats = [{"a": 0.0012345678901234}, {"a": 0.0012345999}]
    assert label_digits(flats, ["a"]) == 6  # 0.001235 twice at 4 digits, 0.0012346 at 5
    assert label_digits([{"a": 0.1}, {"a": 0.2}], ["a"]) == 4


def test_slug_is_githubs_anchor():
    taken: set[str] = set()
    assert slug("crash_count (agent.learning_rate=0.5)", taken) == (
        "crash_count-agentlearning_rate05")
    assert slug("Runs pooled", taken) == "runs-pooled"
    assert slug("Runs pooled", taken) == "runs-pooled-1"


def test_the_index_has_contents_and_run_links(tmp_path):
    results = tmp_path / "results"
    for experiment in ("laps_original", "convergence"):
        shutil.copytree(RESULTS / experiment, results / experiment)
    out = results / "reports" / "two"
    assert main([str(results / "laps_original"), str(results / "convergence"),
                 "--out", str(out)]) == 0
    markdown = (out / "index.md").read_text()
    assert "## Contents\n\n- [Runs pooled](#runs-pooled)\n- [convergence](#convergence)\n" \
           "- [laps_original](#laps_original)\n" in markdown
    html = (out / "index.html").read_text()
    assert '<nav class="contents"><ul>' in html and '<h2 id="laps_original">' in html
    links = re.findall(r'<a href="([^"#]+/)"><code>', html)
    assert len(links) == 2
    for link in links:  # relative to the report, resolving to the run folders
        assert not link.startswith("/") and (out / link / "manifest.json").is_file()


def test_every_figure_of_a_report_has_its_title_moved_to_the_caption():
    from hebbrun.core.published import DEFAULT_SUITES_DIR, References, load_suites
    from hebbrun.report.build import build_sections
    from hebbrun.report.load import collect
    from hebbrun.report.pool import group_runs

    sections = build_sections(group_runs(collect([RESULTS]).runs),
                              References(load_suites(DEFAULT_SUITES_DIR)))
    entries = [entry for section in sections for entry in section.figures]
    assert len(entries) >= 13
    for entry in entries:
        entry.title = take_titles(entry.figure)  # what save_figure does (without the files)
        assert entry.title, entry.name  # every figure's title went through figure_title
        assert entry.full_caption.startswith(entry.title.rstrip("."))
        shown = [t.get_text() for t in [entry.figure._suptitle,
                                        *(ax.title for ax in entry.figure.axes)] if t]
        assert all(" ".join(text.split()) != entry.title for text in shown), entry.name


def test_a_stacked_header_line_starting_with_a_bracket_is_not_a_length():
    # "\\ [95% ...]" would be read as the line break's optional length (a LaTeX error)
    stacked = latex._stacked(["median ratio", "[95% bootstrap]"])
    assert "\\\\{} [95\\% bootstrap]" in stacked


def test_long_notes_shrink_the_tabular_or_get_a_float_of_their_own():
    """A float cannot break across pages: the notes under a table take their estimated
    height from the page, the tabular is capped to what is left (3/4 of the page when the
    notes are short), and notes too long to share a page follow in their own float."""
    from hebbrun.report.latex import NOTE_LINE_PT, notes_height_pt, table_float

    # 82 characters per line of 345 pt at 4.2 pt per character: 100 characters take 2 lines
    assert notes_height_pt(["x" * 100, "y"], 345.0) == 3 * NOTE_LINE_PT
    args = ("t", "A table", ["arm", "value"], [["a", "1.0"]], [False, True])
    short = table_float(*args, notes=["One short note."])
    assert r"\ifdim\totalheight>0.75\textheight 0.75\textheight" in short
    assert short.count(r"\begin{table}") == 1
    some = table_float(*args, notes=["n" * 600] * 3)  # 24 lines, 240 pt of a 550 pt page
    assert r"\ifdim\totalheight>0.49\textheight 0.49\textheight" in some
    assert some.count(r"\begin{table}") == 1
    many = table_float(*args, notes=["n" * 600] * 6)
    assert many.count(r"\begin{table}") == 2
    assert r"\textit{Notes to Table~\ref{tab:t}.}" in many
