"""index.html of a real report opened in headless Chromium: every image decodes, every link
has its target (sections of the contents, tables, figures, run folders), no request fails
and the console stays clean; a screenshot is kept. The checker itself fails on a page with
a missing image, a missing link target, a dead anchor and a console error.

Without Chromium the tests are skipped, unless HEBBRUN_REQUIRE_BROWSER=1 (the CI script),
where they fail. HEBBRUN_SCREENSHOT=<path> keeps the screenshot there.
"""

from __future__ import annotations

import os
import re
import shutil
from pathlib import Path

import pytest
from chromium_page import find_chromium, inspect_page
from report_sample import build_sample_report

pytestmark = pytest.mark.browser


@pytest.fixture(scope="module")
def chromium() -> str:
    found = find_chromium()
    if found is None:
        if os.environ.get("HEBBRUN_REQUIRE_BROWSER") == "1":
            pytest.fail("no chromium on PATH (apt-get install chromium; "
                        "tests/browser/check_report.sh does)")
        pytest.skip("no chromium on PATH (apt-get install chromium)")
    return found


@pytest.fixture(scope="module")
def report(tmp_path_factory) -> Path:
    return build_sample_report(tmp_path_factory.mktemp("browser"))


def test_the_report_loads_whole_in_chromium(report, chromium, tmp_path):
    page = inspect_page(report / "index.html", chromium)
    assert page.problems() == []
    assert page.title.startswith("hebbrun report")
    # every figure of index.md is an image that decoded
    embedded = re.findall(r"!\[[^\]]*\]\((figures/[^)]+\.png)\)",
                          (report / "index.md").read_text())
    assert len(page.images) == len(embedded) >= 15
    assert {Path(src).name for src in page.images} == {Path(p).name for p in embedded}
    # the contents link every section, and the anchors exist
    anchors = [link.split("#", 1)[1] for link in page.links if "#" in link]
    assert {"runs-pooled", "crash_count_tiny", "laps_cross_tiny"} <= set(anchors)
    assert set(anchors) <= set(page.ids)
    # run folders are relative links that resolve to the run folders
    runs = [link for link in page.links if link.endswith("/") and "/results/" in link]
    assert len(runs) == 8 and all(Path(link[len("file://"):]).is_dir() for link in runs)
    html = (report / "index.html").read_text()
    assert 'href="../results/crash_count_tiny/' in html
    assert page.screenshot.startswith(b"\x89PNG") and len(page.screenshot) > 50_000
    shot = tmp_path / "index.png"
    shot.write_bytes(page.screenshot)
    if os.environ.get("HEBBRUN_SCREENSHOT"):
        shutil.copyfile(shot, os.environ["HEBBRUN_SCREENSHOT"])


def test_the_checker_reports_what_does_not_load(chromium, tmp_path):
    (tmp_path / "here.png").write_bytes(b"not a png")
    (tmp_path / "page.html").write_text(
        '<!DOCTYPE html><html><head><meta charset="utf-8"><title>t</title></head><body>'
        '<h2 id="there">there</h2>'
        '<img src="missing.png" alt="missing"><img src="here.png" alt="not an image">'
        '<a href="#there">ok</a><a href="#nowhere">dead anchor</a>'
        '<a href="gone/">gone</a><a href="page.html">self</a>'
        '<script>console.error("boom")</script></body></html>')
    page = inspect_page(tmp_path / "page.html", chromium)
    base = tmp_path.resolve().as_uri()
    assert sorted(page.broken_images) == [f"{base}/here.png", f"{base}/missing.png"]
    assert page.broken_links() == [f"{base}/page.html#nowhere", f"{base}/gone/"]
    assert any("boom" in line for line in page.console_errors)
    assert any(line.startswith("net::ERR_FILE_NOT_FOUND") for line in page.failed_requests)
    assert len(page.problems()) == (len(page.failed_requests) + len(page.console_errors)
                                    + 2 + 2)
