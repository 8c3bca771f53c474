"""What a report shows: sections of tables and figures (built by :mod:`hebbrun.report.build`,
written by :mod:`hebbrun.report.index`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from matplotlib.figure import Figure

from hebbrun.report.tables import Table


@dataclass
class FigureEntry:
    """A rendered figure: file stem, caption and the Figure (closed after saving)."""

    name: str
    caption: str
    figure: Figure


@dataclass
class Section:
    """What the report shows for one sample (or one analysis across samples)."""

    heading: str
    protocol: str | None
    #: the run folders it is made from (``hebbrun.report.load.RunData``)
    members: list[Any]
    spec: Any = None
    #: what the section pooled and at which scale (shown first)
    about: list[str] = field(default_factory=list)
    tables: list[Table] = field(default_factory=list)
    figures: list[FigureEntry] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    #: (claim, source) quoted beside the figures
    claims: list[tuple[str, str]] = field(default_factory=list)
