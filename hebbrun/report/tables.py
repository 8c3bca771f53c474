"""A small table type and its Markdown, CSV and LaTeX writers.

Numbers are kept unrounded in the table; the Markdown and LaTeX writers round per column,
the CSV writer keeps full precision (it is for further analysis, not for reading).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from hebbrun.report import latex


@dataclass(frozen=True)
class Column:
    """A table column: row key, printed header and decimals (None: print as text)."""

    key: str
    header: str
    decimals: int | None = None


@dataclass
class Table:
    """A titled table with rows of plain values and notes printed under it."""

    name: str
    title: str
    columns: list[Column]
    rows: list[dict[str, Any]] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    def frame(self) -> pd.DataFrame:
        """The rows as a DataFrame with the column keys in order (missing cells NaN)."""
        return pd.DataFrame(
            [{c.key: row.get(c.key) for c in self.columns} for row in self.rows],
            columns=[c.key for c in self.columns],
        )


def _is_missing(value: Any) -> bool:
    if value is None:
        return True
    try:
        return bool(pd.isna(value))
    except (TypeError, ValueError):
        return False


def format_cell(value: Any, decimals: int | None) -> str:
    """A cell as printed: blank when missing, thousands separators for large integers."""
    if _is_missing(value):
        return ""
    if decimals is None or isinstance(value, str):
        return str(value)
    number = float(value)
    if math.isinf(number):
        return "inf" if number > 0 else "-inf"
    if round(number, decimals) == 0:
        number = 0.0  # no "-0.000" from float noise in a difference
    if decimals == 0:
        return f"{number:,.0f}"
    return f"{number:.{decimals}f}"


def to_markdown(table: Table) -> str:
    """GitHub Markdown: a bold title line, the pipe table and the notes as a list."""
    header = "| " + " | ".join(c.header for c in table.columns) + " |"
    rule = "|" + "|".join(
        "---:" if c.decimals is not None else "---" for c in table.columns
    ) + "|"
    lines = [f"**{table.title}**", "", header, rule]
    for row in table.rows:
        cells = [format_cell(row.get(c.key), c.decimals).replace("|", "\\|") for c in table.columns]
        lines.append("| " + " | ".join(cells) + " |")
    if not table.rows:
        lines.append("| " + " | ".join("" for _ in table.columns) + " |")
    if table.notes:
        lines.append("")
        lines.extend(f"- {note}" for note in table.notes)
    return "\n".join(lines) + "\n"


def latex_escape(text: str) -> str:
    """Escape LaTeX's special characters in plain text (ASCII out: :mod:`hebbrun.report.latex`)."""
    return latex.escape(text)


def to_latex(table: Table) -> str:
    """``table`` floats with a booktabs tabular made by pandas' Styler, ASCII, upright,
    landscape or split into parts by width (:mod:`hebbrun.report.latex`; needs
    ``\\usepackage{booktabs,graphicx,pdflscape}``)."""
    rows = [[format_cell(row.get(c.key), c.decimals) for c in table.columns]
            for row in table.rows]
    return latex.table_float(table.name, table.title, [c.header for c in table.columns], rows,
                             [c.decimals is not None for c in table.columns], table.notes)


def write_table(table: Table, out_dir: Path) -> dict[str, Path]:
    """Write ``<name>.md``, ``<name>.csv`` and ``<name>.tex`` into ``out_dir``."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = {
        "md": out_dir / f"{table.name}.md",
        "csv": out_dir / f"{table.name}.csv",
        "tex": out_dir / f"{table.name}.tex",
    }
    paths["md"].write_text(to_markdown(table))
    table.frame().to_csv(paths["csv"], index=False)
    paths["tex"].write_text(to_latex(table))
    return paths
