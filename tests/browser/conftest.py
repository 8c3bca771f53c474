"""The ``browser`` marker: tests that open a report in headless Chromium (run by
tests/browser/check_report.sh, which installs Debian's chromium when it is missing)."""

from __future__ import annotations


def pytest_configure(config):
    config.addinivalue_line(
        "markers", "browser: opens a report in headless Chromium (tests/browser/check_report.sh)")
