"""The report's front page as a list of blocks, rendered to Markdown and to HTML.

``index.md`` and ``index.html`` are made from the same blocks, so they say the same. The
HTML is one self-contained file (inline CSS, no script) that shows in any browser from the
file system; figures stay files beside it (``figures/*.png``), linked relatively. Inline
markup: text between backticks is code; nothing else is interpreted. Headings carry the
anchor GitHub gives them (:func:`slug`), so the table of contents (:class:`Contents`) links
the same sections in both.
"""

from __future__ import annotations

import html
import re
from dataclasses import dataclass, field

from hebbrun.report.tables import Table, format_cell
from hebbrun.report.tables import to_markdown as table_markdown


@dataclass
class Heading:
    level: int
    text: str
    #: the id the heading is linked by (``#<anchor>``); empty: none
    anchor: str = ""


@dataclass
class Link:
    """A grid cell that links: shown ``text``, relative ``href``."""

    text: str
    href: str


@dataclass
class Contents:
    """A table of contents: (text, anchor) of each entry."""

    entries: list[tuple[str, str]]


@dataclass
class Paragraph:
    text: str
    #: ``plain``, ``italic`` or ``quote``
    style: str = "plain"


@dataclass
class Bullets:
    items: list[str]


@dataclass
class Grid:
    """A plain table of text cells (the list of runs)."""

    header: list[str]
    rows: list[list[str | Link]]


@dataclass
class TableBlock:
    table: Table
    #: (label, relative href) shown under the table
    links: list[tuple[str, str]] = field(default_factory=list)


@dataclass
class Image:
    src: str
    caption: str
    links: list[tuple[str, str]] = field(default_factory=list)


Block = Heading | Paragraph | Bullets | Grid | TableBlock | Image | Contents


def slug(text: str, taken: set[str] | None = None) -> str:
    """The anchor GitHub gives a Markdown heading: lower case, punctuation dropped, spaces
    as ``-``; ``-1``, ``-2``, ... after one already in ``taken`` (which it joins)."""
    base = re.sub(r"[^\w\- ]", "", text.strip().lower()).replace(" ", "-")
    anchor, number = base, 0
    while taken is not None and anchor in taken:
        number += 1
        anchor = f"{base}-{number}"
    if taken is not None:
        taken.add(anchor)
    return anchor


def _md_cell(cell: str | Link) -> str:
    if isinstance(cell, Link):
        return f"[{cell.text.replace('|', '/')}]({_md_href(cell.href)})"
    return cell.replace("|", "\\|")


def _md_href(href: str) -> str:
    """A link target as Markdown takes it (spaces and parentheses encoded)."""
    return href.replace(" ", "%20").replace("(", "%28").replace(")", "%29")


def _md_links(links: list[tuple[str, str]]) -> str:
    return " · ".join(f"[{label}]({href})" for label, href in links)


def to_markdown(blocks: list[Block]) -> str:
    """GitHub-flavoured Markdown of the blocks."""
    lines: list[str] = []
    for block in blocks:
        if isinstance(block, Heading):
            lines += ["#" * block.level + " " + block.text, ""]
        elif isinstance(block, Paragraph):
            text = {"italic": f"*{block.text}*", "quote": f"> {block.text}"}.get(block.style,
                                                                                  block.text)
            lines += [text, ""]
        elif isinstance(block, Bullets):
            lines += [f"- {item}" for item in block.items] + [""]
        elif isinstance(block, Contents):
            lines += [f"- [{text}](#{anchor})" for text, anchor in block.entries] + [""]
        elif isinstance(block, Grid):
            lines.append("| " + " | ".join(block.header) + " |")
            lines.append("|" + "|".join("---" for _ in block.header) + "|")
            lines += ["| " + " | ".join(_md_cell(c) for c in row) + " |" for row in block.rows]
            lines.append("")
        elif isinstance(block, TableBlock):
            lines.append(table_markdown(block.table))
            if block.links:
                lines += [_md_links(block.links), ""]
        elif isinstance(block, Image):
            lines += [f"![{block.caption}]({block.src})", ""]
            lines += [f"*{block.caption}* {_md_links(block.links)}".rstrip(), ""]
    return "\n".join(lines).rstrip() + "\n"


def _inline(text: str) -> str:
    """Escaped text with `code` spans."""
    parts = re.split(r"`([^`]*)`", text)
    out = []
    for index, part in enumerate(parts):
        escaped = html.escape(part)
        out.append(f"<code>{escaped}</code>" if index % 2 else escaped)
    return "".join(out)


def _html_cell(cell: str | Link) -> str:
    if isinstance(cell, Link):
        return f'<a href="{html.escape(cell.href)}"><code>{html.escape(cell.text)}</code></a>'
    return _inline(cell)


def _html_links(links: list[tuple[str, str]]) -> str:
    return " · ".join(f'<a href="{html.escape(href)}">{html.escape(label)}</a>'
                      for label, href in links)


STYLE = """
body { font-family: system-ui, -apple-system, "Segoe UI", sans-serif; margin: 2rem auto;
       max-width: 72rem; padding: 0 1rem; color: #222; line-height: 1.45; }
h1, h2, h3 { line-height: 1.2; }
table { border-collapse: collapse; margin: 0.5rem 0; font-size: 0.85rem; }
th, td { border: 1px solid #ccc; padding: 0.2rem 0.45rem; vertical-align: top; }
th { background: #f3f3f3; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
caption { caption-side: top; text-align: left; font-weight: 600; padding: 0.3rem 0; }
blockquote { border-left: 4px solid #bbb; margin: 0.6rem 0; padding: 0.2rem 0.8rem;
             color: #444; background: #fafafa; }
figure { margin: 1rem 0; }
figure img { max-width: 100%; height: auto; border: 1px solid #eee; }
figcaption { font-style: italic; font-size: 0.9rem; }
ul.notes { font-size: 0.85rem; color: #444; }
code { background: #f3f3f3; padding: 0 0.2rem; }
nav.contents { background: #fafafa; border: 1px solid #eee; padding: 0.3rem 1rem;
               font-size: 0.9rem; }
nav.contents ul { margin: 0.3rem 0; padding-left: 1.2rem; }
"""


def _table_html(table: Table) -> list[str]:
    lines = ["<table>", f"<caption>{_inline(table.title)}</caption>", "<thead><tr>"]
    lines += [f"<th>{_inline(c.header)}</th>" for c in table.columns]
    lines.append("</tr></thead><tbody>")
    for row in table.rows:
        cells = []
        for column in table.columns:
            text = html.escape(format_cell(row.get(column.key), column.decimals))
            kind = ' class="num"' if column.decimals is not None else ""
            cells.append(f"<td{kind}>{text}</td>")
        lines.append("<tr>" + "".join(cells) + "</tr>")
    lines.append("</tbody></table>")
    if table.notes:
        lines.append('<ul class="notes">')
        lines += [f"<li>{_inline(note)}</li>" for note in table.notes]
        lines.append("</ul>")
    return lines


def to_html(blocks: list[Block], title: str) -> str:
    """A complete, self-contained HTML5 page of the blocks."""
    lines = ["<!DOCTYPE html>", '<html lang="en">', "<head>", '<meta charset="utf-8">',
             f"<title>{html.escape(title)}</title>", f"<style>{STYLE}</style>", "</head>",
             "<body>"]
    for block in blocks:
        if isinstance(block, Heading):
            anchor = f' id="{html.escape(block.anchor)}"' if block.anchor else ""
            lines.append(f"<h{block.level}{anchor}>{_inline(block.text)}</h{block.level}>")
        elif isinstance(block, Paragraph):
            if block.style == "quote":
                lines.append(f"<blockquote>{_inline(block.text)}</blockquote>")
            elif block.style == "italic":
                lines.append(f"<p><em>{_inline(block.text)}</em></p>")
            else:
                lines.append(f"<p>{_inline(block.text)}</p>")
        elif isinstance(block, Bullets):
            lines += ["<ul>", *[f"<li>{_inline(item)}</li>" for item in block.items], "</ul>"]
        elif isinstance(block, Contents):
            lines += ['<nav class="contents"><ul>',
                      *[f'<li><a href="#{html.escape(anchor)}">{_inline(text)}</a></li>'
                        for text, anchor in block.entries], "</ul></nav>"]
        elif isinstance(block, Grid):
            lines += ["<table>", "<thead><tr>",
                      *[f"<th>{html.escape(h)}</th>" for h in block.header],
                      "</tr></thead><tbody>"]
            lines += ["<tr>" + "".join(f"<td>{_html_cell(c)}</td>" for c in row) + "</tr>"
                      for row in block.rows]
            lines.append("</tbody></table>")
        elif isinstance(block, TableBlock):
            lines += _table_html(block.table)
            if block.links:
                lines.append(f"<p>{_html_links(block.links)}</p>")
        elif isinstance(block, Image):
            lines += ["<figure>",
                      f'<img src="{html.escape(block.src)}" alt="{html.escape(block.caption)}">',
                      f"<figcaption>{_inline(block.caption)} {_html_links(block.links)}"
                      "</figcaption>", "</figure>"]
    lines += ["</body>", "</html>"]
    return "\n".join(lines) + "\n"
