"""A report folder is replaced whole or not at all.

:func:`report_folder` checks the target (``--out``), takes a lock beside it, and yields a
temporary folder beside it (``.<name>.<hex>.tmp``, same file system) for the report to be
written into. When the report is complete, the temporary folder is swapped in place of the
target in one rename (``renameat2(RENAME_EXCHANGE)`` on Linux; elsewhere two renames), and
the previous report, now in the temporary folder, is deleted. So:

- a report killed mid-way leaves the previous report as it was (and a temporary folder,
  which the next report into the same target removes);
- a report never leaves files of a previous one beside its own (other protocols' tables,
  figures of runs no longer reported);
- two reports into one target do not interleave: the second fails at once, in one line.

The target is refused when it is a file, lies inside a run folder (a finished run is never
written to), or is a non-empty folder that holds no report (``index.md``): replacing it
would delete what the user keeps there.
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import fcntl
import os
import secrets
import shutil
import sys
from collections.abc import Iterator
from pathlib import Path

from hebbrun.report.load import ReportInputError, is_run_dir

#: a report folder holds this file (what makes a folder one that may be replaced)
INDEX = "index.md"
_RENAME_EXCHANGE = 2
_AT_FDCWD = -100


def check_writable_folder(out: Path) -> Path:
    """The absolute ``out``; ReportInputError when it is a file or inside a run folder."""
    out = Path(out).expanduser().absolute()
    if out.exists() and not out.is_dir():
        raise ReportInputError(out, "is a file, not a report folder (--out names a folder)")
    for folder in (out, *out.parents):
        if is_run_dir(folder):
            raise ReportInputError(out, f"is inside the run folder {folder}: a finished run is "
                                        "never written to (choose --out outside it)")
    return out


def check_target(out: Path) -> Path:
    """The absolute target of a report; ReportInputError when it may not be written or
    replaced (module docstring)."""
    out = check_writable_folder(out)
    if out.is_dir() and any(out.iterdir()) and not (out / INDEX).is_file():
        raise ReportInputError(out, f"is a folder that holds no report (no {INDEX}); a report "
                                    "replaces its folder whole, so choose a new or empty one")
    return out


def _exchange(a: Path, b: Path) -> bool:
    """Swap two paths atomically (Linux renameat2); False where that is not available."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        renameat2 = libc.renameat2
    except (OSError, AttributeError):
        return False
    done = renameat2(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE)
    if done == 0:
        return True
    code = ctypes.get_errno()
    if code in (errno.ENOSYS, errno.EINVAL, errno.EOPNOTSUPP):
        return False
    raise OSError(code, os.strerror(code), str(b))


@contextlib.contextmanager
def _lock(out: Path) -> Iterator[None]:
    """Hold ``.<name>.lock`` beside the target (flock); ReportInputError when another
    report holds it."""
    path = out.parent / f".{out.name}.lock"
    try:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    except OSError as error:
        raise ReportInputError(out.parent, f"cannot be written ({error.strerror or error})"
                               ) from None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 64, 0).decode(errors="replace").strip() or "?"
            raise ReportInputError(out, f"another hebbrun-report is writing it (pid {holder}); "
                                        "wait for it to end") from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        yield
    finally:
        os.close(fd)  # closing releases the flock


def _remove_leftovers(out: Path) -> None:
    """Temporary folders of earlier reports into ``out`` that were killed (lock held)."""
    for stale in out.parent.glob(f".{out.name}.*.tmp"):
        shutil.rmtree(stale, ignore_errors=True)


@contextlib.contextmanager
def report_folder(out: Path) -> Iterator[Path]:
    """Yield a temporary folder to write a report into; swap it in place of ``out`` when
    the block ends without an exception (module docstring). ReportInputError: the target
    is refused, or another report writes it."""
    out = check_target(out)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise ReportInputError(out.parent, f"cannot be created ({error.strerror or error})"
                               ) from None
    with _lock(out):
        _remove_leftovers(out)
        tmp = out.parent / f".{out.name}.{secrets.token_hex(4)}.tmp"
        tmp.mkdir()
        try:
            yield tmp
            check_target(out)  # still a report folder (or gone) now that it is replaced
            if not out.exists():
                os.rename(tmp, out)
            elif not _exchange(tmp, out):
                old = out.parent / f".{out.name}.{secrets.token_hex(4)}.tmp"
                os.rename(out, old)
                os.rename(tmp, out)
                tmp = old
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
