"""Who runs a run folder: an exclusive lock, a heartbeat in the manifest, and how a reader
tells a live run from one whose process died.

A process running (or resuming) a run holds ``<run>/.lock`` with ``flock`` for as long as it
runs, and records itself in the manifest: ``"lock": {"pid", "host", "slurm_job",
"acquired", "heartbeat", "released"}``; a thread refreshes ``heartbeat`` every
:data:`HEARTBEAT_S` seconds. The kernel releases the flock when the process dies, even by
``kill -9``.

A manifest whose status is ``running`` is *live* (:func:`holder_alive`) when

1. a process holds the flock of ``.lock`` (checked with a non-blocking shared lock), or
2. the flock cannot be checked here (no access to the file) and the recorded process is
   alive (same host: its pid exists), or
3. the holder is on another host and its heartbeat is younger than :data:`STALE_AFTER_S`
   (``flock`` is not reliable across hosts on every cluster file system).

Otherwise the run is ``interrupted`` (:func:`run_status`): its process died without
recording an end. A second process may resume only a run that is not live; a requeued
Slurm job (same job id, new restart count) may take over its own run at once.
"""

from __future__ import annotations

import datetime as dt
import fcntl
import logging
import os
import socket
import threading
from pathlib import Path
from typing import Any

from hebbrun.core.config import ConfigError
from hebbrun.engine import results

log = logging.getLogger("hebbrun")

LOCK_FILE = ".lock"
#: seconds between heartbeats of a running process
HEARTBEAT_S = 10.0
#: a heartbeat older than this (seconds) means the holder on another host is gone
STALE_AFTER_S = 60.0


def slurm_job() -> str | None:
    """``<job id>[_<array task>]`` when running inside a Slurm job, else None."""
    array_job, task = os.environ.get("SLURM_ARRAY_JOB_ID"), os.environ.get("SLURM_ARRAY_TASK_ID")
    if array_job and task:
        return f"{array_job}_{task}"
    return os.environ.get("SLURM_JOB_ID")


def _now() -> str:
    return dt.datetime.now(dt.timezone.utc).isoformat(timespec="milliseconds")


def holder_record() -> dict[str, Any]:
    """The manifest's ``lock`` entry describing this process."""
    now = _now()
    return {"pid": os.getpid(), "host": socket.gethostname(), "slurm_job": slurm_job(),
            "slurm_restart": os.environ.get("SLURM_RESTART_COUNT"), "acquired": now,
            "heartbeat": now, "released": None}


def probe_flock(run_dir: Path) -> bool | None:
    """True if a process holds ``.lock``, False if none does, None if it cannot be checked."""
    try:
        fd = os.open(run_dir / LOCK_FILE, os.O_RDONLY)
    except FileNotFoundError:
        return False  # the holder creates the file before it runs and never deletes it
    except OSError:
        return None
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
    except BlockingIOError:
        return True
    except OSError:
        return None
    finally:
        os.close(fd)  # closing releases our probe
    return False


def _pid_alive(pid: Any) -> bool:
    try:
        os.kill(int(pid), 0)
    except (ProcessLookupError, ValueError, TypeError):
        return False
    except PermissionError:
        return True  # exists, owned by someone else
    return True


def heartbeat_age(record: dict[str, Any]) -> float:
    """Seconds since the recorded heartbeat (infinity when there is none)."""
    try:
        beat = dt.datetime.fromisoformat(str(record["heartbeat"]))
    except (KeyError, ValueError):
        return float("inf")
    return (dt.datetime.now(dt.timezone.utc) - beat).total_seconds()


def holder_alive(run_dir: Path, manifest: dict[str, Any]) -> bool:
    """Whether the process recorded in ``manifest`` still runs ``run_dir`` (module docstring)."""
    held = probe_flock(run_dir)
    if held:
        return True
    record = manifest.get("lock") or {}
    if not record or record.get("released"):
        return False
    if record.get("host") == socket.gethostname():
        return held is None and _pid_alive(record.get("pid"))
    return heartbeat_age(record) < STALE_AFTER_S


def run_status(run_dir: Path, manifest: dict[str, Any] | None = None) -> str:
    """The status a reader should show: the manifest's (``complete``, ``failed``,
    ``interrupted``), except that ``running`` becomes ``interrupted`` when no live process
    holds the run."""
    manifest = results.read_manifest(run_dir) if manifest is None else manifest
    status = str(manifest.get("status", "unknown"))
    if status == "running" and not holder_alive(Path(run_dir), manifest):
        return "interrupted"
    return status


def _requeued_self(record: dict[str, Any]) -> bool:
    """The recorded holder is an earlier start of this very Slurm job (so it is gone)."""
    return (record.get("slurm_job") is not None and record.get("slurm_job") == slurm_job()
            and record.get("slurm_restart") != os.environ.get("SLURM_RESTART_COUNT"))


def _describe(run_dir: Path, record: dict[str, Any]) -> str:
    age = heartbeat_age(record)
    beat = f"heartbeat {age:.0f} s ago" if age != float("inf") else "no heartbeat"
    return (f"runner.resume: {run_dir} is being run by pid {record.get('pid', '?')} on "
            f"{record.get('host', '?')} ({beat}); a run is resumed only once its process "
            "has ended")


def check_not_live(run_dir: Path, manifest: dict[str, Any]) -> None:
    """Raise ConfigError when a live process (other than an earlier start of this Slurm job)
    runs ``run_dir``."""
    record = manifest.get("lock") or {}
    if holder_alive(run_dir, manifest) and not (_requeued_self(record)
                                                 and probe_flock(run_dir) is not True):
        raise ConfigError(_describe(run_dir, record))


class RunLock:
    """This process's hold of a run folder; keeps the manifest's heartbeat fresh.

    All manifest writes of a held run go through :meth:`update` (the heartbeat thread writes
    the same dict).
    """

    def __init__(self, run_dir: Path, manifest: dict[str, Any], fd: int | None) -> None:
        self.run_dir = run_dir
        self.manifest = manifest
        self._fd = fd
        self._mutex = threading.Lock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._beat, name="hebbrun-heartbeat",
                                        daemon=True)

    @classmethod
    def acquire(cls, run_dir: Path, manifest: dict[str, Any]) -> RunLock:
        """Take the run for this process and write the manifest with its ``lock`` record.

        Raises:
            ConfigError: a live process holds the run.
        """
        fd: int | None = os.open(run_dir / LOCK_FILE, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise ConfigError(_describe(run_dir, manifest.get("lock") or {})) from None
        except OSError:  # a file system without flock: rely on the manifest record
            os.close(fd)
            fd = None
        record = manifest.get("lock") or {}
        if (record and not record.get("released") and record.get("host") != socket.gethostname()
                and heartbeat_age(record) < STALE_AFTER_S and not _requeued_self(record)):
            if fd is not None:
                os.close(fd)
            raise ConfigError(_describe(run_dir, record))
        manifest["lock"] = holder_record()
        lock = cls(run_dir, manifest, fd)
        try:
            lock.update()
        except BaseException:
            if fd is not None:
                os.close(fd)
            raise
        lock._thread.start()
        return lock

    def update(self, **fields: Any) -> None:
        """Set manifest fields and write the manifest atomically (StorageError on failure)."""
        with self._mutex:
            self.manifest.update(fields)
            results.write_json_atomic(self.run_dir / "manifest.json", self.manifest)

    def set(self, **fields: Any) -> None:
        """Set manifest fields in memory; the next heartbeat or update writes them."""
        with self._mutex:
            self.manifest.update(fields)

    def _beat(self) -> None:
        while not self._stop.wait(HEARTBEAT_S):
            with self._mutex:
                self.manifest["lock"]["heartbeat"] = _now()
                try:
                    results.write_json_atomic(self.run_dir / "manifest.json", self.manifest)
                except results.StorageError as err:  # the main thread meets it too
                    log.warning("heartbeat not written: %s", err)

    def release(self, **fields: Any) -> None:
        """Record the end (``fields``: status, ...), write the manifest, drop the flock."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join()
        try:
            self.manifest["lock"]["released"] = results.utc_now()
            self.update(**fields)
        finally:
            if self._fd is not None:
                os.close(self._fd)  # closing releases the flock
                self._fd = None
