"""Worker processes that die with their parent.

:class:`WorkerPool` runs tasks (a picklable function and its arguments) in ``spawn``-ed
processes, one task per idle worker. A worker never outlives the process that started it:

- on Linux it asks the kernel for SIGKILL when its parent dies (``PR_SET_PDEATHSIG``), and
- everywhere, a watchdog thread exits the worker once its parent pid changes (re-parented
  after the parent died), within :data:`WATCH_S` seconds;
- leaving the pool because of an exception (Ctrl-C, SIGTERM turned into an exception, a
  failed task) terminates the workers at once instead of waiting for their tasks.

Workers ignore SIGINT: Ctrl-C reaches the whole process group, and the parent alone decides
what to stop. A task function receives ``notify=callable``; each ``notify(value)`` reaches the
parent's ``on_progress(value)``.
"""

from __future__ import annotations

import contextlib
import ctypes
import multiprocessing
import os
import pickle
import signal
import sys
import threading
import time
from collections import deque
from collections.abc import Callable, Sequence
from multiprocessing.connection import Connection, wait
from typing import Any

#: seconds between checks of a worker's parent pid
WATCH_S = 0.5
_PR_SET_PDEATHSIG = 1


class WorkerDied(RuntimeError):
    """A worker process ended while running a task (killed, out of memory, ...)."""


def _die_with_parent(parent_pid: int) -> None:
    if sys.platform.startswith("linux"):
        with contextlib.suppress(OSError, AttributeError):
            ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
    if os.getppid() != parent_pid:  # the parent died before the request took effect
        os._exit(1)

    def watch() -> None:
        while True:
            if os.getppid() != parent_pid:
                os._exit(1)
            time.sleep(WATCH_S)

    threading.Thread(target=watch, name="hebbrun-parent-watch", daemon=True).start()


def _worker_main(conn: Connection, parent_pid: int) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _die_with_parent(parent_pid)
    while True:
        try:
            task = conn.recv()
        except (EOFError, OSError):
            return
        if task is None:
            return
        task_id, function, args = task

        def notify(value: Any = 1, _task_id: int = task_id) -> None:
            conn.send(("progress", _task_id, value))

        try:
            value = function(*args, notify=notify)
        except Exception as err:  # sent to the parent, which raises it
            try:
                pickle.dumps(err)
            except Exception:
                err = RuntimeError(f"{type(err).__name__}: {err}")
            conn.send(("error", task_id, err))
        else:
            conn.send(("done", task_id, value))


class _Worker:
    def __init__(self, context: Any, index: int) -> None:
        self.index = index
        self.conn, child = context.Pipe()
        self.process = context.Process(target=_worker_main, args=(child, os.getpid()),
                                       name=f"hebbrun-worker-{index}", daemon=True)
        self.process.start()
        child.close()
        self.task: int | None = None


class WorkerPool:
    """``workers`` spawned processes; use as a context manager around :meth:`run`."""

    def __init__(self, workers: int) -> None:
        context = multiprocessing.get_context("spawn")
        self._workers = [_Worker(context, i) for i in range(workers)]

    def __enter__(self) -> WorkerPool:
        return self

    def __exit__(self, exc_type: Any, *_: Any) -> None:
        self.close(terminate=exc_type is not None)

    def run(self, tasks: Sequence[tuple[Callable[..., Any], tuple]], labels: Sequence[str],
            on_progress: Callable[[Any], None] = lambda value: None) -> list[Any]:
        """Run every task; returns their values in order.

        On the first failed task no further task starts; the tasks already running finish
        (their results are kept), then the error is raised.

        Raises:
            the task's exception, or WorkerDied naming ``labels[task]``.
        """
        queue = deque(range(len(tasks)))
        values: list[Any] = [None] * len(tasks)
        error: BaseException | None = None
        while True:
            for worker in list(self._workers):
                if worker.task is None and queue and error is None:
                    if not worker.process.is_alive():  # ended while idle
                        error = WorkerDied(f"worker process {worker.process.pid} ended (exit "
                                           f"code {worker.process.exitcode}) while idle")
                        self._workers.remove(worker)
                        continue
                    worker.task = queue.popleft()
                    function, args = tasks[worker.task]
                    worker.conn.send((worker.task, function, args))
            busy = [worker for worker in self._workers if worker.task is not None]
            if not busy:
                break
            ready = wait([w.conn for w in busy] + [w.process.sentinel for w in busy],
                         timeout=1.0)
            for worker in busy:
                if worker.conn in ready:
                    try:
                        kind, task_id, value = worker.conn.recv()
                    except (EOFError, OSError):
                        kind, task_id, value = "died", worker.task, None
                elif worker.process.sentinel in ready and not worker.conn.poll():
                    kind, task_id, value = "died", worker.task, None
                else:
                    continue
                if kind == "progress":
                    on_progress(value)
                    continue
                worker.task = None
                if kind == "done":
                    values[task_id] = value
                elif kind == "error":
                    error = error or value
                else:
                    error = error or WorkerDied(
                        f"worker process {worker.process.pid} ended (exit code "
                        f"{worker.process.exitcode}) while running {labels[task_id]}")
                    self._workers.remove(worker)
        if error is not None:
            raise error
        return values

    def close(self, terminate: bool = False) -> None:
        """Stop the workers: ask them to exit, or (``terminate``) kill them at once."""
        for worker in self._workers:
            if not terminate:
                with contextlib.suppress(OSError, ValueError):
                    worker.conn.send(None)
        deadline = time.monotonic() + (0.0 if terminate else 10.0)
        for worker in self._workers:
            worker.process.join(max(0.0, deadline - time.monotonic()))
            if worker.process.is_alive():
                worker.process.terminate()
                worker.process.join(2.0)
            if worker.process.is_alive():
                worker.process.kill()
                worker.process.join(1.0)
            worker.conn.close()
        self._workers = []
