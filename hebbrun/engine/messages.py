"""Error lines that stay one short line, whatever they carry.

Every error hebbrun prints, stores in a manifest (``error``) or logs to run.log is one line
(``hebbrun: error: <field or file>: <problem>``). What a message carries can be large: the
seeds of a batch of 50,000 repeats, an exception text with newlines, a value typed on the
command line. :func:`one_line` folds any text into one bounded line and :func:`seed_list`
names many seeds by their first and last and how many, so no message grows with a run.
"""

from __future__ import annotations

from collections.abc import Sequence

#: the longest error line (characters) hebbrun prints or stores; longer ones are cut with a
#: note of how much was left out
MAX_LINE = 600
#: seeds named one by one in a message; more are named by the first and the last
MAX_SEEDS = 4


def one_line(text: str, limit: int = MAX_LINE) -> str:
    """``text`` as one line (its lines joined by one space, control characters escaped) of
    at most ``limit`` characters (cut in the middle, saying how many were left out)."""
    line = " ".join(part.strip() for part in str(text).splitlines() if part.strip())
    # a control character typed on the command line or read from a file is shown as its
    # escape: printed raw it would move the cursor, recolour or retitle the terminal
    line = "".join(ch if ch.isprintable() else repr(ch)[1:-1] for ch in line)
    if len(line) <= limit:
        return line
    note = f" [... {len(line) - limit:,} characters left out ...] "
    keep = max(0, limit - len(note))
    head, tail = keep * 2 // 3, keep - keep * 2 // 3
    return line[:head] + note + (line[len(line) - tail:] if tail else "")


def seed_list(seeds: Sequence[str]) -> str:
    """``seeds a, b`` for a few, ``50,000 seeds a ... z`` for many (first and last)."""
    seeds = list(seeds)
    if len(seeds) <= MAX_SEEDS:
        return f"seeds {', '.join(seeds)}"
    return f"{len(seeds):,} seeds {seeds[0]} ... {seeds[-1]}"


def spans(values: Sequence[int]) -> str:
    """``0-2, 5, 7-8`` for [0, 1, 2, 5, 7, 8] (sorted, distinct values)."""
    parts, start = [], None
    for i, value in enumerate(values):
        if start is None:
            start = value
        if i + 1 == len(values) or values[i + 1] != value + 1:
            parts.append(f"{start}" if start == value else f"{start}-{value}")
            start = None
    return ", ".join(parts)
