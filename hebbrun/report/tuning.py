"""The tuning section: a hyperparameter search (Optuna or any multirun), the objective
against each searched parameter.

Each trial is a run folder; trials with the same config (up to the seed) pool into one
sample, so every point is one configuration. The searched parameters are the config keys
that differ between the samples; the objective is ``<runs.csv column>:<aggregate>`` (the
run's ``objective`` key in config.yaml, else the protocol's default, e.g.
``ConvergenceProtocol.objective == "final_mean_reward:mean"``) over the complete runs of all
arms of the trial.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from hebbrun.core.published import References
from hebbrun.core.stats import statistic
from hebbrun.engine.objective import AGGREGATES, Objective
from hebbrun.report import configs, degradation
from hebbrun.report.context import context_for
from hebbrun.report.figures import new_figure
from hebbrun.report.pool import Sample, completed_runs
from hebbrun.report.section import FigureEntry, Section
from hebbrun.report.tables import Column, Table


def objective_of(sample: Sample) -> Objective | None:
    """The sample's objective: config.yaml ``objective``, else its protocol's default."""
    text = sample.config.get("objective") or sample.contract.objective
    if not text:
        return None
    column, _, aggregate = str(text).strip().partition(":")
    aggregate = aggregate or "mean"
    return Objective(column, aggregate) if column and aggregate in AGGREGATES else None


def direction_of(samples: list[Sample]) -> str | None:
    """``maximize`` / ``minimize`` as the sweeper recorded it in the trials' manifests
    (``sweep.direction``), None when it recorded none or the trials disagree."""
    found = {((r.manifest.get("sweep") or {}).get("direction")) for s in samples
             for r in s.members}
    return found.pop() if len(found) == 1 and None not in found else None


def trials(samples: list[Sample], objective: Objective) -> pd.DataFrame:
    """One row per sample: its searched parameter values, n runs and the objective value."""
    keys = samples[0].label_keys if samples else []
    rows = []
    for sample in samples:
        runs = completed_runs(sample)
        values = pd.to_numeric(runs[objective.column], errors="coerce") \
            if objective.column in runs else pd.Series(dtype=float)
        flat = sample.flat_config
        rows.append({"trial": sample.index, "runs": ", ".join(r.run_id for r in sample.members),
                     **{k: flat.get(k) for k in keys},
                     "n": int(values.notna().sum()),
                     "objective": statistic(values, objective.aggregate)})
    return pd.DataFrame(rows)


def searched_parameters(samples: list[Sample]) -> list[str]:
    """Config keys that differ between the samples (the parameters searched)."""
    return [k for k in (samples[0].label_keys if samples else []) if k != "protocol.name"]


def _numeric(values: pd.Series) -> bool:
    return all(isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
               for v in values.dropna())


def best_trial(values: np.ndarray, direction: str | None) -> int | None:
    """Index of the best finite objective: the lowest when ``direction`` is minimize, else
    the highest."""
    if not np.isfinite(values).any():
        return None
    return int(np.nanargmin(values) if direction == "minimize" else np.nanargmax(values))


def tune_figure(frame: pd.DataFrame, parameters: list[str], objective: Objective,
                title: str, direction: str | None = None) -> Figure:
    """One panel per parameter: the objective of every trial against its value; the best
    trial (by ``direction``, highest when unknown) circled."""
    count = max(len(parameters), 1)
    cols = min(count, 3)
    rows = math.ceil(count / cols)
    figure, axes = new_figure(rows, cols, size=(4.0 * cols, 3.4 * rows + 0.6), sharey=True)
    values = frame["objective"].to_numpy(float) if not frame.empty else np.array([])
    best = best_trial(values, direction)
    for index, parameter in enumerate(parameters):
        ax = axes[index // cols, index % cols]
        column = frame[parameter]
        if _numeric(column):
            x = column.to_numpy(float)
            if (x > 0).all() and x.max() / x.min() >= 20:
                ax.set_xscale("log")
        else:
            labels = list(dict.fromkeys(configs.format_value(v) for v in column))
            x = np.array([labels.index(configs.format_value(v)) for v in column], dtype=float)
            ax.set_xticks(range(len(labels)), labels, rotation=20, fontsize=8)
        ax.scatter(x, values, s=28, color="tab:blue", label="trial")
        if best is not None:
            ax.scatter([x[best]], [values[best]], s=90, facecolor="none", edgecolor="crimson",
                       linewidth=1.5,
                       label="lowest objective" if direction == "minimize"
                       else "highest objective")
        ax.set_xlabel(parameter)
        if index % cols == 0:
            ax.set_ylabel(f"objective {objective}")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="best")
    for index in range(len(parameters), rows * cols):
        axes[index // cols, index % cols].set_visible(False)
    figure.suptitle(title, fontsize=11)
    return figure


def tune_table(frame: pd.DataFrame, parameters: list[str], objective: Objective, name: str,
               title: str, notes: list[str], direction: str | None = None) -> Table:
    """The trials, best first (lowest first when ``direction`` is minimize)."""
    ordered = frame.sort_values("objective", ascending=direction == "minimize",
                                na_position="last")
    rows: list[dict[str, Any]] = []
    for record in ordered.to_dict("records"):
        for parameter in parameters:
            record[parameter] = configs.format_value(record[parameter])
        rows.append(record)
    columns = [Column("trial", "sample", 0), *[Column(p, p) for p in parameters],
               Column("n", "n", 0), Column("objective", str(objective), 4),
               Column("runs", "run ids")]
    return Table(name=name, title=title, columns=columns, rows=rows, notes=notes)


def tuning_section(samples: list[Sample], references: References) -> Section | None:
    """The objective of every sample of a search against each parameter that differs
    (the configurations of one experiment; none when they differ only in a degraded
    sensor parameter, which the degradation section shows)."""
    if len(samples) < 2:
        return None
    protocols = {s.protocol for s in samples}
    parameters = searched_parameters(samples)
    block = degradation.settings(context_for(samples[0], references))
    if block:
        degraded = list(block["parameters"])
        parameters = [p for p in parameters
                      if not any(p == d or p.endswith("." + d) for d in degraded)]
    objective = objective_of(samples[0])
    if len(protocols) != 1 or not parameters or objective is None:
        return None
    experiment = samples[0].experiment
    frame = trials(samples, objective)
    direction = direction_of(samples)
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
    section = Section(heading=f"{experiment}: tuning", protocol=samples[0].protocol,
                      members=members,
                      about=[f"{len(samples)} configurations, {len(members)} complete runs."])
    section.tables.append(tune_table(frame, parameters, objective, f"{experiment}_tune",
                                          title.replace("\n", " "), notes, direction))
    section.figures.append(FigureEntry(
        f"{experiment}_tune", f"Objective {objective} of each configuration against each "
                              "searched parameter; circled: the best.",
        tune_figure(frame, parameters, objective, title, direction)))
    return section
