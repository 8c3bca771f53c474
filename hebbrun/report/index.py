"""``index.md`` and ``index.html``: the report's front page, embedding its tables and figures.

It lists what the report is built from (every pooled run folder with its root seed, status
and git commit), what was found but not used, and per section what was pooled and at which
scale. No timestamps: the same CSVs give the same pages.
"""

from __future__ import annotations

import os
from pathlib import Path

from hebbrun.report.document import (
    Block,
    Bullets,
    Grid,
    Heading,
    Image,
    Paragraph,
    TableBlock,
    to_html,
    to_markdown,
)
from hebbrun.report.section import Section


def missing_lines(problems: list[str], expected_missing: list[str]) -> list[str]:
    """The "not used or missing" list: suite experiments without results, then the rest."""
    lines = [f"experiment `{name}`: no results" for name in expected_missing]
    lines.extend(problems)
    return lines


def manifest_commit(manifest: dict) -> tuple[str, bool]:
    """(git commit, dirty flag) of a manifest: ``{"git": {"commit", "dirty"}}`` as the runner
    writes it, or flat ``git_commit`` / ``dirty`` keys."""
    git = manifest.get("git") if isinstance(manifest.get("git"), dict) else {}
    commit = str(git.get("commit") or manifest.get("git_commit") or "")
    return commit, bool(git.get("dirty", manifest.get("dirty", False)))


def _relative(path: Path, start: Path) -> str:
    """``path`` relative to the report when both are in one results tree, else absolute."""
    path, start = Path(path).resolve(), Path(start).resolve()
    if start.parent.parent in path.parents:
        return Path(os.path.relpath(path, start)).as_posix()
    return path.as_posix()


def index_blocks(out_dir: Path, title: str, sections: list[Section], problems: list[str],
                 expected_missing: list[str]) -> list[Block]:
    """The content of the front page."""
    blocks: list[Block] = [Heading(1, title)]
    missing = missing_lines(problems, expected_missing)
    if not sections:
        blocks.append(Paragraph("No results to report."))
    if missing:
        blocks += [Heading(2, "Not used or missing"), Bullets(missing)]
    rows, seen = [], set()
    for section in sections:
        for run in section.members:
            if run.path in seen:
                continue
            seen.add(run.path)
            commit, dirty = manifest_commit(run.manifest)
            rows.append([section.heading, run.run_id, str(run.root_seed), str(run.protocol),
                         run.status + (" (edited)" if run.edited else ""),
                         commit[:10] + (" (dirty)" if dirty else ""),
                         f"`{_relative(run.path, out_dir)}`"])
    if rows:
        blocks += [Heading(2, "Runs pooled"),
                   Grid(["section", "run id", "root seed", "protocol", "status", "git commit",
                         "path"], rows)]
    for section in sections:
        blocks.append(Heading(2, section.heading))
        blocks += [Paragraph(line, "italic") for line in section.about]
        blocks += [Paragraph(note, "quote") for note in section.notes]
        for claim, source in section.claims:
            blocks.append(Paragraph(f"Claim tested: \"{claim}\" ({source})", "quote"))
        for table in section.tables:
            blocks.append(TableBlock(table, [("CSV", f"tables/{table.name}.csv"),
                                             ("LaTeX", f"tables/{table.name}.tex")]))
        for entry in section.figures:
            blocks.append(Image(f"figures/{entry.name}.png", entry.caption,
                                [("SVG", f"figures/{entry.name}.svg")]))
    return blocks


def write_index(
    out_dir: Path,
    title: str,
    sections: list[Section],
    problems: list[str],
    expected_missing: list[str],
    links_from: Path | None = None,
) -> Path:
    """Write ``out_dir/index.md`` and ``out_dir/index.html``; returns the Markdown path.
    ``links_from``: the folder the index will be read in (paths to runs are relative to
    it; default ``out_dir``)."""
    blocks = index_blocks(links_from or out_dir, title, sections, problems, expected_missing)
    path = Path(out_dir) / "index.md"
    path.write_text(to_markdown(blocks))
    (Path(out_dir) / "index.html").write_text(to_html(blocks, title))
    return path
