"""A real report's LaTeX compiles under pdflatex (Debian's texlive): tables/tables.tex with
every table and figures/figures.tex with every figure, without an error, an overfull box,
a float too large for its page or a missing character; a 15-column table is split or set
in landscape, and text with a minus sign, a square root and underscores compiles.

Without pdflatex the tests are skipped, unless HEBBRUN_REQUIRE_LATEX=1 (the CI script),
where they fail. HEBBRUN_LATEX_LOG=<path> keeps the tables' pdflatex log there.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest
from report_sample import build_sample_report

from hebbrun.report.latex import PACKAGES
from hebbrun.report.tables import Column, Table, to_latex

pytestmark = pytest.mark.latex

#: what a clean log never says
BAD = re.compile(r"^! |Overfull \\hbox|Overfull \\vbox|Float too large|Missing character|"
                 r"LaTeX Error|Undefined control sequence", re.M)


@pytest.fixture(scope="module")
def pdflatex() -> str:
    found = shutil.which("pdflatex")
    if found is None:
        if os.environ.get("HEBBRUN_REQUIRE_LATEX") == "1":
            pytest.fail("no pdflatex on PATH (tests/latex/check_latex.sh installs texlive)")
        pytest.skip("no pdflatex on PATH (apt-get install texlive-latex-base "
                    "texlive-latex-recommended)")
    return found


def compile_tex(pdflatex: str, folder: Path, name: str) -> str:
    """Run pdflatex twice (labels) on ``folder/name``; its log, after asserting success."""
    for _ in range(2):
        done = subprocess.run([pdflatex, "-interaction=nonstopmode", "-halt-on-error", name],
                              cwd=folder, capture_output=True, text=True, timeout=300)
    log = (folder / Path(name).with_suffix(".log")).read_text(errors="replace")
    assert done.returncode == 0, log[-3000:]
    assert (folder / Path(name).with_suffix(".pdf")).stat().st_size > 1000
    return log


@pytest.fixture(scope="module")
def report(tmp_path_factory) -> Path:
    return build_sample_report(tmp_path_factory.mktemp("latex"))


def test_every_table_of_a_real_report_compiles(report, pdflatex):
    tables = report / "tables"
    for tex in tables.glob("*.tex"):
        text = tex.read_bytes()
        assert text.isascii(), tex.name
        labels = re.findall(rb"\\label\{([^}]*)\}", text)
        assert all(b"_" not in label for label in labels), (tex.name, labels)
    log = compile_tex(pdflatex, tables, "tables.tex")
    assert BAD.findall(log) == []
    if os.environ.get("HEBBRUN_LATEX_LOG"):
        shutil.copyfile(tables / "tables.log", os.environ["HEBBRUN_LATEX_LOG"])
    pages = int(re.search(r"Output written on tables.pdf \((\d+) pages?", log).group(1))
    assert pages >= len(list(tables.glob("*_*.tex")))


def test_every_figure_of_a_real_report_compiles(report, pdflatex):
    figures = report / "figures"
    assert all(t.read_bytes().isascii() for t in figures.glob("*.tex"))
    log = compile_tex(pdflatex, figures, "figures.tex")
    assert BAD.findall(log) == []


def test_a_wide_table_with_unicode_notes_compiles(pdflatex, tmp_path):
    columns = [Column("metric", "metric"), Column("arm", "arm")] + [
        Column(f"c{i}", f"column_{i} with a long header", 3) for i in range(13)]
    rows = [{"metric": "final_laps", "arm": "raahn + wall_avoidance",
             **{f"c{i}": -1234.5678 * (i + 1) for i in range(13)}} for _ in range(40)]
    table = Table("wide_table_x", "A 15-column table: 100% of 5 & more", columns, rows,
                  notes=["mean \u00b1 t(0.975, n \u2212 1) \u00b7 SD / \u221an",
                         "\u03b8 = 0.1 rad"])
    tex = to_latex(table)
    assert tex.isascii() and "landscape" in tex and "(part 2 of" in tex
    assert r"\label{tab:wide-table-x-part1}" in tex
    (tmp_path / "wide.tex").write_text(tex)
    (tmp_path / "doc.tex").write_text(
        "\\documentclass{article}\n" + "".join(f"\\usepackage{{{p}}}\n" for p in PACKAGES)
        + "\\begin{document}\n\\input{wide.tex}\n\\end{document}\n")
    log = compile_tex(pdflatex, tmp_path, "doc.tex")
    assert BAD.findall(log) == []
