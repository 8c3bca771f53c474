"""Report part of ``evaluate``: per trained arm and place the drives of its saved agents (each
saved agent one draw: n, mean with its t interval, SD, median, the share of stuck or failed
drives), and the generalisation matrix, trained arm (and the env it was trained on) x the env
it is driven on with learning off. Only the metrics of the drives the run made are shown (no
pendulum column on a car run); trained arms are never pooled."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from hebbrun.protocols.base import ProtocolReport
from hebbrun.report.context import Context
from hebbrun.report.figures import figure_title, new_figure
from hebbrun.report.pool import Sample, completed_episodes, completed_runs, pooled_line
from hebbrun.report.section import FigureEntry
from hebbrun.report.summary_tables import summary_table
from hebbrun.report.tables import Column, Table

#: the metrics of a drive the matrix shows, in order: (column, heading, decimals, scale)
MATRIX_METRICS = (("laps", "laps", 2, 1.0), ("crashes", "crashes", 1, 1.0),
                  ("balanced_share", "balanced %", 1, 100.0),
                  ("mean_return", "mean return", 1, 1.0))
DRAW_COLUMNS = ["place", "trained_arm", "trained_repeat", "agent", "trained_env", "env",
                *(metric for metric, *_ in MATRIX_METRICS)]


def draws(sample: Sample) -> pd.DataFrame:
    """One row per drive of a saved agent: where (``place``, ``env``), which agent
    (``trained_arm``, ``trained_repeat``, ``agent``, ``trained_env``) and its metrics.

    From runs.csv; a run written before evaluate compared one arm per trained arm and
    place kept its saved agents in episodes.csv, its arm being the place."""
    runs = completed_runs(sample)
    if "trained_arm" in runs:
        frame = runs
    else:
        frame = completed_episodes(sample)
        if "trained_arm" not in frame:
            return pd.DataFrame(columns=DRAW_COLUMNS)
        frame = frame.assign(place=frame["arm"].astype(str))
    frame = frame.copy()
    for column in DRAW_COLUMNS:
        if column not in frame:
            frame[column] = np.nan
    return frame


def shown_metrics(frame: pd.DataFrame) -> list[tuple[str, str, int, float]]:
    """The matrix metrics with a value in some drive (a car run has no pendulum column)."""
    return [entry for entry in MATRIX_METRICS
            if pd.to_numeric(frame[entry[0]], errors="coerce").notna().any()]


def _trained_label(frame: pd.DataFrame) -> Callable[[str], str]:
    """The label of a trained arm: the arm, with its agent after it when that differs."""
    pairs = frame[["trained_arm", "agent"]].dropna().drop_duplicates("trained_arm")
    agents = {str(a): str(g) for a, g in pairs.itertuples(index=False)}

    def label(arm: str) -> str:
        agent = agents.get(arm)
        return arm if agent in (None, arm) else f"{arm} ({agent})"

    return label


def generalisation(sample: Sample) -> pd.DataFrame:
    """Per (trained arm, train env, place, env): the saved agents driven (n) and the mean
    of each metric over them."""
    frame = draws(sample)
    keys = ["trained_arm", "trained_env", "place", "env"]
    if frame.empty:
        return pd.DataFrame(columns=[*keys, "agents", *(m for m, *_ in MATRIX_METRICS)])
    numeric = frame.assign(**{m: pd.to_numeric(frame[m], errors="coerce")
                              for m, *_ in MATRIX_METRICS})
    grouped = numeric.groupby(keys, sort=False)
    return grouped.agg(agents=("trained_repeat", "nunique"),
                       **{m: (m, "mean") for m, *_ in MATRIX_METRICS}).reset_index()


def matrix_table(sample: Sample) -> Table:
    """The generalisation matrix: trained arm (and its train env) x place, the mean of each
    metric the run's drives have over the saved agents of that arm."""
    frame = generalisation(sample)
    label = _trained_label(draws(sample))
    metrics = shown_metrics(frame)
    places = list(dict.fromkeys(frame["env"].astype(str)))
    rows = []
    for (arm, trained_env), group in frame.groupby(["trained_arm", "trained_env"], sort=False):
        row: dict[str, Any] = {"trained_arm": label(str(arm)), "trained_env": str(trained_env),
                               "agents": int(group["agents"].max())}
        for _, cell in group.iterrows():
            for metric, _, _, scale in metrics:
                row[f"{metric}_{cell['env']}"] = scale * float(cell[metric])
        rows.append(row)
    columns = [Column("trained_arm", "agent"), Column("trained_env", "trained on"),
               Column("agents", "saved agents", 0)]
    for env in places:
        columns += [Column(f"{metric}_{env}", f"{heading} on {env}", decimals)
                    for metric, heading, decimals, _ in metrics]
    ticks = sample.flat_config.get("protocol.ticks")
    car = any(metric == "laps" for metric, *_ in metrics)
    policy = ("each agent's frozen policy, learning and every noise off (PPO's and SAC's mean "
              "action, the Hebbian output without its noise)"
              if sample.flat_config.get("protocol.frozen") else
              "learning off (the Hebbian agents keep their output noise, PPO and SAC take "
              "their policy's mean action)")
    drive = (f"the laps and crashes in one {int(ticks):,}-tick episode from the start pose, "
             f"{policy}" if car and ticks else
             "the share of deterministic evaluation episodes that balanced for the whole "
             "horizon and their mean return")
    notes = [f"Mean over the saved agents of each trained arm (each repeat of the trained "
             f"run, driven once: one draw) of {drive}; trained arms are never pooled.",
             "Each agent keeps the env it was trained on except protocol.env_keys (the track).",
             pooled_line(sample)]
    return Table(name=f"{sample.name}_generalisation",
                 title="Generalisation: trained on one env, driven on another",
                 columns=columns, rows=rows, notes=notes)


def evaluate_tables(sample: Sample, ctx: Context) -> list[Table]:
    """The generalisation matrix, then per trained arm and place (the run's arms,
    ``raahn@oval``) the summary of its drives: n saved agents, the mean with its t interval,
    SD, median, the stuck / failed shares."""
    tables = [matrix_table(sample)]
    runs = completed_runs(sample)
    if ctx is None or "trained_arm" not in runs:  # a run that pooled trained arms: no summary
        return tables
    metrics = [m for m in sample.contract.headline
               if m in runs and pd.to_numeric(runs[m], errors="coerce").notna().any()]
    if metrics:
        tables.append(summary_table(
            sample, ctx, metrics,
            "Saved agents per trained arm and place (<trained arm>@<place>), each one draw",
            notes=["Arm <trained arm>@<place>: the agents one arm of the trained run saved, "
                   "driven where the arm <place> says; n counts saved agents."]))
    return tables


def generalisation_figure(sample: Sample) -> Figure:
    """Heat map of the generalisation matrix (mean laps, or balanced share)."""
    frame = generalisation(sample)
    label = _trained_label(draws(sample))
    metrics = shown_metrics(frame)
    value, heading, _, scale = metrics[0] if metrics else MATRIX_METRICS[0]
    frame = frame.assign(row=frame["trained_arm"].astype(str).map(label) + " ("
                         + frame["trained_env"].astype(str) + ")")
    matrix = frame.pivot_table(index="row", columns="env", values=value, sort=False)
    figure, axes = new_figure(size=(1.6 * max(3, matrix.shape[1]) + 3, 0.6 * max(3, len(matrix))
                                    + 1.6))
    ax = axes[0][0]
    data = matrix.to_numpy(dtype=float) * scale
    image = ax.imshow(data, cmap="viridis", aspect="auto")
    ax.set_xticks(range(matrix.shape[1]), [f"eval: {c}" for c in matrix.columns])
    ax.set_yticks(range(len(matrix)), list(matrix.index))
    for i in range(data.shape[0]):
        for j in range(data.shape[1]):
            if np.isfinite(data[i, j]):
                ax.text(j, i, f"{data[i, j]:.2f}" if value == "laps" else f"{data[i, j]:.0f}",
                        ha="center", va="center", color="white", fontsize=8)
    figure.colorbar(image, ax=ax, label=f"mean {heading} per saved agent")
    figure_title(ax, "Generalisation matrix: agent (train env) x eval env")
    return figure


def evaluate_figures(sample: Sample, ctx: Context) -> list[FigureEntry]:
    """The heat map of the generalisation matrix."""
    return [FigureEntry("generalisation", "Mean laps (or balanced share) of the saved agents of "
                        "each trained arm, trained on one env (rows) and driven with learning "
                        "off on another (columns).", generalisation_figure(sample))]


EVALUATE = ProtocolReport(tables=evaluate_tables, figures=evaluate_figures)
