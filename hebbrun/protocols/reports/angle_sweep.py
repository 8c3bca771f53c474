"""Report parts of ``angle_sweep`` (BSc, PPO on the double pendulum per start pair) and of
the comparison of the agents on the double pendulum.

- tables in the layouts of BSc Tables 5 and 6, ours beside the thesis's: the thesis's
  columns and our differences only at the published scale (the five checkpoints, 100
  evaluation episodes; :mod:`hebbrun.core.scale`);
- BSc Figs. 10-13 and the accuracy per checkpoint;
- :data:`ANGLE_SWEEP`'s ``combined`` part: a suite section comparing agents (PPO, LQR, the
  Hebbian car structure) on the same start pairs: accuracy against training steps, a table,
  and every learner against every policy that does not learn (LQR, random actions, the
  constant push: the arms evaluated with 0 training steps) on the same start pair: how long
  its episodes last at the end of training beside theirs (Mann-Whitney, Holm across the
  table).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.ticker import StrMethodFormatter

from hebbrun.core.comparisons import holm, mann_whitney
from hebbrun.core.published import ExperimentSpec
from hebbrun.protocols.base import ProtocolReport
from hebbrun.report.context import Context
from hebbrun.report.figures import (
    PALETTE,
    agent_label,
    figure_title,
    new_figure,
    no_data,
    plain_log_axis,
)
from hebbrun.report.pool import Sample, arm_wall_time, completed_runs
from hebbrun.report.section import FigureEntry
from hebbrun.report.summary_tables import context_notes
from hebbrun.report.tables import Column, Table


def thesis_minutes(printed: str | float) -> float:
    """Convert a BSc "Time taken (min)" entry, printed as minutes.seconds, to minutes.

    ``"29.14"`` is 29 min 14 s = 29.233 min; ``"23.4"`` is 23 min 40 s (Appendix B.5 prints
    the same run as 00:23:40), so a one-digit fraction is tens of seconds.
    """
    text = str(printed).strip()
    minutes, _, seconds = text.partition(".")
    seconds = (seconds + "00")[:2] if seconds else "00"
    if int(seconds) >= 60:
        raise ValueError(f"not a minutes.seconds time: {printed!r}")
    return int(minutes) + int(seconds) / 60.0


PAIR_ROUND = 3
#: columns that hold the thesis's values or our difference to them
THESIS_COLUMNS = {"thesis_reward", "thesis_accuracy", "thesis_time_min", "accuracy_diff",
                  "time_diff"}


def checkpoints_with_time(run: Sample) -> pd.DataFrame:
    """checkpoints.csv joined with the wall time of each checkpoint (timings ``ep<N>``).

    Columns added: ``theta``, ``phi`` (rounded start pair) and ``time_min``.
    """
    checkpoints = run.table("checkpoints")
    if checkpoints is None or checkpoints.empty:
        return pd.DataFrame()
    frame = checkpoints.copy()
    frame["theta"] = frame["start_theta"].astype(float).round(PAIR_ROUND)
    frame["phi"] = frame["start_phi"].astype(float).round(PAIR_ROUND)
    timings = run.table("timings")
    frame["time_min"] = math.nan
    if timings is not None and {"stage", "wall_time_s"} <= set(timings.columns):
        stages = timings.assign(stage=timings["stage"].astype(str))
        stages = stages[stages["stage"].str.fullmatch(r"ep\d+")]
        stages = stages.assign(episodes=stages["stage"].str[2:].astype(int),
                               time_min=stages["wall_time_s"].astype(float) / 60.0)
        frame = frame.drop(columns="time_min").merge(
            stages[["arm", "repeat", "episodes", "time_min"]],
            on=["arm", "repeat", "episodes"], how="left")
    return frame


def published_table(spec: ExperimentSpec | None, key: str) -> tuple[pd.DataFrame, str]:
    """A BSc table from the suite (``published_checkpoints`` / ``published_overall``) and
    its source; adds rounded ``theta``/``phi`` and ``time_min`` (decimal minutes)."""
    block = (spec.extras.get(key) if spec else None) or {}
    rows = pd.DataFrame(block.get("rows", []))
    if not rows.empty:
        rows["theta"] = rows["theta"].astype(float).round(PAIR_ROUND)
        rows["phi"] = rows["phi"].astype(float).round(PAIR_ROUND)
        rows["time_min"] = rows["time"].map(thesis_minutes)
    return rows, str(block.get("source", ""))


def _pair_order(ours: pd.DataFrame, published: pd.DataFrame) -> list[tuple[float, float]]:
    """Start pairs in the thesis's order, then any others we ran."""
    order: list[tuple[float, float]] = []
    for frame in (published, ours):
        if not frame.empty:
            for theta, phi in zip(frame["theta"], frame["phi"], strict=True):
                if (theta, phi) not in order:
                    order.append((theta, phi))
    return order


def _mean(frame: pd.DataFrame, column: str) -> float:
    values = pd.to_numeric(frame[column], errors="coerce") if column in frame else pd.Series([])
    return float(values.mean()) if values.notna().any() else math.nan


def _diff(ours: float, theirs: Any) -> float:
    if theirs is None or _missing(theirs) or not math.isfinite(ours):
        return math.nan
    return ours - float(theirs)


def _missing(value: Any) -> bool:
    return value is None or (isinstance(value, float) and math.isnan(value))


def _select(frame: pd.DataFrame, **keys: Any) -> pd.DataFrame:
    if frame.empty:
        return frame
    mask = np.ones(len(frame), dtype=bool)
    for key, value in keys.items():
        mask &= np.isclose(frame[key].astype(float), float(value))
    return frame[mask]


def _first(frame: pd.DataFrame, column: str) -> Any:
    return frame[column].iloc[0] if not frame.empty and column in frame else None


def _published(ctx: Context, key: str) -> tuple[pd.DataFrame, str]:
    """The thesis's table at the published scale, else an empty frame (nothing compared)."""
    if not ctx.comparable:
        return pd.DataFrame(), ""
    return published_table(ctx.spec, key)


def _shown(ctx: Context, columns: list[Column]) -> list[Column]:
    return [c for c in columns if ctx.comparable or c.key not in THESIS_COLUMNS]


def _checkpoints(ours: pd.DataFrame) -> str:
    if ours.empty:
        return "(none)"
    return ", ".join(f"{int(e):,}" for e in sorted(ours["episodes"].astype(int).unique()))


def table6(run: Sample, ctx: Context) -> Table:
    """BSc Table 6 layout: per start pair and checkpoint, our values beside the thesis's."""
    ours = checkpoints_with_time(run)
    published, source = _published(ctx, "published_checkpoints")
    rows = []
    for theta, phi in _pair_order(ours, published):
        our_pair = _select(ours, theta=theta, phi=phi)
        thesis_pair = _select(published, theta=theta, phi=phi)
        episodes = sorted(set(our_pair.get("episodes", pd.Series([], dtype=int)).astype(int))
                          | set(thesis_pair.get("episodes", pd.Series([], dtype=int)).astype(int)))
        for count in episodes:
            mine = _select(our_pair, episodes=count) if not our_pair.empty else our_pair
            theirs = _select(thesis_pair, episodes=count) if not thesis_pair.empty else thesis_pair
            eval_accuracy = _mean(mine, "eval_accuracy") if not mine.empty else math.nan
            time_min = _mean(mine, "time_min") if not mine.empty else math.nan
            rows.append({
                "theta": theta, "phi": phi, "episodes": count,
                "n": int(mine["repeat"].nunique()) if not mine.empty else 0,
                "cumulative_reward": _mean(mine, "cumulative_reward") if not mine.empty else None,
                "train_accuracy": _mean(mine, "train_accuracy") if not mine.empty else None,
                "eval_accuracy": eval_accuracy,
                "time_min": time_min,
                "thesis_reward": _first(theirs, "reward"),
                "thesis_accuracy": _first(theirs, "accuracy"),
                "thesis_time_min": _first(theirs, "time_min"),
                "accuracy_diff": _diff(eval_accuracy, _first(theirs, "accuracy")),
                "time_diff": _diff(time_min, _first(theirs, "time_min")),
            })
    return Table(
        name=f"{run.name}_table6",
        title=f"{run.heading}: results per start pair at checkpoints {_checkpoints(ours)} "
              "(layout of BSc Table 6)",
        columns=_shown(ctx, [
            Column("theta", "theta (rad)", 2), Column("phi", "phi (rad)", 2),
            Column("episodes", "episodes", 0), Column("n", "n", 0),
            Column("cumulative_reward", "ours: cumulative return", 0),
            Column("train_accuracy", "ours: train acc. (%)", 1),
            Column("eval_accuracy", "ours: eval acc. (%)", 1),
            Column("time_min", "ours: time (min)", 2),
            Column("thesis_reward", "BSc: reward", 0),
            Column("thesis_accuracy", "BSc: accuracy (%)", 2),
            Column("thesis_time_min", "BSc: time (min)", 2),
            Column("accuracy_diff", "eval acc. - BSc acc. (pp)", 1),
            Column("time_diff", "time - BSc time (min)", 2),
        ]),
        rows=rows,
        notes=[
            *context_notes(run, ctx),
            *([f"BSc values: {source}."] if source else []),
            "BSc times are printed as min.sec and shown here in decimal minutes "
            "(29.14 -> 29.23 min).",
            "Accuracy differs by definition: ours is the % of episodes balanced for the whole "
            "500-step horizon (train: last 100 training episodes; eval: 100 deterministic "
            "episodes); the BSc's is games balanced out of 10 per episode. Our cumulative "
            "return is in steps (1 per step), the BSc reward in balanced games.",
            "Our values are means over repeats (n); empty cells: checkpoint not run / not "
            "published.",
        ],
    )


def table5(run: Sample, ctx: Context) -> Table:
    """BSc Table 5 layout: per start pair, the last checkpoint and checkpoint-averaged accuracy."""
    ours = checkpoints_with_time(run)
    published, source = _published(ctx, "published_overall")
    rows = []
    for theta, phi in _pair_order(ours, published):
        our_pair = _select(ours, theta=theta, phi=phi)
        theirs = _select(published, theta=theta, phi=phi)
        row: dict[str, Any] = {"theta": theta, "phi": phi, "n": 0}
        if not our_pair.empty:
            # The last checkpoint of each repeat (its episode budget's end).
            last = our_pair.loc[our_pair.groupby(["arm", "repeat"])["episodes"].idxmax()]
            averaged = our_pair.groupby(["arm", "repeat"])["train_accuracy"].mean()
            row.update({
                "n": int(len(last)),
                "episodes": _mean(last, "episodes"),
                "cumulative_reward": _mean(last, "cumulative_reward"),
                "time_min": _mean(last, "time_min"),
                "eval_accuracy": _mean(last, "eval_accuracy"),
                "averaged_accuracy": float(averaged.mean()),
            })
        row.update({
            "thesis_reward": _first(theirs, "reward"),
            "thesis_time_min": _first(theirs, "time_min"),
            "thesis_accuracy": _first(theirs, "accuracy"),
        })
        row["accuracy_diff"] = _diff(row.get("averaged_accuracy", math.nan),
                                     row["thesis_accuracy"])
        row["time_diff"] = _diff(row.get("time_min", math.nan), row["thesis_time_min"])
        rows.append(row)
    return Table(
        name=f"{run.name}_table5",
        title=f"{run.heading}: results per start pair at the last checkpoint (layout of BSc "
              "Table 5)",
        columns=_shown(ctx, [
            Column("theta", "theta (rad)", 2), Column("phi", "phi (rad)", 2),
            Column("n", "n", 0), Column("episodes", "ours: episodes", 0),
            Column("cumulative_reward", "ours: cumulative return", 0),
            Column("time_min", "ours: total time (min)", 2),
            Column("eval_accuracy", "ours: final eval acc. (%)", 1),
            Column("averaged_accuracy", "ours: averaged train acc. (%)", 1),
            Column("thesis_reward", "BSc: cumulative reward", 0),
            Column("thesis_time_min", "BSc: total time (min)", 2),
            Column("thesis_accuracy", "BSc: averaged accuracy (%)", 2),
            Column("accuracy_diff", "averaged acc. - BSc (pp)", 1),
            Column("time_diff", "time - BSc time (min)", 2),
        ]),
        rows=rows,
        notes=[
            *context_notes(run, ctx),
            *([f"BSc values: {source}."] if source else []),
            "'Averaged accuracy' as in the BSc: the mean of the checkpoint accuracies "
            "(Table 5's values are the means of Table 6's five checkpoints); ours averages "
            "train accuracy over our checkpoints, then over repeats.",
            "Ours: the last checkpoint of each repeat (its episode budget), mean over repeats.",
        ],
    )


def angle_sweep_tables(sample: Sample, ctx: Context) -> list[Table]:
    """BSc Tables 5 and 6 with our values beside."""
    return [table5(sample, ctx), table6(sample, ctx)]


def angle_sweep_figures(sample: Sample, ctx: Context) -> list[FigureEntry]:
    """angle_sweep: BSc Figs. 10-13 and the accuracy per checkpoint; the thesis's values
    beside ours only at the published scale."""
    ours = checkpoints_with_time(sample)
    spec = ctx.spec if ctx.comparable else None
    thesis, _ = published_table(spec, "published_checkpoints")
    overall, _ = published_table(spec, "published_overall")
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
                    ppo_reward_aggregation(ours, thesis)),
        FigureEntry("fig11_time", "Wall time per checkpoint and start pair (BSc Fig. 11).",
                    ppo_checkpoint_comparison(
                        ours, thesis, "time_min", "time_min",
                        "wall-clock training time (min, log scale)",
                        "PPO time aggregation per start pair (mirrors BSc Fig. 11)",
                        log_y=True)),
        FigureEntry("accuracy", "Evaluation accuracy per checkpoint (ours) beside the BSc "
                    "Table 6 accuracy; definitions differ (see Table 6 notes).",
                    ppo_checkpoint_comparison(
                        ours, thesis, "eval_accuracy", "accuracy", "accuracy (%)",
                        "PPO accuracy per start pair (BSc Table 6 accuracy column)")),
        FigureEntry("fig12_cumulative", "Cumulative reward at the last checkpoint per start "
                    "pair (BSc Fig. 12); ours on the left axis, the BSc's on the right.",
                    ppo_per_pair_bars(
                        per_pair(last, "cumulative_reward"), per_pair(overall, "reward"),
                        "ours: cumulative return (balanced steps)",
                        "BSc: cumulative reward (balanced games)",
                        "PPO cumulative reward per start pair (mirrors BSc Fig. 12)")),
        FigureEntry("fig13_total_time", "Total training time per start pair (BSc Fig. 13).",
                    ppo_per_pair_bars(
                        per_pair(last, "time_min"), per_pair(overall, "time_min"),
                        "total wall-clock time (min)", None,
                        "PPO total time per start pair (mirrors BSc Fig. 13)")),
    ]


# --------------------------------------------------------------------------- BSc Figs. 10-13


def _pair_label(theta: float, phi: float) -> str:
    return f"θ={theta:.2f}, φ={phi:.2f}"


def _pairs(*frames: pd.DataFrame) -> list[tuple[float, float]]:
    order: list[tuple[float, float]] = []
    for frame in frames:
        if frame is not None and not frame.empty:
            for pair in zip(frame["theta"], frame["phi"], strict=True):
                if pair not in order:
                    order.append(pair)
    return order


def _per_pair_curve(frame: pd.DataFrame, pair: tuple[float, float], column: str):
    sub = frame[(frame["theta"] == pair[0]) & (frame["phi"] == pair[1])]
    curve = sub.groupby("episodes")[column].mean().dropna()
    return curve.index.to_numpy(float), curve.to_numpy(float)


def _log_episodes(ax) -> None:
    ax.set_xscale("log")
    plain_log_axis(ax.xaxis)
    ax.set_xlabel("training episodes (log scale)")


def ppo_reward_aggregation(ours: pd.DataFrame, thesis: pd.DataFrame) -> Figure:
    """BSc Fig. 10: cumulative reward against episodes per start pair, ours and the thesis's.

    Two panels because the units differ: our return counts balanced steps, the thesis's
    reward balanced games (10 per episode).
    """
    figure, axes = new_figure(1, 2, size=(11.0, 4.8))
    pairs = _pairs(thesis, ours)
    for panel, frame, column, ylabel, who in (
        (axes[0, 0], ours, "cumulative_reward", "cumulative return (balanced steps)", "ours"),
        (axes[0, 1], thesis, "reward", "cumulative reward (balanced games)", "BSc Table 6"),
    ):
        for index, pair in enumerate(pairs):
            if frame.empty:
                break
            x, y = _per_pair_curve(frame, pair, column)
            if x.size:
                panel.plot(x, y, marker="o", color=PALETTE[index % 10], label=_pair_label(*pair))
        _log_episodes(panel)
        panel.set_yscale("log")
        plain_log_axis(panel.yaxis)
        panel.set_ylabel(ylabel + ", log scale")
        panel.set_title(who)
        panel.grid(alpha=0.3, which="both")
        if frame.empty:
            no_data(panel, "no data")
        else:
            panel.legend(fontsize=8, title="start (rad)", title_fontsize=8)
    figure_title(figure, "PPO reward aggregation per start pair (mirrors BSc Fig. 10)")
    return figure


def ppo_checkpoint_comparison(
    ours: pd.DataFrame, thesis: pd.DataFrame, column: str, thesis_column: str,
    ylabel: str, title: str, log_y: bool = False,
) -> Figure:
    """Ours (solid) against the thesis's (dashed) per start pair, against episodes.

    Used for the time aggregation (BSc Fig. 11) and the accuracy (BSc Table 6 columns).
    """
    figure, axes = new_figure(size=(10.5, 5.2))
    ax = axes[0, 0]
    drawn = {"ours": False, "BSc": False}
    for index, pair in enumerate(_pairs(thesis, ours)):
        colour = PALETTE[index % 10]
        if not ours.empty:
            x, y = _per_pair_curve(ours, pair, column)
            if x.size:
                ax.plot(x, y, marker="o", color=colour, label=f"ours {_pair_label(*pair)}")
                drawn["ours"] = True
        if not thesis.empty and thesis_column in thesis:
            x, y = _per_pair_curve(thesis, pair, thesis_column)
            if x.size:
                ax.plot(x, y, marker="s", markersize=3, linestyle="--", color=colour, alpha=0.7,
                        label=f"BSc {_pair_label(*pair)}")
                drawn["BSc"] = True
    _log_episodes(ax)
    if log_y:
        ax.set_yscale("log")
        plain_log_axis(ax.yaxis)
    ax.set_ylabel(ylabel)
    figure_title(ax, title)
    ax.grid(alpha=0.3, which="both")
    if ours.empty and thesis.empty:
        no_data(ax, "no data")
    else:
        # Outside the axes: with 7 start pairs x 2 sources it would hide the curves.
        # the key names only the line styles drawn (no BSc values: no dashed line)
        key = "\n".join(text for text, shown in (("solid: ours", drawn["ours"]),
                                                 ("dashed: BSc", drawn["BSc"])) if shown)
        ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0),
                  title=key or None, title_fontsize=8)
    return figure


def ppo_per_pair_bars(
    ours: dict[tuple[float, float], float], thesis: dict[tuple[float, float], float],
    ylabel_ours: str, ylabel_thesis: str | None, title: str,
) -> Figure:
    """Bars per start pair: ours beside the thesis's (BSc Figs. 12 and 13).

    With ``ylabel_thesis`` None both share one axis (same unit, e.g. minutes); otherwise the
    thesis's bars use a second y axis with its own unit.
    """
    figure, axes = new_figure(size=(9.0, 4.8))
    ax = axes[0, 0]
    pairs = list(dict.fromkeys([*thesis, *ours]))
    x = np.arange(len(pairs))
    width = 0.38
    ours_values = [ours.get(p, math.nan) for p in pairs]
    thesis_values = [thesis.get(p, math.nan) for p in pairs]
    bars = [ax.bar(x - width / 2, ours_values, width, color="tab:blue", label="ours")]
    other = ax if ylabel_thesis is None else ax.twinx()
    bars.append(other.bar(x + width / 2, thesis_values, width, color="tab:gray",
                          label="BSc thesis"))
    ax.set_xticks(x, [f"θ={t:.2f}\nφ={p:.2f}" for t, p in pairs], fontsize=8)
    for axis in {ax, other}:
        axis.yaxis.set_major_formatter(StrMethodFormatter("{x:,.0f}" if ylabel_thesis else
                                                          "{x:,.1f}"))
    ax.set_xlabel("start angles (rad)")
    ax.set_ylabel(ylabel_ours)
    if ylabel_thesis is not None:
        other.set_ylabel(ylabel_thesis)
    figure_title(ax, title)
    ax.grid(axis="y", alpha=0.3)
    ax.legend(handles=bars, loc="best", fontsize=9)
    if not pairs:
        no_data(ax, "no data")
    return figure


# --------------------------------------------------------------------------- agents compared


#: car-structure wiring options named in the labels (docs/model.md, "Bias input and centred
#: inputs"): an arm with one of them on is another series than the thesis-wired arm
WIRING_OPTIONS = (("agent.bias_input", "bias input"), ("agent.input_centring", "centred inputs"))


def _agent_labels(sample: Sample) -> dict[str, str]:
    """Arm -> what it runs (agent + modulation, :func:`agent_label`, and the wiring options
    that are on): the series of the comparison, one per agent over the start pairs."""
    labels = {}
    for arm, flat in sample.arm_configs().items():
        label = agent_label(flat) or arm
        wiring = [text for key, text in WIRING_OPTIONS if flat.get(key) is True]
        labels[arm] = f"{label} ({', '.join(wiring)})" if wiring else label
    return labels


def pendulum_figure(sample: Sample):
    """Evaluation accuracy (balanced share) against training env steps, per start pair."""
    checkpoints = sample.table("checkpoints")
    checkpoints = checkpoints if checkpoints is not None else pd.DataFrame(
        columns=["arm", "repeat", "start_theta", "start_phi", "steps", "eval_accuracy"])
    labels = _agent_labels(sample)
    pairs = sorted({(float(t), float(p)) for t, p in
                    zip(checkpoints["start_theta"], checkpoints["start_phi"])})
    figure, axes = new_figure(1, max(1, len(pairs)), size=(4.2 * max(1, len(pairs)), 4.4),
                              sharey=True)
    palette = {agent: PALETTE[i % len(PALETTE)]
               for i, agent in enumerate(dict.fromkeys(labels.values()))}
    for ax, (theta, phi) in zip(axes[0], pairs):
        pair = checkpoints[(checkpoints["start_theta"] == theta)
                           & (checkpoints["start_phi"] == phi)]
        for arm, frame in pair.groupby("arm", sort=False):
            agent = labels.get(str(arm), str(arm))
            colour = palette.get(agent, "black")
            fixed = frame["steps"].max() == 0
            for index, (_, run) in enumerate(frame.groupby("repeat", sort=True)):
                label = agent if index == 0 else None
                if fixed:  # a controller that does not learn: its accuracy as a line
                    ax.axhline(float(run["eval_accuracy"].iloc[-1]), color=colour,
                               linestyle=":", linewidth=1.5, label=label)
                else:
                    ax.plot(run["steps"].clip(lower=1), run["eval_accuracy"], marker="o",
                            markersize=3, linewidth=1.0, alpha=0.7, color=colour, label=label)
        ax.set_xscale("log")
        plain_log_axis(ax.xaxis)
        ax.set_title(f"theta0 = {theta:.2f}, phi0 = {phi:.2f}")
        ax.set_xlabel("training env steps (log scale)")
        ax.grid(True, alpha=0.3)
    axes[0][0].set_ylabel("balanced share of evaluation episodes (%)")
    axes[0][0].legend(fontsize=7, loc="best")
    figure_title(figure, "Learning curves on the double pendulum (deterministic evaluation at "
                         "each checkpoint)")
    return figure


def pendulum_table(sample: Sample) -> Table:
    runs = completed_runs(sample)
    labels = _agent_labels(sample)
    rows = []
    for arm, frame in runs.groupby("arm", sort=False):
        rows.append({"agent": labels.get(str(arm), str(arm)),
                     "pair": f"({float(frame['start_theta'].iloc[0]):.2f}, "
                             f"{float(frame['start_phi'].iloc[0]):.2f})",
                     "runs": len(frame),
                     "accuracy": float(frame["final_eval_accuracy"].mean()),
                     "accuracy_min": float(frame["final_eval_accuracy"].min()),
                     "accuracy_max": float(frame["final_eval_accuracy"].max()),
                     "steps": float(frame["steps"].mean()),
                     "episodes": float(frame["episodes"].mean()),
                     "wall": arm_wall_time(sample, str(arm))})
    columns = [Column("agent", "agent"), Column("pair", "(theta0, phi0)"),
               Column("runs", "runs", 0), Column("accuracy", "final eval accuracy % (mean)", 1),
               Column("accuracy_min", "min", 1), Column("accuracy_max", "max", 1),
               Column("steps", "training steps (mean)", 0),
               Column("episodes", "training episodes (mean)", 0),
               Column("wall", "wall time (s)", 0)]
    notes = ["Final eval accuracy: % of the evaluation episodes (deterministic policy, no "
             "output noise) that balanced for the whole horizon, at the end of training.",
             "Training ends at 10^4 episodes, the step budget, or once the last 100 training "
             "episodes all balanced; LQR, random actions and the constant push do not "
             "learn (0 steps).",
             "Wall time: the longest repeat of the arm (online learners run their repeats "
             "batched; PPO trains one repeat after the other, so there it is one repeat's)."]
    return Table(name="versus_pendulum", title="Hebbian agents vs PPO vs LQR, random actions "
                 "and the constant push on the double pendulum", columns=columns, rows=rows,
                 notes=notes)


#: training episodes per run whose lengths stand for a learner at the end of training (the
#: protocol's training-accuracy window)
LAST_EPISODES = 100


def final_episode_lengths(sample: Sample) -> dict[str, np.ndarray]:
    """Per arm, the episode lengths that describe its policy at the end: for a learner the
    last :data:`LAST_EPISODES` training episodes of each complete run (with its exploration:
    output noise), for a policy that does not learn (0 training steps) its evaluation
    episodes, pooled over the runs."""
    episodes, runs = sample.table("episodes"), completed_runs(sample)
    if episodes is None or episodes.empty or runs.empty:
        return {}
    out = {}
    for arm, arm_runs in runs.groupby("arm", sort=False):
        frame = episodes[episodes["arm"] == arm]
        fixed = float(pd.to_numeric(arm_runs["steps"]).max()) == 0
        parts = []
        for repeat in arm_runs["repeat"]:
            lengths = frame.loc[frame["repeat"] == repeat, "length"].to_numpy(float)
            parts.append(lengths if fixed else lengths[-LAST_EPISODES:])
        out[str(arm)] = np.concatenate(parts) if parts else np.zeros(0)
    return out


def baseline_table(sample: Sample) -> Table:
    """Every learning arm against every non-learning arm of its start pair: mean episode
    length of each (learner: last 100 training episodes per run; non-learner: its evaluation
    episodes), final eval accuracy, the two-sided Mann-Whitney p of the lengths (Holm-adjusted
    across the table's rows) and P(learner's episode longer)."""
    runs, labels = completed_runs(sample), _agent_labels(sample)
    lengths = final_episode_lengths(sample)
    arms = []
    for arm, frame in runs.groupby("arm", sort=False):
        arms.append({"arm": str(arm), "pair": (round(float(frame["start_theta"].iloc[0]), 3),
                                               round(float(frame["start_phi"].iloc[0]), 3)),
                     "fixed": float(pd.to_numeric(frame["steps"]).max()) == 0,
                     "accuracy": float(frame["final_eval_accuracy"].mean())})
    rows = []
    for learner in (a for a in arms if not a["fixed"]):
        for reference in (a for a in arms if a["fixed"] and a["pair"] == learner["pair"]):
            x, y = lengths.get(learner["arm"], np.zeros(0)), lengths.get(reference["arm"],
                                                                         np.zeros(0))
            test = mann_whitney(x, y) if x.size and y.size else None
            rows.append({
                "agent": labels.get(learner["arm"], learner["arm"]),
                "pair": f"({learner['pair'][0]:.2f}, {learner['pair'][1]:.2f})",
                "reference": labels.get(reference["arm"], reference["arm"]),
                "length": float(x.mean()) if x.size else math.nan,
                "reference_length": float(y.mean()) if y.size else math.nan,
                "accuracy": learner["accuracy"], "reference_accuracy": reference["accuracy"],
                "p_value": test.p_value if test else math.nan,
                "improvement": test.probability_of_improvement if test else math.nan})
    tested = [i for i, row in enumerate(rows) if math.isfinite(row["p_value"])]
    adjusted = holm([rows[i]["p_value"] for i in tested]) if tested else []
    for row in rows:
        row["p_holm"], row["verdict"] = math.nan, "no data"
    for i, p in zip(tested, adjusted, strict=True):
        row = rows[i]
        row["p_holm"] = float(p)
        longer = row["improvement"] > 0.5
        if row["accuracy"] > row["reference_accuracy"]:
            row["verdict"] = "balances more often"
        elif p >= 0.05:
            row["verdict"] = "no difference in length"
        else:
            row["verdict"] = "longer episodes" if longer else "shorter episodes"
    columns = [Column("agent", "learner"), Column("pair", "(theta0, phi0)"),
               Column("reference", "policy that does not learn"),
               Column("length", "learner: mean length (steps)", 1),
               Column("reference_length", "reference: mean length (steps)", 1),
               Column("accuracy", "learner: eval acc. %", 1),
               Column("reference_accuracy", "reference: eval acc. %", 1),
               Column("improvement", "P(learner longer)", 2),
               Column("p_value", "Mann-Whitney p", 3), Column("p_holm", "Holm p", 3),
               Column("verdict", "learner vs reference")]
    notes = [f"Learner lengths: the last {LAST_EPISODES} training episodes of each run (with "
             "its output noise), pooled over runs; reference lengths: the evaluation episodes "
             "of the policy that does not learn (LQR, uniform random actions, the constant "
             "push), from the same start states.",
             "P(learner longer): P(X > Y) + P(X = Y) / 2 over all pairs of episodes (U / (n_x "
             "n_y)); the two-sided Mann-Whitney p values are Holm-adjusted across the rows.",
             "Verdict: 'balances more often' when the learner's final eval accuracy is "
             "higher; otherwise longer / shorter episodes at Holm p < 0.05, else no "
             "difference."]
    return Table(name="versus_pendulum_baselines", title="Learners on the double pendulum "
                 "against the policies that do not learn (LQR, random, constant push)",
                 columns=columns, rows=rows, notes=notes)


def versus_pendulum(samples: list[Sample]) -> tuple[list[Table], list[FigureEntry]]:
    """The comparison of the agents of the first angle_sweep sample."""
    sample = samples[0]
    figure = FigureEntry("versus_pendulum_curves", "Evaluation accuracy against training env "
                         "steps per start pair (each run; a controller that does not learn "
                         "dotted).", pendulum_figure(sample))
    return [pendulum_table(sample), baseline_table(sample)], [figure]


ANGLE_SWEEP = ProtocolReport(tables=angle_sweep_tables, figures=angle_sweep_figures,
                             combined=versus_pendulum)
