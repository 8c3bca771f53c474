"""Report part of ``evaluate``: the generalisation matrix, trained agent (and the env it was
trained on) x the env it is driven on with learning off (mean laps and crashes, or the
balanced share, over the saved agents)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from hebbrun.protocols.base import ProtocolReport
from hebbrun.report.context import Context
from hebbrun.report.figures import new_figure
from hebbrun.report.pool import Sample, completed_episodes, pooled_line
from hebbrun.report.section import FigureEntry
from hebbrun.report.tables import Column, Table


def _trained_label(sample: Sample) -> Callable[[str], str]:
    """The label of a trained arm: its agent as the evaluate run recorded it (episodes.csv
    ``agent``), after the arm name when that differs."""
    episodes = completed_episodes(sample)
    agents = {}
    if {"trained_arm", "agent"} <= set(episodes.columns):
        pairs = episodes[["trained_arm", "agent"]].drop_duplicates("trained_arm")
        agents = {str(a): str(g) for a, g in pairs.itertuples(index=False)}

    def label(arm: str) -> str:
        agent = agents.get(arm)
        return arm if agent in (None, arm) else f"{arm} ({agent})"

    return label


def generalisation(sample: Sample) -> pd.DataFrame:
    """Mean metrics per (trained arm, train env, eval arm) of an evaluate sample."""
    episodes = completed_episodes(sample)
    if episodes.empty:
        return pd.DataFrame(columns=["trained_arm", "trained_env", "arm", "env", "agents",
                                     "laps", "crashes", "balanced_share"])
    grouped = episodes.groupby(["trained_arm", "trained_env", "arm", "env"], sort=False)
    frame = grouped.agg(agents=("trained_repeat", "nunique"), laps=("laps", "mean"),
                        crashes=("crashes", "mean"),
                        balanced_share=("balanced_share", "mean")).reset_index()
    return frame


def evaluate_tables(sample: Sample, ctx: Context) -> list[Table]:
    """The generalisation matrix: trained agent (and its train track) x eval env."""
    frame = generalisation(sample)
    label = _trained_label(sample)
    envs = list(dict.fromkeys(frame["env"].astype(str)))
    car = frame["laps"].notna().any()
    rows = []
    for (arm, trained_env), group in frame.groupby(["trained_arm", "trained_env"], sort=False):
        row: dict[str, Any] = {"trained_arm": label(str(arm)),
                               "trained_env": str(trained_env),
                               "agents": int(group["agents"].max())}
        for _, cell in group.iterrows():
            env = str(cell["env"])
            if car:
                row[f"laps_{env}"] = cell["laps"]
                row[f"crashes_{env}"] = cell["crashes"]
            else:
                row[f"share_{env}"] = 100.0 * float(cell["balanced_share"])
        rows.append(row)
    columns = [Column("trained_arm", "agent"), Column("trained_env", "trained on"),
               Column("agents", "saved agents", 0)]
    for env in envs:
        if car:
            columns += [Column(f"laps_{env}", f"laps on {env}", 2),
                        Column(f"crashes_{env}", f"crashes on {env}", 1)]
        else:
            columns.append(Column(f"share_{env}", f"balanced % on {env}", 1))
    ticks = sample.flat_config.get("protocol.ticks")
    notes = [("Mean over the saved agents (each repeat of the trained run) of the laps and "
              f"crashes in one {ticks:,}-tick episode from the start pose, learning off (the "
              "Hebbian agents keep their output noise, PPO takes its policy's mode)")
             if car else ("Mean over the saved agents of the share of deterministic evaluation "
                          "episodes that balanced for the whole horizon"),
             "Each agent keeps the env it was trained on except protocol.env_keys (the track).",
             pooled_line(sample)]
    return [Table(name=f"{sample.name}_generalisation",
                  title="Generalisation: trained on one env, driven on another",
                  columns=columns, rows=rows, notes=notes)]


def generalisation_figure(sample: Sample) -> Figure:
    """Heat map of the generalisation matrix (mean laps, or balanced share)."""
    frame = generalisation(sample)
    label = _trained_label(sample)
    car = frame["laps"].notna().any()
    value = "laps" if car else "balanced_share"
    frame = frame.assign(row=frame["trained_arm"].astype(str).map(label) + " ("
                         + frame["trained_env"].astype(str) + ")")
    matrix = frame.pivot_table(index="row", columns="env", values=value, sort=False)
    figure, axes = new_figure(size=(1.6 * max(3, matrix.shape[1]) + 3, 0.6 * max(3, len(matrix))
                                    + 1.6))
    ax = axes[0][0]
    data = matrix.to_numpy(dtype=float) * (1.0 if car else 100.0)
    image = ax.imshow(data, cmap="viridis", aspect="auto")
    ax.set_xticks(range(matrix.shape[1]), [f"eval: {c}" for c in matrix.columns])
    ax.set_yticks(range(len(matrix)), list(matrix.index))
    for i in range(data.shape[0]):
        for j in range(data.shape[1]):
            if np.isfinite(data[i, j]):
                ax.text(j, i, f"{data[i, j]:.2f}" if car else f"{data[i, j]:.0f}",
                        ha="center", va="center", color="white", fontsize=8)
    figure.colorbar(image, ax=ax, label="mean laps per episode" if car else "balanced %")
    ax.set_title("Generalisation matrix: agent (train track) x eval track")
    return figure


def evaluate_figures(sample: Sample, ctx: Context) -> list[FigureEntry]:
    """The heat map of the generalisation matrix."""
    return [FigureEntry("generalisation", "Mean laps (or balanced share) of the saved agents, "
                        "trained on one env (rows) and driven with learning off on another "
                        "(columns).", generalisation_figure(sample))]


EVALUATE = ProtocolReport(tables=evaluate_tables, figures=evaluate_figures)
