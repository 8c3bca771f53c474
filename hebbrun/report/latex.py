"""LaTeX of a report table: the tabular from pandas' ``Styler.to_latex``, fitted to the page.

What comes out compiles under plain ``pdflatex`` with ``booktabs``, ``graphicx`` and
``pdflscape`` (:data:`PACKAGES`):

- every cell, header, caption and note is escaped (``_``, ``%``, ``&``, ...) and the file is
  ASCII: the few non-ASCII characters of the report's text (minus sign, plus-minus, square
  root, Greek letters, ...) become LaTeX commands (:func:`ascii_latex`);
- the label is ``tab:<name>`` with ``-`` for anything but letters and digits (no raw
  underscore);
- headers longer than :data:`HEADER_CHARS` wrap onto stacked lines;
- a table is set upright when its estimated width fits :data:`TEXT_WIDTH_PT`, on a landscape
  page when it fits :data:`LANDSCAPE_WIDTH_PT`, and otherwise split into parts that each fit
  a landscape page at :data:`MIN_SCALE`, the leading text columns (metric, arm, ...)
  repeated in every part; a long table is split into parts of rows (:data:`ROWS_UPRIGHT`,
  :data:`ROWS_LANDSCAPE`), since a float cannot break across pages;
- each tabular is shrunk to the line width and to 3/4 of the text height when it is still
  larger (``\\resizebox`` only when needed), so no table runs off the page whatever the
  estimate missed.
"""

from __future__ import annotations

import re
import unicodedata
from collections.abc import Sequence

import pandas as pd

#: the packages a table needs (``\\usepackage{booktabs,graphicx,pdflscape}``)
PACKAGES = ("booktabs", "graphicx", "pdflscape")
#: ``\\textwidth`` and ``\\textheight`` of the article class at 10 pt (letter or A4), in pt
TEXT_WIDTH_PT = 345.0
LANDSCAPE_WIDTH_PT = 550.0
TEXT_HEIGHT_PT = LANDSCAPE_WIDTH_PT
#: average width of a character of a ``\\small`` Computer Modern tabular, and the padding of
#: a column (2 ``\\tabcolsep``), in pt; an estimate, the ``\\resizebox`` guard catches the rest
CHAR_PT = 4.4
COLUMN_PAD_PT = 12.0
#: headers longer than this wrap onto several stacked lines
HEADER_CHARS = 14
#: text cells longer than this wrap in a paragraph column of this width (characters)
WRAP_CHARS = 40
#: a part of a table is shrunk (``\\resizebox``) rather than split down to this scale
MIN_SCALE = 0.75
#: rows per part upright and on a landscape page (a float cannot break across pages)
ROWS_UPRIGHT = 32
ROWS_LANDSCAPE = 16
#: the notes under a table (``\footnotesize``): average character width and line height in pt
#: (an estimate that errs on the large side), and the room a caption and its gaps take
NOTE_CHAR_PT = 4.2
NOTE_LINE_PT = 10.0
CAPTION_PT = 40.0
#: the share of the page height a tabular may take at most, and at least before its notes go
#: into a float of their own
MAX_TABLE_SHARE = 0.75
MIN_TABLE_SHARE = 0.3

_SPECIAL = {
    "\\": r"\textbackslash{}", "&": r"\&", "%": r"\%", "$": r"\$", "#": r"\#", "_": r"\_",
    "{": r"\{", "}": r"\}", "~": r"\textasciitilde{}", "^": r"\textasciicircum{}",
}

#: non-ASCII characters of the report's text and their LaTeX (math in ``\\ensuremath``)
_UNICODE = {
    "\u2212": "-", "\u2013": "--", "\u2014": "---", "\u2010": "-", "\u2011": "-",
    "\u00b1": r"\ensuremath{\pm}", "\u221a": r"\ensuremath{\surd}",
    "\u00b7": r"\ensuremath{\cdot}", "\u22c5": r"\ensuremath{\cdot}",
    "\u00d7": r"\ensuremath{\times}", "\u2264": r"\ensuremath{\leq}",
    "\u2265": r"\ensuremath{\geq}", "\u2248": r"\ensuremath{\approx}",
    "\u2260": r"\ensuremath{\neq}", "\u2192": r"\ensuremath{\rightarrow}",
    "\u221e": r"\ensuremath{\infty}", "\u00b0": r"\ensuremath{^\circ}",
    "\u00b5": r"\ensuremath{\mu}", "\u2018": "`", "\u2019": "'", "\u201c": "``",
    "\u201d": "''", "\u2026": r"\ldots{}", "\u00a0": "~", "\u2009": r"\,",
    "\u202f": r"\,", "\u00e9": r"\'e",
}
_GREEK = re.compile(r"GREEK (SMALL|CAPITAL) LETTER ([A-Z]+)$")
_NO_GREEK_COMMAND = {"omicron": "o", "Omicron": "O", "Alpha": "A", "Beta": "B", "Epsilon": "E",
                     "Zeta": "Z", "Eta": "H", "Iota": "I", "Kappa": "K", "Mu": "M", "Nu": "N",
                     "Rho": "P", "Tau": "T", "Chi": "X"}


def _unicode_to_latex(char: str) -> str:
    if char in _UNICODE:
        return _UNICODE[char]
    match = _GREEK.match(unicodedata.name(char, ""))
    if match:
        name = match.group(2).lower()
        name = name.capitalize() if match.group(1) == "CAPITAL" else name
        name = {"lamda": "lambda", "Lamda": "Lambda", "final": "varsigma"}.get(name, name)
        return _NO_GREEK_COMMAND.get(name, rf"\ensuremath{{\{name}}}")
    folded = unicodedata.normalize("NFKD", char).encode("ascii", "ignore").decode()
    return folded or "?"


def ascii_latex(text: str) -> str:
    """``text`` (already escaped LaTeX) with every non-ASCII character as ASCII LaTeX."""
    return "".join(ch if ord(ch) < 128 else _unicode_to_latex(ch) for ch in text)


_BREAK_AFTER = re.compile(r"(\\_|=|/|\.(?=[A-Za-z]))")


def escape(text: str, breakable: bool = False) -> str:
    """Plain text as ASCII LaTeX: special characters escaped, non-ASCII as commands; with
    ``breakable`` a line may also break after ``_``, ``=``, ``/`` and a dot in a dotted name
    (``arms.raahn.agent.learning_rate`` in a caption)."""
    out = ascii_latex("".join(_SPECIAL.get(ch, ch) for ch in str(text)))
    if breakable:
        out = _BREAK_AFTER.sub(lambda m: m.group(1) + r"\allowbreak{}", out)
    return out


def label(name: str) -> str:
    """``tab:crash-count-summary`` for ``crash_count_summary`` (no raw underscore)."""
    return "tab:" + re.sub(r"[^A-Za-z0-9:.]+", "-", name).strip("-")


def wrap_header(text: str, width: int = HEADER_CHARS) -> list[str]:
    """A header as lines of at most ``width`` characters (longer words stay whole)."""
    lines: list[str] = []
    for word in str(text).split():
        if lines and len(lines[-1]) + 1 + len(word) <= width:
            lines[-1] += " " + word
        else:
            lines.append(word)
    return lines or [""]


def _stacked(lines: list[str]) -> str:
    if len(lines) == 1:
        return escape(lines[0])
    # before a line that starts with "[" (a header "[95% bootstrap]") the break is "\\{}",
    # else LaTeX reads the bracket as the break's optional length
    text = escape(lines[0])
    for line in lines[1:]:
        text += (r" \\{} " if line.startswith("[") else r" \\ ") + escape(line)
    return r"\begin{tabular}[b]{@{}c@{}}" + text + r"\end{tabular}"


def column_width_pt(header: str, cells: Sequence[str]) -> float:
    """Estimated width of a column: its widest header line or cell (a long text cell wraps
    at :data:`WRAP_CHARS`), plus the padding."""
    chars = max([len(x) for x in wrap_header(header)] + [min(len(c), WRAP_CHARS) for c in cells]
                + [1])
    return chars * CHAR_PT + COLUMN_PAD_PT


def column_spec(numeric: bool, cells: Sequence[str]) -> str:
    """``r`` for numbers, ``l`` for short text, a paragraph column for long text."""
    if numeric:
        return "r"
    if max((len(c) for c in cells), default=0) > WRAP_CHARS:
        return f"p{{{WRAP_CHARS * CHAR_PT:.0f}pt}}"
    return "l"


def split_columns(widths: list[float], keys: int, limit: float) -> list[list[int]]:
    """Column indices per part: the first ``keys`` columns in every part, the others in
    order, as many per part as fit ``limit`` (at least one)."""
    lead = list(range(keys))
    base = sum(widths[:keys])
    parts: list[list[int]] = []
    current: list[int] = []
    used = base
    for index in range(keys, len(widths)):
        if current and used + widths[index] > limit:
            parts.append(lead + current)
            current, used = [], base
        current.append(index)
        used += widths[index]
    if current or not parts:
        parts.append(lead + current)
    return parts


def tabular(headers: list[str], rows: list[list[str]], numeric: list[bool]) -> str:
    """The booktabs ``tabular`` of text cells by pandas' Styler (cells and headers escaped;
    long headers stacked)."""
    unique = []
    for header in headers:  # Styler needs distinct column labels
        name = header
        while name in unique:
            name += " "
        unique.append(name)
    frame = pd.DataFrame(rows, columns=unique, dtype=object)
    wrapped = {name: wrap_header(name) for name in unique}
    styler = (frame.style.hide(axis="index")
              .format(escape="latex", na_rep="")
              .format_index(lambda name: _stacked(wrapped[name]), axis=1))
    spec = "".join(column_spec(kind, [str(r[i]) for r in rows])
                   for i, kind in enumerate(numeric))
    return ascii_latex(styler.to_latex(column_format=spec, hrules=True))


def notes_height_pt(notes: list[str], line_width_pt: float) -> float:
    """An upper estimate of the height of ``notes`` set in ``\\footnotesize`` paragraphs on a
    line of ``line_width_pt``."""
    per_line = max(int(line_width_pt / NOTE_CHAR_PT), 1)
    return NOTE_LINE_PT * sum(-(-max(len(note), 1) // per_line) for note in notes)


def _fit(body: str, share: float = MAX_TABLE_SHARE) -> str:
    """Shrink to the line width and to ``share`` of the text height, each only when larger
    (graphicx: ``\\width`` and ``\\totalheight`` are the natural size of the content)."""
    height = f"{share:.2f}\\textheight"
    return (rf"\resizebox*{{!}}{{\ifdim\totalheight>{height} {height}"
            r"\else\totalheight\fi}{%" + "\n"
            r"\resizebox{\ifdim\width>\linewidth\linewidth\else\width\fi}{!}{%" + "\n"
            + body.rstrip("\n") + "%\n}}")


def table_float(name: str, title: str, headers: list[str], rows: list[list[str]],
                numeric: list[bool], notes: list[str], keys: int | None = None) -> str:
    """One or more ``table`` floats of a table (module docstring: upright, landscape or
    split), each with caption, label and the notes under it."""
    widths = [column_width_pt(h, [r[i] for r in rows]) for i, h in enumerate(headers)]
    total = sum(widths)
    if keys is None:  # the leading text columns name a row
        keys = next((i for i, kind in enumerate(numeric) if kind), len(numeric))
        keys = min(keys, max(len(headers) - 1, 0))
    landscape = total > TEXT_WIDTH_PT
    limit = LANDSCAPE_WIDTH_PT / MIN_SCALE
    column_parts = ([list(range(len(headers)))] if total <= limit
                    else split_columns(widths, keys, limit))
    per_part = ROWS_LANDSCAPE if landscape else ROWS_UPRIGHT
    row_parts = [rows[start:start + per_part]
                 for start in range(0, len(rows), per_part)] or [rows]
    parts = [(columns, chunk) for columns in column_parts for chunk in row_parts]
    chunks = []
    for number, (columns, part_rows) in enumerate(parts, start=1):
        caption = escape(title, breakable=True)
        ref = label(name)
        if len(parts) > 1:
            caption += f" (part {number} of {len(parts)})"
            ref += f"-part{number}"
        body = tabular([headers[i] for i in columns],
                       [[r[i] for i in columns] for r in part_rows],
                       [numeric[i] for i in columns])
        # the notes share the last part's page: the tabular gets what they leave, and when
        # that is too little they follow in a float of their own (a float never breaks)
        with_notes = bool(notes) and number == len(parts)
        share, notes_apart = MAX_TABLE_SHARE, False
        if with_notes:
            page_height = TEXT_WIDTH_PT if landscape else TEXT_HEIGHT_PT
            line_width = LANDSCAPE_WIDTH_PT if landscape else TEXT_WIDTH_PT
            free = 1.0 - (notes_height_pt(notes, line_width) + CAPTION_PT) / page_height
            share = min(MAX_TABLE_SHARE, free)
            notes_apart = share < MIN_TABLE_SHARE
            share = MAX_TABLE_SHARE if notes_apart else share
        lines = [r"\begin{table}[htbp]", r"\centering", r"\small",
                 rf"\caption{{{caption}}}", rf"\label{{{ref}}}", _fit(body, share)]
        if with_notes and notes_apart:
            lines += [r"\end{table}", r"\begin{table}[htbp]", r"\footnotesize",
                      rf"\textit{{Notes to Table~\ref{{{ref}}}.}}\par\smallskip"]
        elif with_notes:
            lines.append(r"\par\smallskip\footnotesize")
        if with_notes:
            lines.extend(escape(note, breakable=True) + r"\par" for note in notes)
        lines.append(r"\end{table}")
        chunk = "\n".join(lines)
        if landscape:
            chunk = "\\begin{landscape}\n" + chunk + "\n\\end{landscape}"
        chunks.append(chunk)
    head = (f"% {name}: needs \\usepackage{{{','.join(PACKAGES)}}}"
            + (" (set on a landscape page)" if landscape else "")
            + (f" (split into {len(parts)} parts)" if len(parts) > 1 else ""))
    return head + "\n" + "\n".join(chunks) + "\n"


def figure_float(name: str, image: str, caption: str) -> str:
    """A ``figure`` float of an image beside it, with caption and label ``fig:<name>``."""
    return "\n".join([
        f"% {name}: needs \\usepackage{{graphicx}}",
        r"\begin{figure}[htbp]", r"\centering",
        rf"\includegraphics[width=\linewidth,height=0.8\textheight,keepaspectratio]{{{image}}}",
        rf"\caption{{{escape(caption, breakable=True)}}}",
        rf"\label{{fig:{label(name).removeprefix('tab:')}}}",
        r"\end{figure}"]) + "\n"


def document(inputs: list[str], title: str) -> str:
    """A standalone article that ``\\input``s the given files (``tables/tables.tex``,
    ``figures/figures.tex``)."""
    lines = [r"\documentclass[10pt]{article}",
             *[rf"\usepackage{{{package}}}" for package in PACKAGES],
             rf"\title{{{escape(title)}}}", r"\author{hebbrun-report}", r"\date{}",
             r"\begin{document}", r"\maketitle"]
    lines += [rf"\input{{{name}}}" for name in inputs]
    lines += [r"\end{document}"]
    return "\n".join(lines) + "\n"
