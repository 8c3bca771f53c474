"""One function per figure; each takes DataFrames read from the CSVs and returns the Figure.

Nothing here reads files or writes them (see :mod:`hebbrun.report.build`), so tests can
inspect the returned :class:`matplotlib.figure.Figure` (axis labels, line labels, series).
Every figure names the thesis figure it mirrors in its title.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import matplotlib

matplotlib.use("Agg")  # headless: reports are rendered on servers and in CI

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402

from hebbrun.core.stats import per_group  # noqa: E402

#: Colours by arm order: the first arm of a sample is always blue, the second orange, ...
PALETTE = ["tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown",
           "tab:pink", "tab:gray", "tab:olive", "tab:cyan"]


@dataclass(frozen=True)
class ArmStyle:
    """How an arm appears in every figure of a section: legend label and colour."""

    label: str
    colour: str


def agent_label(flat: Mapping[str, Any] | None) -> str | None:
    """What an arm runs, from its resolved config: ``raahn + wall_avoidance`` (the agent
    alone when the modulation has its name); None without an agent."""
    flat = flat or {}
    agent, modulation = flat.get("agent.name"), flat.get("modulation.name")
    if agent is None:
        return None
    return str(agent) if modulation in (None, agent) else f"{agent} + {modulation}"


def arm_label(arm: str, flat: Mapping[str, Any] | None = None) -> str:
    """An arm's legend label: :func:`agent_label`, after the arm's own name when the run gave
    it another one (``length_450 (raahn + wall_avoidance)``)."""
    what = agent_label(flat)
    if what is None:
        return arm
    return what if arm in (str((flat or {}).get("agent.name")), what) else f"{arm} ({what})"


def arm_styles(arms: Sequence[str],
               configs: Mapping[str, Mapping[str, Any]] | None = None) -> dict[str, ArmStyle]:
    """Label (:func:`arm_label`) and colour (:data:`PALETTE` by position) of each arm."""
    configs = configs or {}
    return {arm: ArmStyle(arm_label(arm, configs.get(arm)), PALETTE[index % len(PALETTE)])
            for index, arm in enumerate(arms)}


def styles_for(frame: pd.DataFrame, styles: Mapping[str, ArmStyle] | None) -> dict[str, ArmStyle]:
    """``styles`` for the arms of ``frame``, with the arm's name and the palette by order for
    any arm ``styles`` does not have."""
    styles = dict(styles or {})
    for index, arm in enumerate(arms_of(frame)):
        styles.setdefault(arm, ArmStyle(arm, PALETTE[index % len(PALETTE)]))
    return styles


def new_figure(rows: int = 1, cols: int = 1, size: tuple[float, float] = (8.0, 4.8), **kw):
    """A Figure (no pyplot state) with a grid of axes, always 2-d (``squeeze=False``)."""
    figure = Figure(figsize=size, dpi=110, layout="constrained")
    axes = figure.subplots(rows, cols, squeeze=False, **kw)
    return figure, axes


def arms_of(frame: pd.DataFrame) -> list[str]:
    """The arms of a table in the order they appear."""
    return list(dict.fromkeys(frame["arm"].astype(str))) if "arm" in frame else []


def per_episode(frame: pd.DataFrame, arm: str, column: str) -> dict[int, np.ndarray]:
    """Values of ``column`` per episode for one arm (one value per repeat)."""
    sub = frame[frame["arm"].astype(str) == arm]
    values = pd.to_numeric(sub[column], errors="coerce")
    return {int(e): values[sub["episode"] == e].to_numpy(float)
            for e in sorted(sub["episode"].unique())}


def integer_episodes(ax) -> None:
    """Episodes are counts: no 1.5 ticks."""
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))


def no_data(axes, message: str) -> None:
    """Say on an empty panel why it is empty."""
    axes.text(0.5, 0.5, message, ha="center", va="center", transform=axes.transAxes,
              fontsize=11, color="0.4")


def run_box_plot(
    runs: pd.DataFrame,
    metric: str,
    title: str,
    ylabel: str,
    threshold: float | None = None,
    threshold_label: str = "",
    published: dict[str, float] | None = None,
    styles: Mapping[str, ArmStyle] | None = None,
) -> Figure:
    """Box plot of a per-run metric per arm, every run as a dot, published means marked.

    Used for MSc Fig. 5-3 (``final_laps`` with the 9.64 threshold) and for the laps of the
    sec. 2-2-4 experiments.
    """
    figure, axes = new_figure(size=(7.0, 4.8))
    ax = axes[0, 0]
    arms = arms_of(runs)
    styles = styles_for(runs, styles)
    data = [pd.to_numeric(runs.loc[runs["arm"].astype(str) == a, metric],
                          errors="coerce").dropna().to_numpy(float) for a in arms]
    positions = np.arange(1, len(arms) + 1)
    if arms:
        boxes = ax.boxplot(data, positions=positions, widths=0.5, patch_artist=True,
                           showfliers=False, medianprops={"color": "black"})
        for box, arm in zip(boxes["boxes"], arms, strict=True):
            box.set_facecolor(styles[arm].colour)
            box.set_alpha(0.35)
        rng = np.random.default_rng(0)  # jitter only; fixed so the figure is reproducible
        for index, (position, values) in enumerate(zip(positions, data, strict=True)):
            ax.scatter(position + rng.uniform(-0.12, 0.12, values.size), values, s=18,
                       color=styles[arms[index]].colour, zorder=3,
                       label="runs" if index == 0 else None)
        ax.set_xticks(positions, [f"{styles[a].label}\n(n = {d.size})"
                                  for a, d in zip(arms, data, strict=True)])
    if threshold is not None:
        ax.axhline(threshold, color="crimson", linestyle="--", label=threshold_label)
    for index, arm in enumerate(arms):
        if published and arm in published:
            ax.scatter([positions[index]], [published[arm]], marker="D", s=60,
                       facecolor="white", edgecolor="black", zorder=4,
                       label="published mean" if "published mean" not in
                       [t.get_label() for t in ax.collections] else None)
    ax.set_ylabel(ylabel)
    ax.set_xlabel("arm")
    ax.set_title(title)
    ax.grid(axis="y", alpha=0.3)
    shown = [v for v in data if v.size] + [np.array([threshold])] * (threshold is not None)
    if shown:
        # Room below the lowest value (often the threshold line) and above for the legend.
        low = min(float(v.min()) for v in shown)
        high = max(float(v.max()) for v in shown)
        margin = max(0.05 * (high - low), 0.02)
        ax.set_ylim(low - 2 * margin, high + 4 * margin)
    if not arms:
        no_data(ax, f"no {metric} values in runs.csv")
    ax.legend(loc="upper center", fontsize=9, ncol=3)
    return figure


DIAGNOSTIC_PANELS = [
    ("weight_norm_output", "Hebbian layer |W|\n(Frobenius, no unit)"),
    ("weight_norm_encoder", "autoencoder |W|\n(Frobenius, no unit)"),
    ("mean_modulation", "modulation m (no unit)\nmean ± SD in episode"),
    ("reconstruction_error", "autoencoder error\n(mean squared)"),
]


def diagnostics_traces(episodes: pd.DataFrame, experiment: str = "",
                       styles: Mapping[str, ArmStyle] | None = None) -> Figure:
    """Weight-norm and modulation traces per episode (the diagnostics columns), per arm.

    Panels whose column is empty for every arm (e.g. the encoder of a pure Hebbian run)
    are left out. Lines are means over runs; the modulation band is the mean within-episode SD.
    """
    panels = [(c, label) for c, label in DIAGNOSTIC_PANELS
              if c in episodes and pd.to_numeric(episodes[c], errors="coerce").notna().any()]
    styles = styles_for(episodes, styles)
    if not episodes.empty and episodes["episode"].nunique() <= 2:
        return _diagnostics_per_run(episodes, panels, experiment, styles)
    figure, axes = new_figure(max(len(panels), 1), 1, size=(8.0, 1.9 * max(len(panels), 1) + 1.0),
                           sharex=True)
    for row, (column, label) in enumerate(panels):
        ax = axes[row, 0]
        for arm in arms_of(episodes):
            groups = per_episode(episodes, arm, column)
            keys = np.array(sorted(groups), dtype=float)
            if not np.isfinite(np.concatenate([groups[int(k)] for k in keys])).any():
                continue
            mean = np.array([np.nanmean(groups[int(k)]) for k in keys])
            colour = styles[arm].colour
            ax.plot(keys + 1, mean, color=colour, marker=".", label=styles[arm].label)
            if column == "mean_modulation" and "sd_modulation" in episodes:
                spread = per_episode(episodes, arm, "sd_modulation")
                sd = np.array([np.nanmean(spread[int(k)]) for k in keys])
                ax.fill_between(keys + 1, mean - sd, mean + sd, color=colour, alpha=0.15)
        ax.set_ylabel(label, fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    if not panels:
        no_data(axes[0, 0], "no diagnostics columns with values")
    axes[-1, 0].set_xlabel("episode")
    integer_episodes(axes[-1, 0])
    name = f" ({experiment})" if experiment else ""
    axes[0, 0].set_title(f"Weight-norm and modulation traces{name} (diagnostics; no thesis figure)")
    return figure


def _diagnostics_per_run(episodes: pd.DataFrame, panels: list[tuple[str, str]],
                         experiment: str, styles: Mapping[str, ArmStyle]) -> Figure:
    """Diagnostics of protocols with one or two episodes per run (laps, train_eval): the
    distribution over runs of each episode's value, per arm (a trace would be one point)."""
    figure, axes = new_figure(1, max(len(panels), 1), size=(3.2 * max(len(panels), 1), 4.2))
    episode_names = {0: "", 1: " (eval)"} if episodes["episode"].nunique() == 2 else {0: ""}
    if "phase" in episodes:
        episode_names = {int(e): f" ({p})" for e, p in
                         episodes[["episode", "phase"]].drop_duplicates().itertuples(index=False)}
    for col, (column, label) in enumerate(panels):
        ax = axes[0, col]
        data, names, colours = [], [], []
        for arm in arms_of(episodes):
            for episode, suffix in sorted(episode_names.items()):
                values = pd.to_numeric(episodes[(episodes["arm"] == arm)
                                                & (episodes["episode"] == episode)][column],
                                       errors="coerce").dropna()
                if values.empty:
                    continue
                data.append(values.to_numpy())
                names.append(f"{styles[arm].label}{suffix}")
                colours.append(styles[arm].colour)
        if data:
            parts = ax.boxplot(data, patch_artist=True, widths=0.6)
            for patch, colour in zip(parts["boxes"], colours):
                patch.set_facecolor(colour)
                patch.set_alpha(0.4)
            ax.set_xticks(range(1, len(names) + 1), names, rotation=30, ha="right", fontsize=8)
            ax.plot([], [], color="0.3", label=f"runs per box: {len(data[0])}")
            ax.legend(loc="best", fontsize=7)
        ax.set_ylabel(label, fontsize=9)
        ax.set_xlabel("arm")
        ax.grid(alpha=0.3, axis="y")
    if not panels:
        no_data(axes[0, 0], "no diagnostics columns with values")
    name = f" ({experiment})" if experiment else ""
    figure.suptitle(f"Diagnostics at the end of each run{name} (no thesis figure)", fontsize=11)
    return figure




def episode_curves(episodes: pd.DataFrame, columns: Sequence[str], title: str,
                   styles: Mapping[str, ArmStyle] | None = None) -> Figure:
    """One panel per column: its mean over the runs per episode, per arm, with the 95 %
    t interval of the mean as a band (a protocol's learning curves; no thesis figure).

    Columns without any value are left out; with one episode per run each panel is one
    point per arm with its interval.
    """
    shown = [c for c in columns
             if c in episodes and pd.to_numeric(episodes[c], errors="coerce").notna().any()]
    count = max(len(shown), 1)
    figure, axes = new_figure(count, 1, size=(8.0, 2.2 * count + 1.0), sharex=True)
    styles = styles_for(episodes, styles)
    for row, column in enumerate(shown):
        ax = axes[row, 0]
        for arm in arms_of(episodes):
            curve = per_group(per_episode(episodes, arm, column))
            if not len(curve["keys"]):
                continue
            x = curve["keys"] + 1
            colour = styles[arm].colour
            ax.plot(x, curve["mean"], marker="o", markersize=3, color=colour,
                    label=f"{styles[arm].label} (mean of {int(np.max(curve['n']))} runs)")
            ax.fill_between(x, curve["ci_low"], curve["ci_high"], color=colour, alpha=0.18)
        ax.set_ylabel(column, fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(loc="best", fontsize=7)
    if not shown:
        no_data(axes[0, 0], "no numeric episodes.csv column with values")
    axes[-1, 0].set_xlabel("episode")
    integer_episodes(axes[-1, 0])
    axes[0, 0].set_title(title, fontsize=10)
    return figure
