"""The ``latex`` marker: tests that compile a report's tables with a real pdflatex (run by
tests/latex/check_latex.sh, which installs Debian's texlive packages when they are missing)."""

from __future__ import annotations


def pytest_configure(config):
    config.addinivalue_line(
        "markers", "latex: compiles report tables with pdflatex (tests/latex/check_latex.sh)")
