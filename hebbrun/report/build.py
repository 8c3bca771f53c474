"""Assemble a report: tables and figures per pooled sample, written into one folder.

Layout of ``results/reports/<name>/``::

    index.md, index.html  embed everything below, list the runs pooled and what was not used
    tables/<sample>_<table>.{md,csv,tex}
    tables/tables.tex     every table in one LaTeX document (``pdflatex tables.tex``)
    figures/<sample>_<figure>.{png,svg,tex}   (the .tex: the figure float with its caption)
    figures/figures.tex   every figure in one LaTeX document

One section per sample (:mod:`hebbrun.report.pool`): its protocol's own tables and figures
(the :class:`~hebbrun.protocols.base.ProtocolReport` its ``report`` names), else the generic
ones from its contract (:mod:`hebbrun.report.generic`). Then per experiment a sensor
degradation section (when its arms vary a degradation parameter of the suite definitions)
and a tuning section (when its samples differ in config keys: the objective against each),
and the sections a suite's ``sections`` combine from several experiments.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

from hebbrun.core.published import CombinedSection, References, preset_name
from hebbrun.protocols.base import PROTOCOLS, ProtocolReport, report_of
from hebbrun.report import degradation, latex
from hebbrun.report.context import Context, context_for
from hebbrun.report.figures import take_titles
from hebbrun.report.generic import generic_figures, generic_tables
from hebbrun.report.index import write_index
from hebbrun.report.load import Inventory
from hebbrun.report.output import check_target, report_folder
from hebbrun.report.pool import Sample, group_runs, pooled_line
from hebbrun.report.section import FigureEntry, Section
from hebbrun.report.summary_tables import context_notes
from hebbrun.report.tables import write_table
from hebbrun.report.tuning import tuning_section

#: the standalone LaTeX document of every table of a report, in ``tables/``
LATEX_DOCUMENT = "tables.tex"
#: the same for the figures (each figure's float with its caption), in ``figures/``
LATEX_FIGURES = "figures.tex"


def protocol_report(protocol: str | None) -> ProtocolReport:
    """The own report of a registered protocol (empty: the generic section)."""
    from hebbrun.core.registry import load_all  # the protocols and HEBBRUN_PLUGINS'

    load_all()
    cls = PROTOCOLS.get(protocol) if protocol else None
    return report_of(cls) if cls is not None else ProtocolReport()


def _about(sample: Sample, ctx: Context) -> list[str]:
    lines = list(context_notes(sample, ctx))
    if ctx.spec is not None and ctx.spec.description:
        lines.append(f"Published protocol ({ctx.spec.name}): {ctx.spec.description}.")
    for run in sample.superseded:
        lines.append(f"Not pooled: {run.run_id} (same config and root seed {run.root_seed} as "
                     "a newer run: the same random streams).")
    return lines


def build_section(sample: Sample, references: References) -> Section:
    """Tables and figures of one sample (nothing written yet)."""
    ctx = context_for(sample, references)
    section = Section(heading=sample.heading, protocol=sample.protocol, members=sample.members,
                      spec=ctx.spec, about=_about(sample, ctx))
    own = protocol_report(sample.protocol)
    section.tables = (own.tables or generic_tables)(sample, ctx)
    section.figures = (own.figures or generic_figures)(sample, ctx)
    for entry in section.figures:
        entry.name = f"{sample.name}_{entry.name}"
    return section


def degradation_section(samples: list[Sample], references: References) -> Section | None:
    """The sensor degradation figure and table of one experiment's samples that have the
    degradation metric (``definitions.degradation.metric``) in runs.csv."""
    if not samples:
        return None
    block = degradation.settings(context_for(samples[0], references))
    if block is None:
        return None
    metric = str(block["metric"])
    measured = [s for s in samples if metric in s.contract.runs]
    if not measured:
        return None
    contexts = [context_for(s, references) for s in measured]
    ctx = contexts[0]
    found = degradation.sweeps(measured, ctx)
    if not found:
        return None
    experiment = measured[0].experiment
    comparable = all(c.scale.comparable for c in contexts)
    scale_lines = sorted({c.scale.text() for c in contexts})
    if not comparable:
        scale_lines.append(f"The failure threshold ({float(ctx.setting('failure_laps', 9)):g} "
                           "laps) is defined for the published protocol: at this scale the "
                           "shares are not comparable with the claim.")
    section = Section(heading=f"{experiment}: sensor degradation",
                      protocol=measured[0].protocol,
                      members=[r for s in measured for r in s.members], spec=ctx.spec,
                      about=[*(pooled_line(s) + (f" [{s.label}]" if s.label else "")
                               for s in measured), *scale_lines])
    section.claims.append((str(block.get("claim", "")), str(block.get("claim_source", ""))))
    failure = float(ctx.setting("failure_laps", 9))
    stuck = ctx.setting("stuck_laps")
    definitions = degradation.definition_notes(ctx)
    stem = measured[0].name if len(measured) == 1 else experiment
    for sweep in found:
        title = degradation.sweep_title(experiment, sweep, measured)
        slug = sweep.parameter.split(".")[-1]
        notes = [*definitions, *scale_lines]
        if sweep.excluded:
            notes.append("Not in this sweep (another parameter degraded too): "
                         + "; ".join(sweep.excluded) + ".")
        stuck_value = float(stuck) if stuck is not None else None
        section.tables.append(degradation.degradation_table(
            sweep, f"{stem}_degradation_{slug}", title.replace("\n", "; "), notes, failure,
            stuck_value))
        pairs = degradation.compared_pairs(sweep, block.get("compare"))
        section.tables.append(degradation.comparison_table(
            sweep, f"{stem}_degradation_{slug}_tests",
            f"{experiment}: laps, stuck and failure shares compared per cell, {sweep.label}",
            [*scale_lines, *sweep_seed_lines(measured)], failure, stuck_value, pairs))
        caption = (f"Failure share (fewer than {failure:g} laps) and stuck share (fewer than "
                   f"{float(stuck):g} lap) with 95% Clopper-Pearson intervals, and mean laps "
                   f"with the 95% t interval (median as diamonds), per agent against "
                   f"{sweep.label}." if stuck is not None else
                   f"Failure share and mean laps per agent against {sweep.label}.")
        if sweep.thesis is not None and not sweep.categorical:
            caption += f" Dashed line: the thesis protocol ({sweep.thesis})."
        section.figures.append(FigureEntry(
            f"{stem}_degradation_{slug}", caption,
            degradation.degradation_figure(sweep, title, failure,
                                           float(stuck) if stuck is not None else None)))
        section.figures.append(FigureEntry(
            f"{stem}_laps_distribution_{slug}",
            f"The whole laps distribution per agent and {sweep.label}: violins (kernel density "
            "of the runs' laps), the runs as points, the median (diamond) and the quartiles "
            f"(bar); dashed: the failure threshold ({failure:g} laps)"
            + (f", dotted: the stuck threshold ({float(stuck):g} lap)." if stuck is not None
               else "."),
            degradation.distribution_figure(sweep, title.replace(
                "failure in completing laps against", "laps per run against"), failure,
                stuck_value)))
    return section


def sweep_seed_lines(samples: list[Sample]) -> list[str]:
    """What a sweep's comparison pooled: per sample its runs and root seeds."""
    return [pooled_line(s) + (f" [{s.label}]" if s.label else "") for s in samples]


def combined_section(entry: CombinedSection, samples: list[Sample]) -> Section | None:
    """A suite's section over several experiments: the first sample of each listed
    experiment found (a scale suffix such as ``_smoke`` is ignored), built by the named
    protocol's ``combined`` report part; None when none of them is there."""
    first: dict[str, Sample] = {}
    for sample in samples:
        first.setdefault(preset_name(sample.experiment), sample)  # first: the oldest config
    members = [first[name] for name in entry.experiments if name in first]
    if not members:
        return None
    section = Section(heading=entry.heading, protocol=entry.protocol,
                      members=[r for s in members for r in s.members],
                      about=[f"{s.experiment}: {pooled_line(s)}" for s in members])
    build = protocol_report(entry.protocol).combined
    if build is None:
        section.notes.append(f"protocol {entry.protocol!r} has no combined report part "
                             "(its ProtocolReport.combined)")
        return section
    section.tables, section.figures = build(members)
    return section


def build_sections(samples: list[Sample], references: References) -> list[Section]:
    """Every sample's section, then the experiment-wide degradation and tuning sections,
    then the suites' combined sections."""
    sections: list[Section] = []
    by_experiment: dict[str, list[Sample]] = {}
    for sample in samples:
        by_experiment.setdefault(sample.experiment, []).append(sample)
    for experiment_samples in by_experiment.values():
        sections.extend(build_section(s, references) for s in experiment_samples)
        for extra in (degradation_section(experiment_samples, references),
                      tuning_section(experiment_samples, references)):
            if extra is not None:
                sections.append(extra)
    for suite in references.suites:
        for entry in suite.sections:
            combined = combined_section(entry, samples)
            if combined is not None:
                sections.append(combined)
    for section in sections:
        mark_edited(section)
    return sections


def mark_edited(section: Section) -> None:
    """Say in the section and under each of its tables which of its runs have CSVs that are
    not the ones the run wrote (read with --allow-edited; hebbrun.report.verify)."""
    edited = [f"{run.run_id}: {line}" for run in section.members for line in run.edited]
    if not edited:
        return
    note = "EDITED: built from CSVs that are not the ones the runs wrote: " + "; ".join(edited)
    section.notes.insert(0, note)
    for table in section.tables:
        table.title = f"{table.title} (edited)"
        table.notes.insert(0, note)


def save_figure(entry: FigureEntry, out_dir: Path, titles: bool = False) -> dict[str, Path]:
    """Write PNG and SVG of a figure (SVG without a date, so reruns give the same file).
    Without ``titles`` the figure's title is taken out of the image into ``entry.title``
    (the caption prints it; :func:`hebbrun.report.figures.take_titles`)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    title = take_titles(entry.figure, keep=titles)
    entry.title = "" if titles else title
    paths = {"png": out_dir / f"{entry.name}.png", "svg": out_dir / f"{entry.name}.svg"}
    entry.figure.savefig(paths["png"])
    # A fixed hash salt makes the SVG element ids (random otherwise) reproducible.
    with matplotlib.rc_context({"svg.hashsalt": "hebbrun-report"}):
        entry.figure.savefig(paths["svg"], metadata={"Date": None})
    return paths


def build_report(
    inventory: Inventory,
    out_dir: Path,
    references: References,
    title: str,
    problems: list[str] | None = None,
    expected_missing: list[str] | None = None,
    titles: bool = False,
) -> Path:
    """Pool the complete runs, render every sample into ``out_dir``, write ``index.md`` and
    ``index.html``; returns the path of index.md.

    Args:
        inventory: the runs from :func:`hebbrun.report.load.collect`.
        out_dir: the report folder: created, or replaced whole (a previous report's).
        references: published values, definitions and the suites' combined sections.
        title: heading of the index.
        problems: lines for the "not used or missing" list (e.g. a suite's failed runs).
        expected_missing: experiments a suite wanted that have no results (listed first).
        titles: keep the figures' titles in the images (default: in the captions only, as a
            paper sets them).
    """
    out_dir = check_target(Path(out_dir))  # ReportInputError before anything is built
    sections = build_sections(group_runs(inventory.runs), references)
    missing = [*(problems or []), *inventory.not_used_lines()]
    # written beside out_dir and swapped in whole (hebbrun.report.output); the index's
    # links are relative, so they hold in the swapped-in folder
    with report_folder(out_dir) as staging:
        tex, figures = [], []
        for section in sections:
            for table in section.tables:
                tex.append(write_table(table, staging / "tables")["tex"].name)
            for entry in section.figures:
                save_figure(entry, staging / "figures", titles)
                (staging / "figures" / f"{entry.name}.tex").write_text(
                    latex.figure_float(entry.name, f"{entry.name}.png", entry.full_caption))
                figures.append(f"{entry.name}.tex")
        # every table (figure) in one document: ``pdflatex tables.tex`` in tables/ (figures/)
        if tex:
            (staging / "tables" / LATEX_DOCUMENT).write_text(latex.document(tex, title))
        if figures:
            (staging / "figures" / LATEX_FIGURES).write_text(latex.document(figures, title))
        write_index(staging, title, sections, missing, expected_missing or [],
                    links_from=out_dir)
    return out_dir / "index.md"
