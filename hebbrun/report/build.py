"""Assemble a report: tables and figures per pooled sample, written into one folder.

Layout of ``results/reports/<name>/``::

    index.md, index.html  embed everything below, list the runs pooled and what was not used
    tables/<sample>_<table>.{md,csv,tex}
    figures/<sample>_<figure>.{png,svg}

One section per sample (:mod:`hebbrun.report.pool`), then per experiment a sensor
degradation section (when its arms vary a degradation parameter of the suite definitions)
and a sweep section (when its samples differ in config keys: the objective against each).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import matplotlib
import pandas as pd
from matplotlib.figure import Figure

from hebbrun.core.published import ExperimentSpec, References
from hebbrun.core.scale import check_scale
from hebbrun.report import degradation, figures, tune, versus
from hebbrun.report.index import write_index
from hebbrun.report.load import Inventory, RunData
from hebbrun.report.metrics import (
    STUCK,
    TABLE_BUILDERS,
    Context,
    completed_episodes,
    completed_runs,
    context_notes,
    optimum_reward,
    values_text,
    with_flags,
)
from hebbrun.report.pool import Sample, group_runs, pooled_line
from hebbrun.report.sweep_tables import published_sweep, sweep_checkpoints
from hebbrun.report.tables import Table, write_table


@dataclass
class FigureEntry:
    """A rendered figure: file stem, caption and the Figure (closed after saving)."""

    name: str
    caption: str
    figure: Figure


@dataclass
class Section:
    """What the report shows for one sample (or one experiment-wide analysis)."""

    heading: str
    protocol: str | None
    members: list[RunData]
    spec: ExperimentSpec | None = None
    #: what the section pooled and at which scale (shown first)
    about: list[str] = field(default_factory=list)
    tables: list[Table] = field(default_factory=list)
    figures: list[FigureEntry] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    #: (claim, source) quoted beside the figures
    claims: list[tuple[str, str]] = field(default_factory=list)


def context_for(sample: Sample, references: References) -> Context:
    """The suite entry, the scale check and the definitions for one sample."""
    spec = references.spec_for(sample.experiment, sample.protocol)
    definitions = {**references.definitions, **(spec.definitions if spec else {})}
    scale = check_scale(spec, sample.flat_config, sample.arm_configs(), sample.runs_per_arm())
    return Context(spec=spec, scale=scale, definitions=definitions)


def _published_means(ctx: Context, metric: str) -> dict[str, float]:
    """Single-arm published means of ``metric`` at the published scale (box plot markers)."""
    if not ctx.comparable:
        return {}
    return {p.arms[0]: p.value for p in ctx.spec.published
            if p.metric == metric and p.statistic == "mean" and len(p.arms) == 1}


def _published_value(ctx: Context, metric: str) -> float | None:
    means = list(_published_means(ctx, metric).values())
    return means[0] if means else None


def _runs(sample: Sample) -> pd.DataFrame:
    frame = completed_runs(sample)
    return frame if not frame.empty else pd.DataFrame(columns=["arm", "repeat"])


def _per_arm(sample: Sample) -> str:
    counts = sorted(set(sample.runs_per_arm().values()))
    return values_text(counts) + " runs per arm"


def _learning(sample: Sample) -> str:
    return "learning off" if sample.flat_config.get("protocol.learning") is False \
        else "learning on"


def laps_figures(sample: Sample, ctx: Context) -> list[FigureEntry]:
    """laps: laps per run per arm (sec. 2-2-4 values marked at the published scale)."""
    ticks = values_text(_runs(sample).get("ticks", []), "ticks")
    return [
        FigureEntry("laps_box", f"Laps per run in {ticks} with {_learning(sample)} "
                                f"({_per_arm(sample)}).",
                    figures.laps_box_plot(
                        _runs(sample), "laps",
                        f"Laps per run, {ticks}, {_learning(sample)} (MSc sec. 2-2-4)",
                        "laps completed per run (laps)",
                        published=_published_means(ctx, "laps"))),
        _diagnostics(sample),
    ]


def train_eval_figures(sample: Sample, ctx: Context) -> list[FigureEntry]:
    """train_eval: evaluation laps per arm and the diagnostics traces."""
    episodes = completed_episodes(sample)
    evaluation = values_text(episodes.loc[episodes.get("phase", pd.Series(dtype=str))
                                          == "eval", "ticks"] if "phase" in episodes else [],
                             "ticks")
    return [
        FigureEntry("eval_laps_box", f"Laps in the evaluation phase ({evaluation}, learning "
                                     f"off; {_per_arm(sample)}).",
                    figures.laps_box_plot(
                        _runs(sample), "eval_laps",
                        f"Laps in {evaluation} after training, learning off (MSc sec. 2-2-4)",
                        "laps in the evaluation phase (laps)",
                        published=_published_means(ctx, "eval_laps"))),
        _diagnostics(sample),
    ]


def convergence_figures(sample: Sample, ctx: Context) -> list[FigureEntry]:
    """convergence: MSc Fig. 5-1 (median + IQR, mean + t CI, last-episode strip plot)."""
    optimum = optimum_reward(sample, ctx)
    runs, rules, notes = with_flags(sample, ctx)
    column = f"{STUCK}_final_mean_reward"
    stuck = (runs[["arm", "repeat", column]].rename(columns={column: "stuck"})
             if column in runs else None)
    episodes = completed_episodes(sample)
    count = values_text(runs.get("episodes", []))
    ticks = values_text(episodes.get("ticks", []), "ticks")
    stuck_text = notes[0] if notes else "no stuck definition (definitions.stuck_blocked_share)"
    return [
        FigureEntry("fig5-1_convergence",
                    f"Mean particular reward r_k per episode, {count} episodes of {ticks} "
                    f"({_per_arm(sample)}; mirrors MSc Fig. 5-1). Left: median with the "
                    "interquartile band (solid), mean with its 95% t interval (dashed); the "
                    "black line is the optimum of eq. 5-1. Right: each run's last episode, "
                    f"stuck runs as red crosses. {stuck_text}",
                    figures.global_reward_convergence(
                        episodes, optimum=optimum,
                        published=_published_value(ctx, "final_mean_reward"), stuck=stuck,
                        title=f"Global-reward convergence, {count} episodes x {ticks} "
                              "(mirrors MSc Fig. 5-1)")),
        _diagnostics(sample),
    ]


def crash_count_figures(sample: Sample, ctx: Context) -> list[FigureEntry]:
    """crash_count: MSc Figs. 5-2 and 5-3 and the diagnostics traces."""
    threshold = ctx.setting("threshold_laps")
    min_ticks = values_text([sample.flat_config.get("protocol.min_ticks")], "ticks")
    per_arm = _per_arm(sample)
    published_threshold = float(threshold) if threshold is not None and ctx.comparable else None
    return [
        FigureEntry("fig5-2_crashes",
                    f"Mean crashes per episode with the 95% t interval ({per_arm}; runs that "
                    "succeeded count 0), and the share of runs still training (MSc Fig. 5-2).",
                    figures.crashes_per_episode(
                        completed_episodes(sample),
                        title=f"Mean crashes per episode during training, {per_arm} "
                              "(mirrors MSc Fig. 5-2)",
                        episode_label=f"episode (>= {min_ticks}; ends at the first later "
                                      "crash)")),
        FigureEntry("fig5-3_final_laps",
                    f"Laps of the first crash-free episode per run ({per_arm}; MSc Fig. 5-3).",
                    figures.laps_box_plot(
                        _runs(sample), "final_laps",
                        "Final laps after learning not to crash (mirrors MSc Fig. 5-3)",
                        "laps in the crash-free final episode (laps)",
                        threshold=published_threshold,
                        threshold_label=f"satisfactory threshold {published_threshold:g} "
                                        "(MSc 5-1-2)" if published_threshold else "",
                        published=_published_means(ctx, "final_laps"))),
        _diagnostics(sample),
    ]


def cartpole_figures(sample: Sample, ctx: Context) -> list[FigureEntry]:
    """cartpole_solve: learning curves (return per episode, running mean of the window)."""
    window = int(sample.flat_config.get("protocol.window") or 100)
    threshold = float(sample.flat_config.get("protocol.threshold") or 195.0)
    return [FigureEntry(
        "cartpole_learning",
        f"Return per episode and its mean over the last {window} episodes (solved at "
        f"{threshold:g}; {_per_arm(sample)}).",
        figures.cartpole_learning_curves(
            completed_episodes(sample), window=window, solve_return=threshold,
            published_episodes=_published_value(ctx, "episodes_to_solve")))]


def angle_sweep_figures(sample: Sample, ctx: Context) -> list[FigureEntry]:
    """angle_sweep: BSc Figs. 10-13 and the accuracy per checkpoint; the thesis's values
    beside ours only at the published scale."""
    ours = sweep_checkpoints(sample)
    spec = ctx.spec if ctx.comparable else None
    thesis, _ = published_sweep(spec, "published_checkpoints")
    overall, _ = published_sweep(spec, "published_overall")
    last = (ours.loc[ours.groupby(["arm", "repeat"])["episodes"].idxmax()]
            if not ours.empty else ours)

    def per_pair(frame: pd.DataFrame, column: str) -> dict[tuple[float, float], float]:
        if frame.empty:
            return {}
        means = frame.groupby(["theta", "phi"], sort=False)[column].mean()
        return {pair: float(v) for pair, v in means.items()}

    return [
        FigureEntry("fig10_reward", "Cumulative reward per checkpoint and start pair "
                    "(BSc Fig. 10); units differ, hence two panels.",
                    figures.ppo_reward_aggregation(ours, thesis)),
        FigureEntry("fig11_time", "Wall time per checkpoint and start pair (BSc Fig. 11).",
                    figures.ppo_checkpoint_comparison(
                        ours, thesis, "time_min", "time_min",
                        "wall-clock training time (min, log scale)",
                        "PPO time aggregation per start pair (mirrors BSc Fig. 11)",
                        log_y=True)),
        FigureEntry("accuracy", "Evaluation accuracy per checkpoint (ours) beside the BSc "
                    "Table 6 accuracy; definitions differ (see Table 6 notes).",
                    figures.ppo_checkpoint_comparison(
                        ours, thesis, "eval_accuracy", "accuracy", "accuracy (%)",
                        "PPO accuracy per start pair (BSc Table 6 accuracy column)")),
        FigureEntry("fig12_cumulative", "Cumulative reward at the last checkpoint per start "
                    "pair (BSc Fig. 12); ours on the left axis, the BSc's on the right.",
                    figures.ppo_per_pair_bars(
                        per_pair(last, "cumulative_reward"), per_pair(overall, "reward"),
                        "ours: cumulative return (balanced steps)",
                        "BSc: cumulative reward (balanced games)",
                        "PPO cumulative reward per start pair (mirrors BSc Fig. 12)")),
        FigureEntry("fig13_total_time", "Total training time per start pair (BSc Fig. 13).",
                    figures.ppo_per_pair_bars(
                        per_pair(last, "time_min"), per_pair(overall, "time_min"),
                        "total wall-clock time (min)", None,
                        "PPO total time per start pair (mirrors BSc Fig. 13)")),
    ]


def _diagnostics(sample: Sample) -> FigureEntry:
    return FigureEntry("diagnostics", "Weight norms and modulation per episode (diagnostics "
                       "columns of episodes.csv).",
                       figures.diagnostics_traces(completed_episodes(sample),
                                                  sample.heading))


FIGURE_BUILDERS: dict[str, Callable[[Sample, Context], list[FigureEntry]]] = {
    "laps": laps_figures,
    "train_eval": train_eval_figures,
    "convergence": convergence_figures,
    "crash_count": crash_count_figures,
    "cartpole_solve": cartpole_figures,
    "angle_sweep": angle_sweep_figures,
    **versus.figure_builders(FigureEntry),
}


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
    if sample.protocol not in TABLE_BUILDERS:
        section.notes.append(f"protocol {sample.protocol!r} has no report")
        return section
    section.tables = TABLE_BUILDERS[sample.protocol](sample, ctx)
    section.figures = FIGURE_BUILDERS[sample.protocol](sample, ctx)
    for entry in section.figures:
        entry.name = f"{sample.name}_{entry.name}"
    return section


def degradation_section(samples: list[Sample], references: References) -> Section | None:
    """The sensor degradation figure and table of one experiment's laps samples."""
    laps = [s for s in samples if s.protocol == "laps"]
    if not laps:
        return None
    contexts = [context_for(s, references) for s in laps]
    ctx = contexts[0]
    block = degradation.settings(ctx)
    found = degradation.sweeps(laps, ctx)
    if block is None or not found:
        return None
    experiment = laps[0].experiment
    comparable = all(c.scale.comparable for c in contexts)
    scale_lines = sorted({c.scale.text() for c in contexts})
    if not comparable:
        scale_lines.append(f"The failure threshold ({float(ctx.setting('failure_laps', 9)):g} "
                           "laps) is defined for the published protocol: at this scale the "
                           "shares are not comparable with the claim.")
    section = Section(heading=f"{experiment}: sensor degradation", protocol="laps",
                      members=[r for s in laps for r in s.members], spec=ctx.spec,
                      about=[*(pooled_line(s) + (f" [{s.label}]" if s.label else "")
                               for s in laps), *scale_lines])
    section.claims.append((str(block.get("claim", "")), str(block.get("claim_source", ""))))
    failure = float(ctx.setting("failure_laps", 9))
    stuck = ctx.setting("stuck_laps")
    definitions = degradation.definition_notes(ctx)
    stem = laps[0].name if len(laps) == 1 else experiment
    for sweep in found:
        title = degradation.sweep_title(experiment, sweep, laps)
        slug = sweep.parameter.split(".")[-1]
        notes = [*definitions, *scale_lines]
        if sweep.excluded:
            notes.append("Not in this sweep (another parameter degraded too): "
                         + "; ".join(sweep.excluded) + ".")
        section.tables.append(degradation.degradation_table(
            sweep, f"{stem}_degradation_{slug}", title.replace("\n", "; "), notes))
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
    return section


def tune_section(samples: list[Sample], references: References) -> Section | None:
    """The objective of every sample of a sweep against each parameter that differs."""
    if len(samples) < 2:
        return None
    protocols = {s.protocol for s in samples}
    parameters = tune.searched_parameters(samples)
    block = degradation.settings(context_for(samples[0], references))
    if block:
        degraded = list(block["parameters"])
        parameters = [p for p in parameters
                      if not any(p == d or p.endswith("." + d) for d in degraded)]
    objective = tune.objective_of(samples[0])
    if len(protocols) != 1 or not parameters or objective is None:
        return None
    experiment = samples[0].experiment
    frame = tune.trials(samples, objective)
    direction = tune.direction_of(samples)
    title = (f"{experiment}: objective {objective} of {len(samples)} configurations\n"
             f"against the {len(parameters)} parameter(s) that differ between them")
    notes = [f"Objective {objective}: the {objective.aggregate} of runs.csv column "
             f"'{objective.column}' over the complete runs of all arms of a configuration "
             "(config.yaml 'objective', else the protocol's default).",
             "Searched parameters: the config keys that differ between the configurations; "
             "runs that differ only in the seed are pooled into one configuration.",
             (f"Circled: the best configuration ({direction}, as the sweeper recorded in "
              "the manifests)." if direction else
              "Circled: the highest objective (the trials' manifests record no sweep "
              "direction).")]
    members = [r for s in samples for r in s.members]
    section = Section(heading=f"{experiment}: sweep", protocol=samples[0].protocol,
                      members=members,
                      about=[f"{len(samples)} configurations, {len(members)} complete runs."])
    section.tables.append(tune.tune_table(frame, parameters, objective, f"{experiment}_tune",
                                          title.replace("\n", " "), notes, direction))
    section.figures.append(FigureEntry(
        f"{experiment}_tune", f"Objective {objective} of each configuration against each "
                              "searched parameter; circled: the best.",
        tune.tune_figure(frame, parameters, objective, title, direction)))
    return section


def build_sections(samples: list[Sample], references: References) -> list[Section]:
    """Every sample's section, then the experiment-wide degradation and sweep sections."""
    sections: list[Section] = []
    by_experiment: dict[str, list[Sample]] = {}
    for sample in samples:
        by_experiment.setdefault(sample.experiment, []).append(sample)
    for experiment_samples in by_experiment.values():
        sections.extend(build_section(s, references) for s in experiment_samples)
        for extra in (degradation_section(experiment_samples, references),
                      tune_section(experiment_samples, references)):
            if extra is not None:
                sections.append(extra)
    sections.extend(versus.versus_sections(samples, Section, FigureEntry))
    return sections


def save_figure(entry: FigureEntry, out_dir: Path) -> dict[str, Path]:
    """Write PNG and SVG of a figure (SVG without a date, so reruns give the same file)."""
    out_dir.mkdir(parents=True, exist_ok=True)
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
) -> Path:
    """Pool the complete runs, render every sample into ``out_dir``, write ``index.md`` and
    ``index.html``; returns the path of index.md.

    Args:
        inventory: the runs from :func:`hebbrun.report.load.collect`.
        out_dir: the report folder (created).
        references: published values and definitions.
        title: heading of the index.
        problems: lines for the "not used or missing" list (e.g. a suite's failed runs).
        expected_missing: experiments a suite wanted that have no results (listed first).
    """
    out_dir = Path(out_dir)
    sections = build_sections(group_runs(inventory.runs), references)
    out_dir.mkdir(parents=True, exist_ok=True)
    for section in sections:
        for table in section.tables:
            write_table(table, out_dir / "tables")
        for entry in section.figures:
            save_figure(entry, out_dir / "figures")
    missing = [*(problems or []), *inventory.not_used_lines()]
    return write_index(out_dir, title, sections, missing, expected_missing or [])

