"""Open a page in headless Chromium and report what did not load.

A small client of the Chrome DevTools Protocol over ``--remote-debugging-pipe`` (JSON
messages ending in NUL on file descriptors 3 and 4): the standard library is enough, no
websocket package, no browser download (Debian's ``chromium``). :func:`inspect_page` loads a
page, waits for its load event and returns every failed request, console error and
exception, the images that did not decode, the targets of its links (resolved by the
browser) and a PNG screenshot.
"""

from __future__ import annotations

import base64
import fcntl
import json
import os
import select
import shutil
import subprocess
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from urllib.parse import unquote, urlparse

#: the browser: $CHROMIUM, else the first of these on PATH
CANDIDATES = ("chromium", "chromium-browser", "google-chrome")
TIMEOUT_S = 60.0

_IMAGES = """Array.from(document.images).map(i => ({src: i.src,
    ok: i.complete && i.naturalWidth > 0, width: i.naturalWidth}))"""
_LINKS = "Array.from(document.querySelectorAll('a[href]')).map(a => a.href)"
_IDS = "Array.from(document.querySelectorAll('[id]')).map(e => e.id)"
_HEIGHT = "Math.ceil(document.documentElement.scrollHeight)"


def find_chromium() -> str | None:
    """The Chromium executable, or None."""
    if os.environ.get("CHROMIUM"):
        return os.environ["CHROMIUM"]
    return next((path for name in CANDIDATES if (path := shutil.which(name))), None)


@dataclass
class PageReport:
    """What a page did when it was loaded."""

    url: str
    failed_requests: list[str] = field(default_factory=list)
    console_errors: list[str] = field(default_factory=list)
    broken_images: list[str] = field(default_factory=list)
    images: list[str] = field(default_factory=list)
    links: list[str] = field(default_factory=list)
    ids: list[str] = field(default_factory=list)
    title: str = ""
    screenshot: bytes = b""

    def broken_links(self) -> list[str]:
        """Links whose target is not there: a ``#fragment`` with no such id on the page, a
        ``file:`` path that does not exist; other schemes are not followed (none expected)."""
        broken = []
        page = urlparse(self.url)
        for link in self.links:
            target = urlparse(link)
            if target.scheme == "file" and target.path == page.path and target.fragment:
                if unquote(target.fragment) not in self.ids:
                    broken.append(link)
            elif target.scheme == "file":
                if not Path(unquote(target.path)).exists():
                    broken.append(link)
            else:
                broken.append(link)  # a report links nothing outside the file system
        return broken

    def problems(self) -> list[str]:
        """Every problem, one line each (empty: the page loaded whole)."""
        return ([f"request failed: {r}" for r in self.failed_requests]
                + [f"console: {m}" for m in self.console_errors]
                + [f"image did not load: {i}" for i in self.broken_images]
                + [f"link target missing: {link}" for link in self.broken_links()])


class Browser:
    """A headless Chromium driven over the DevTools pipe."""

    def __init__(self, executable: str, width: int = 1280, height: int = 900):
        self.profile = tempfile.mkdtemp(prefix="hebbrun-chromium-")
        to_browser_r, self._to_browser = os.pipe()
        self._from_browser, from_browser_w = os.pipe()
        # the child's ends above fd 10, so that moving them to 3 and 4 clobbers neither
        child_r = fcntl.fcntl(to_browser_r, fcntl.F_DUPFD, 10)
        child_w = fcntl.fcntl(from_browser_w, fcntl.F_DUPFD, 10)
        os.close(to_browser_r)
        os.close(from_browser_w)
        self.log = tempfile.TemporaryFile()

        def child_pipes() -> None:  # Chromium reads commands on fd 3, answers on fd 4
            os.dup2(child_r, 3)
            os.dup2(child_w, 4)

        self.process = subprocess.Popen(
            [executable, "--headless", "--no-sandbox", "--disable-gpu",
             "--disable-dev-shm-usage", "--no-first-run", "--no-default-browser-check",
             "--disable-extensions", "--disable-background-networking", "--mute-audio",
             f"--user-data-dir={self.profile}", f"--window-size={width},{height}",
             "--remote-debugging-pipe", "about:blank"],
            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=self.log,
            pass_fds=(3, 4), preexec_fn=child_pipes)
        os.close(child_r)
        os.close(child_w)
        self._buffer = b""
        self._next_id = 0
        self.events: list[dict] = []

    def close(self) -> None:
        """End the browser (this process only) and remove its profile."""
        try:
            self.send("Browser.close", timeout=10)
        except (OSError, TimeoutError, RuntimeError):
            pass
        try:
            self.process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait()
        for fd in (self._to_browser, self._from_browser):
            try:
                os.close(fd)
            except OSError:
                pass
        self.log.close()
        shutil.rmtree(self.profile, ignore_errors=True)

    def __enter__(self) -> Browser:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _read_message(self, deadline: float) -> dict:
        while b"\0" not in self._buffer:
            if time.monotonic() > deadline:
                raise TimeoutError("no answer from Chromium")
            ready, _, _ = select.select([self._from_browser], [], [], 0.5)
            if ready:
                chunk = os.read(self._from_browser, 1 << 20)
                if not chunk:
                    self.log.seek(0)
                    stderr = self.log.read().decode(errors="replace")[-2000:]
                    raise RuntimeError(f"Chromium closed the pipe: {stderr}")
                self._buffer += chunk
        message, self._buffer = self._buffer.split(b"\0", 1)
        return json.loads(message)

    def send(self, method: str, params: dict | None = None, session: str | None = None,
             timeout: float = TIMEOUT_S) -> dict:
        """Send a command and return its result (events that arrive meanwhile are kept)."""
        self._next_id += 1
        message = {"id": self._next_id, "method": method, "params": params or {}}
        if session:
            message["sessionId"] = session
        os.write(self._to_browser, json.dumps(message).encode() + b"\0")
        deadline = time.monotonic() + timeout
        while True:
            answer = self._read_message(deadline)
            if answer.get("id") == self._next_id:
                if "error" in answer:
                    raise RuntimeError(f"{method}: {answer['error']}")
                return answer.get("result", {})
            self.events.append(answer)

    def wait_for(self, method: str, session: str, timeout: float = TIMEOUT_S) -> dict:
        """The first event ``method`` of ``session`` (kept ones first)."""
        deadline = time.monotonic() + timeout
        while True:
            for event in self.events:
                if event.get("method") == method and event.get("sessionId") == session:
                    return event
            self.events.append(self._read_message(deadline))

    def evaluate(self, expression: str, session: str):
        result = self.send("Runtime.evaluate", {"expression": expression,
                                                "returnByValue": True}, session)
        return result["result"].get("value")


def _describe_log(event: dict) -> str | None:
    params = event.get("params", {})
    method = event.get("method")
    if method == "Log.entryAdded" and params["entry"].get("level") == "error":
        entry = params["entry"]
        return f"{entry.get('text')} ({entry.get('url', '')})"
    if method == "Runtime.consoleAPICalled" and params.get("type") in ("error", "assert"):
        return " ".join(str(a.get("value", a.get("description", ""))) for a in params["args"])
    if method == "Runtime.exceptionThrown":
        return params["exceptionDetails"].get("text", "exception")
    return None


def inspect_page(path: Path, executable: str, width: int = 1280,
                 screenshot_height: int = 2400) -> PageReport:
    """Load ``path`` in headless Chromium and report what did not load (module docstring);
    the screenshot is the top ``screenshot_height`` pixels of the page at ``width``."""
    url = Path(path).resolve().as_uri()
    report = PageReport(url)
    with Browser(executable, width) as browser:
        target = browser.send("Target.createTarget", {"url": "about:blank"})["targetId"]
        session = browser.send("Target.attachToTarget",
                               {"targetId": target, "flatten": True})["sessionId"]
        for domain in ("Page", "Runtime", "Log", "Network"):
            browser.send(f"{domain}.enable", session=session)
        browser.send("Emulation.setDeviceMetricsOverride",
                     {"width": width, "height": 900, "deviceScaleFactor": 1, "mobile": False},
                     session)
        navigation = browser.send("Page.navigate", {"url": url}, session)
        if navigation.get("errorText"):
            report.failed_requests.append(f"{url}: {navigation['errorText']}")
            return report
        browser.wait_for("Page.loadEventFired", session)
        images = browser.evaluate(_IMAGES, session) or []
        report.images = [i["src"] for i in images]
        report.broken_images = [i["src"] for i in images if not i["ok"]]
        report.links = browser.evaluate(_LINKS, session) or []
        report.ids = browser.evaluate(_IDS, session) or []
        report.title = browser.evaluate("document.title", session) or ""
        height = min(int(browser.evaluate(_HEIGHT, session) or 900), screenshot_height)
        shot = browser.send("Page.captureScreenshot", {
            "format": "png", "captureBeyondViewport": True,
            "clip": {"x": 0, "y": 0, "width": width, "height": height, "scale": 1}}, session)
        report.screenshot = base64.b64decode(shot["data"])
        for event in browser.events:
            if event.get("sessionId") != session:
                continue
            if event.get("method") == "Network.loadingFailed":
                params = event["params"]
                report.failed_requests.append(
                    f"{params.get('errorText')} (request {params.get('requestId')}, "
                    f"{params.get('type', '')})")
            line = _describe_log(event)
            if line is not None:
                report.console_errors.append(line)
    return report
