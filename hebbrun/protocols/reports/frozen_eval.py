"""Report part of the car protocols' frozen-policy evaluation
(:mod:`hebbrun.protocols.frozen_eval`): learning curves of the frozen drives on an equal
env-tick axis.

A run records ``frozen_eval.csv`` only when ``protocol.eval_every`` > 0, and its contract
(as the manifest records it) then declares that table: the figure is added to the car
protocols' own report parts (:mod:`hebbrun.protocols.reports.car`, unchanged) exactly for
the samples whose contract has it. The x axis is the run tick of each checkpoint (env ticks
the learning run had driven), the same for every agent; wall time never enters this figure
(it is in timings.csv, stage ``frozen_eval``).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from hebbrun.core.stats import UNBOUNDED, Bounds, per_group
from hebbrun.protocols.base import ProtocolReport
from hebbrun.protocols.frozen_eval import FROZEN_EVAL_TABLE
from hebbrun.protocols.reports import car
from hebbrun.report.figures import ArmStyle, arms_of, figure_title, new_figure, no_data, styles_for
from hebbrun.report.pool import Sample, completed_episodes
from hebbrun.report.section import FigureEntry

#: the frozen drives' panels: column, y label
PANELS = (("laps", "laps in the frozen drive (laps)"),
          ("crashes", "crashes in the frozen drive"))


def per_checkpoint(frame: pd.DataFrame, arm: str, column: str) -> dict[int, np.ndarray]:
    """``column`` of one arm's frozen drives per ``learn_tick`` (one value per run)."""
    mine = frame[frame["arm"].astype(str) == arm]
    values = pd.to_numeric(mine[column], errors="coerce")
    ticks = pd.to_numeric(mine["learn_tick"], errors="coerce")
    return {int(tick): values[ticks == tick].to_numpy(float)
            for tick in sorted(ticks.dropna().unique())}


def frozen_curves(frame: pd.DataFrame, eval_ticks: Any = None, title: str = "",
                  styles: Mapping[str, ArmStyle] | None = None,
                  bounds: Mapping[str, Bounds] | None = None) -> Figure:
    """Frozen laps and crashes against the run tick of the checkpoint, per arm: the median
    over the runs with the interquartile band (quantiles of the values, so a count's band
    stays in its range; cut to ``bounds`` too), and the number of runs that reached each
    checkpoint (a crash_count run stops at its success).

    Args:
        frame: frozen_eval.csv rows (``arm, repeat, learn_tick, laps, crashes, ...``).
        eval_ticks: ticks of each frozen drive (for the labels).
        bounds: per column, the range of its values (the contract's).
    """
    figure, axes = new_figure(3, 1, size=(9.0, 9.0), sharex=True,
                              gridspec_kw={"height_ratios": [3, 3, 1.3]})
    styles = styles_for(frame, styles)
    arms = arms_of(frame)
    drive = f"{int(eval_ticks):,}-tick " if isinstance(eval_ticks, int | float) else ""
    for (column, label), ax in zip(PANELS, axes[:2, 0]):
        low, high = (bounds or {}).get(column, UNBOUNDED)
        for index, arm in enumerate(arms):
            curve = per_group(per_checkpoint(frame, arm, column), (low, high))
            colour = styles[arm].colour
            q25 = np.clip(curve["q25"], low, high) if low is not None or high is not None \
                else curve["q25"]
            q75 = np.clip(curve["q75"], low, high) if low is not None or high is not None \
                else curve["q75"]
            ax.plot(curve["keys"], curve["median"], marker="o", markersize=3, color=colour,
                    label=f"{styles[arm].label}: median")
            ax.fill_between(curve["keys"], q25, q75, color=colour, alpha=0.18,
                            label="interquartile range over runs" if index == 0 else None)
        ax.set_ylabel(label.replace("frozen drive", f"{drive}frozen drive"))
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=7, loc="best")
    runs = axes[2, 0]
    for arm in arms:
        counts = per_group(per_checkpoint(frame, arm, "crashes"))
        runs.step(counts["keys"], counts["n"], where="post", color=styles[arm].colour)
    runs.set_ylabel("runs")
    runs.yaxis.set_major_locator(MaxNLocator(integer=True))
    runs.set_xlabel("run ticks before the checkpoint (env ticks of the learning run; the same "
                    "axis for every agent)")
    runs.grid(alpha=0.3)
    figure_title(figure, title or "Frozen-policy evaluation: learning curves per env tick")
    if frame.empty:
        no_data(axes[0, 0], "no rows in frozen_eval.csv")
    return figure


def frozen_eval_figures(sample: Sample, ctx: Any) -> list[FigureEntry]:
    """The frozen-evaluation figure of a sample whose contract has ``frozen_eval`` (none
    otherwise)."""
    if FROZEN_EVAL_TABLE not in sample.contract.tables:
        return []
    frame = completed_episodes(sample, FROZEN_EVAL_TABLE)
    flat = sample.flat_config
    every, ticks = flat.get("protocol.eval_every"), flat.get("protocol.eval_ticks")
    bounds = {column: sample.contract.range_of(column) for column, _ in PANELS}
    every_text = f"every {int(every):,} run ticks" if isinstance(every, int) else "on a schedule"
    return [FigureEntry(
        "frozen_eval_curves",
        f"Frozen-policy evaluation {every_text} (frozen_eval.csv): at each checkpoint a copy of "
        "every run's current policy, learning and exploration noise off (PPO's and SAC's mean "
        "action, the Hebbian output without output noise), drives a separate car from the "
        "start; laps and crashes of that drive against the run ticks the learning run had "
        "driven (equal env ticks for every agent; wall time is not on this axis). Median "
        "over runs with the interquartile band; bottom: runs that reached the checkpoint.",
        frozen_curves(frame, ticks, f"{sample.heading}: frozen-policy learning curves",
                      getattr(ctx, "styles", None), bounds))]


def with_frozen_eval(report: ProtocolReport) -> ProtocolReport:
    """``report`` with :func:`frozen_eval_figures` after its own figures."""
    own: Callable[[Sample, Any], list[FigureEntry]] | None = report.figures

    def figures(sample: Sample, ctx: Any) -> list[FigureEntry]:
        from hebbrun.report.generic import generic_figures  # the default when none is given

        entries = own(sample, ctx) if own is not None else generic_figures(sample, ctx)
        return [*entries, *frozen_eval_figures(sample, ctx)]

    return ProtocolReport(tables=report.tables, figures=figures, combined=report.combined)


CRASH_COUNT = with_frozen_eval(car.CRASH_COUNT)
CONVERGENCE = with_frozen_eval(car.CONVERGENCE)
LAPS = with_frozen_eval(car.LAPS)
