"""Report parts of ``cartpole_solve`` (MSc sec. 5-2): episodes until the cart-pole is
solved, and the learning curves (no thesis figure; the section reports only the episodes to
solve, marked on the curves at the published scale)."""

from __future__ import annotations

import warnings
from collections.abc import Mapping

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from hebbrun.protocols.base import ProtocolReport
from hebbrun.report.context import Context
from hebbrun.report.figures import ArmStyle, arms_of, new_figure, no_data, styles_for
from hebbrun.report.pool import Sample, completed_episodes
from hebbrun.report.section import FigureEntry
from hebbrun.report.summary_tables import runs_with_note, summary_table, values_text
from hebbrun.report.tables import Table


def cartpole_tables(sample: Sample, ctx: Context) -> list[Table]:
    """cartpole_solve: episodes until the mean return of ``window`` episodes reached 195."""
    window = values_text([sample.flat_config.get("protocol.window")])
    # protocol.threshold, or (null) the env's own solve threshold (env.solve_threshold)
    threshold = sample.flat_config.get("protocol.threshold")
    if threshold is None:
        threshold = sample.flat_config.get("env.solve_threshold")
    budget = values_text([sample.flat_config.get("protocol.max_episodes")])
    level = f"{float(threshold):g}" if threshold is not None else "?"
    return [summary_table(
        sample, ctx, ["episodes_to_solve", "best_mean_return_100"],
        f"{sample.heading}: episodes until the mean return of {window} episodes reached "
        f"{level} (budget {budget} episodes)",
        notes=runs_with_note(sample, "solved", "solved"),
    )]



def cartpole_figures(sample: Sample, ctx: Context) -> list[FigureEntry]:
    """cartpole_solve: learning curves (return per episode, running mean of the window)."""
    window = int(sample.flat_config.get("protocol.window") or 100)
    threshold = float(sample.flat_config.get("protocol.threshold")
                      or sample.flat_config.get("env.solve_threshold") or 195.0)
    return [FigureEntry(
        "cartpole_learning",
        f"Return per episode and its mean over the last {window} episodes (solved at "
        f"{threshold:g}; {values_text(sorted(set(sample.runs_per_arm().values())))} runs per "
        "arm).",
        cartpole_learning_curves(
            completed_episodes(sample), window=window, solve_return=threshold,
            published_episodes=ctx.published_value("episodes_to_solve"), styles=ctx.styles))]



def cartpole_learning_curves(
    episodes: pd.DataFrame, window: int = 100, solve_return: float = 195.0,
    published_episodes: float | None = None, styles: Mapping[str, ArmStyle] | None = None,
) -> Figure:
    """Cart-pole learning curves: each run's running mean of ``window`` returns, the median
    over the runs still training, and the share of runs solved by episode.

    Runs stop when solved, so a mean over the runs still present would drift towards the
    unsolved ones; the per-run curves and the solved share show the whole picture. No thesis
    figure; MSc sec. 5-2 reports only the episodes to solve, marked here.
    """
    figure, axes = new_figure(2, 1, size=(8.0, 6.4), sharex=True,
                           gridspec_kw={"height_ratios": [3, 1.3]})
    ax, share_ax = axes[0, 0], axes[1, 0]
    arms = arms_of(episodes)
    styles = styles_for(episodes, styles)
    for arm in arms:
        colour = styles[arm].colour
        mine = episodes[episodes["arm"] == arm]
        curves = []
        for _, run in mine.groupby("repeat"):
            returns = pd.to_numeric(run.sort_values("episode")["return"], errors="coerce")
            running = returns.rolling(window, min_periods=1).mean().to_numpy()
            curves.append(running)
            ax.plot(np.arange(1, len(running) + 1), running, color=colour, alpha=0.25,
                    linewidth=0.8, label="_run")
        longest = max((len(c) for c in curves), default=0)
        padded = np.full((len(curves), longest), np.nan)
        for row, curve in enumerate(curves):
            padded[row, :len(curve)] = curve
        with np.errstate(all="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            median = np.nanmedian(padded, axis=0) if len(curves) else np.array([])
        ax.plot(np.arange(1, longest + 1), median, color=colour, linewidth=2,
                label=f"{styles[arm].label}: median over runs still training "
                      f"(mean of last {window}; thin: each of {len(curves)} runs)")
        solved_at = []
        for _, run in mine.groupby("repeat"):
            returns = pd.to_numeric(run.sort_values("episode")["return"], errors="coerce")
            means = returns.rolling(window).mean()
            hit = np.flatnonzero(means.to_numpy() >= solve_return)
            solved_at.append(hit[0] + 1 if len(hit) else np.inf)
        x = np.arange(1, longest + 1)
        share = [100.0 * np.mean(np.asarray(solved_at) <= e) for e in x] if curves else []
        share_ax.plot(x, share, color=colour, linewidth=1.8, label=styles[arm].label)
    ax.axhline(solve_return, color="black", linestyle="--",
               label=f"solved: mean of {window} >= {solve_return:g}")
    if published_episodes is not None:
        for target in (ax, share_ax):
            target.axvline(published_episodes, color="0.4", linestyle=":",
                           label=(f"MSc sec. 5-2: solved after {published_episodes:g} "
                                  "episodes (mean)") if target is ax else "_thesis")
    ax.set_ylim(0, 215)
    ax.set_ylabel(f"return, mean of last {window}\n(steps balanced, max 200)")
    ax.set_title("Cart-pole learning curves (MSc sec. 5-2; no thesis figure)")
    ax.grid(alpha=0.3)
    share_ax.set_ylim(-5, 105)
    share_ax.set_ylabel("runs solved (%)")
    share_ax.set_xlabel("episode")
    share_ax.grid(alpha=0.3)
    if episodes.empty:
        no_data(ax, "no episodes in episodes.csv")
    ax.legend(loc="lower right", fontsize=7)
    share_ax.legend(loc="lower right", fontsize=7)
    return figure




CARTPOLE_SOLVE = ProtocolReport(tables=cartpole_tables, figures=cartpole_figures)
