"""Progress outside a terminal: a log line per interval instead of tqdm's bars.

In a terminal the runner draws tqdm bars. Outside one (Slurm, nohup, CI: stderr is not a
tty) bars would fill the log with escape codes, so :class:`ProgressLog` logs one line every
``runner.progress_interval`` seconds (60 by default) instead::

    progress: 3/10 jobs done, raahn ticks 41,000/100,000 ticks at 2,950 ticks/s, elapsed
    2m05s, ETA 1m31s

The jobs are the (arm, repeat) pairs stored so far; the loop part is the loop of the batch
running in this process, in the unit the protocol names (ticks, episodes, steps; the seeds
of a batch step together: a tick of a batch of 8 is 8 cars' ticks), read from
:class:`CountingBar`, the quiet stand-in for tqdm that counts without drawing. The ETA
extrapolates the share of the pending work done so far (stored jobs plus the running
batch's unstored jobs, done as far as its loop is). With worker processes the loops run
elsewhere: the line then has the jobs and an ETA from the jobs' pace.

:func:`numba_note` says once per process that numba compiles its kernels when their
cache is cold (the first run after an install or a code change takes ~15 s longer).
"""

from __future__ import annotations

import logging
import sys
import threading
import time
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from typing import Any

log = logging.getLogger("hebbrun")


class CountingBar:
    """A tqdm stand-in that counts and never draws (iteration, ``update``, ``close``)."""

    def __init__(self, iterable: Iterable | None = None, total: int | None = None,
                 desc: str = "", unit: str = "it", **_: Any) -> None:
        self.iterable = iterable
        if total is None and iterable is not None and hasattr(iterable, "__len__"):
            total = len(iterable)
        self.total = total
        self.desc = desc
        self.unit = unit
        self.n = 0
        self.started = time.perf_counter()
        self.closed = False

    def __iter__(self):
        for item in self.iterable:
            yield item
            self.n += 1
        self.close()

    def update(self, n: int = 1) -> None:
        self.n += n
        if self.total is not None and self.n >= self.total:
            self.close()

    def close(self) -> None:
        self.closed = True

    def set_postfix_str(self, *_: Any, **__: Any) -> None:
        pass

    set_postfix = set_description = set_postfix_str

    def rate(self) -> float:
        elapsed = time.perf_counter() - self.started
        return self.n / elapsed if elapsed > 0 else 0.0


def duration(seconds: float) -> str:
    """``1h02m``, ``4m05s`` or ``12s``."""
    seconds = max(0, int(round(seconds)))
    hours, rest = divmod(seconds, 3600)
    minutes, secs = divmod(rest, 60)
    if hours:
        return f"{hours}h{minutes:02d}m"
    return f"{minutes}m{secs:02d}s" if minutes else f"{secs}s"


class ProgressLog:
    """Logs a progress line every ``interval`` seconds from a background thread, while
    ``with`` is open (see the module docstring)."""

    def __init__(self, total_jobs: int, already: int, interval: float) -> None:
        self.total = total_jobs
        self.already = already
        self.done = 0
        self.interval = float(interval)
        self.bar: CountingBar | None = None
        self.batch_jobs = 0
        self.batch_start = 0
        self.started = time.perf_counter()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    # the runner's hooks
    def stored(self, n: int) -> None:
        self.done += n

    def factory(self, batch_jobs: int):
        """The progress factory of an in-process batch of ``batch_jobs`` jobs: each bar it
        makes is the one the next line reports."""
        self.batch_jobs = batch_jobs
        self.batch_start = self.done

        def make(iterable=None, **kwargs):
            self.bar = CountingBar(iterable, **kwargs)
            return self.bar
        return make

    def line(self) -> str:
        """The progress line now."""
        pending = self.total - self.already
        parts = [f"progress: {self.already + self.done}/{self.total} jobs done"]
        share = self.done / pending if pending else 1.0
        bar = self.bar
        if bar is not None and not bar.closed and bar.n:
            of = f"/{bar.total:,}" if bar.total else ""
            unit = bar.unit if bar.unit.endswith("s") else f"{bar.unit}s"
            parts.append(f"{bar.desc or 'loop'} {bar.n:,}{of} {unit} at "
                         f"{bar.rate():,.0f} {unit}/s")
        if bar is not None and bar.total and pending:
            # the running batch's jobs not stored yet, done as far as its loop is
            unstored = max(0, self.batch_jobs - (self.done - self.batch_start))
            share += unstored * min(1.0, bar.n / bar.total) / pending
        elapsed = time.perf_counter() - self.started
        eta = (f"ETA {duration(elapsed * (1 - share) / share)}" if share > 0
               else "ETA unknown")
        return f"{', '.join(parts)}, elapsed {duration(elapsed)}, {eta}"

    def _loop(self) -> None:
        while not self._stop.wait(self.interval):
            log.info("%s", self.line())

    def __enter__(self) -> ProgressLog:
        self._thread = threading.Thread(target=self._loop, name="hebbrun-progress", daemon=True)
        self._thread.start()
        return self

    def __exit__(self, *exc: Any) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join()


# --------------------------------------------------------------------------- numba

#: the note, once per process, when numba starts compiling a kernel its cache did not hold
NUMBA_NOTE = "compiling numba kernels (first run, ~15 s)..."
_numba_noted = False


def _say_compiling() -> None:
    global _numba_noted
    if _numba_noted:
        return
    _numba_noted = True
    if log.hasHandlers():
        log.info("%s", NUMBA_NOTE)
    else:  # a worker process: its stderr is the run's
        print(f"hebbrun: {NUMBA_NOTE}", file=sys.stderr, flush=True)


def _compile_note():
    """A numba event listener: the first compile of the process logs the note."""
    from numba.core import event

    class CompileNote(event.Listener):
        def on_start(self, ev) -> None:
            _say_compiling()

        def on_end(self, ev) -> None:
            pass

    return CompileNote()


_listening = 0


@contextmanager
def numba_note() -> Iterator[None]:
    """While open (the jobs of a run): listen to numba's ``numba:compile`` event, fired only
    when a kernel is not in its on-disk cache (a warm cache says nothing); the first compile
    of the process logs :data:`NUMBA_NOTE`. Compiles outside (the checks before a run, which
    print only their one-line refusals) say nothing. Re-entrant."""
    global _listening
    from numba.core import event

    listener = None
    if _listening == 0:
        listener = _compile_note()
        event.register("numba:compile", listener)
    _listening += 1
    try:
        yield
    finally:
        _listening -= 1
        if listener is not None:
            event.unregister("numba:compile", listener)
