"""Report parts of the car protocols (laps, train_eval, convergence, crash_count: MSc
sec. 2-2-4 and chapter 5) and of their comparison with PPO on the car.

- laps / train_eval: the summary table of laps and crashes (sec. 2-2-4), a box plot of the
  laps per run and the diagnostics traces;
- convergence: mean particular reward r_k of the last episode, MSc Fig. 5-1 with the
  optimum of eq. 5-1 computed from each arm's own weights (``eq_5_1_weights`` of its
  modulation config) and speed limits (``env.max_speed``, ``env.speed_y_ratio``);
- crash_count: MSc Figs. 5-2 and 5-3 and the episodes to success;
- the ``combined`` part of crash_count: a suite section combining a crash_count and a laps
  experiment of the same agents: every outcome against the reference agent (the first arm
  listed) with censored times as Kaplan-Meier medians and log-rank tests, counts and laps as
  medians with Mann-Whitney, success with Fisher, Holm over the table
  (:mod:`hebbrun.report.comparison_tables`); the IQM / probability of improvement summary and
  the performance profiles; what ran (wall times apart); the learning curves against ticks
  driven.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from omegaconf import OmegaConf

from hebbrun.core.config import ConfigError, validate_node
from hebbrun.core.stats import UNBOUNDED, Bounds, per_group
from hebbrun.modulation.rewards import eq_5_1_weights
from hebbrun.protocols.base import NONNEGATIVE, ProtocolReport
from hebbrun.protocols.convergence import optimum_car_reward
from hebbrun.report.comparison_tables import (
    SHARE,
    TIME,
    VALUE,
    Outcome,
    Scores,
    Times,
    aggregate_table,
    comparison_table,
    profile_figure,
)
from hebbrun.report.context import Context
from hebbrun.report.figures import (
    ArmStyle,
    arm_styles,
    arms_of,
    diagnostics_traces,
    figure_title,
    integer_episodes,
    new_figure,
    no_data,
    per_episode,
    plain_log_axis,
    run_box_plot,
    styles_for,
)
from hebbrun.report.pool import Sample, arm_wall_time, completed_episodes, completed_runs
from hebbrun.report.section import FigureEntry
from hebbrun.report.summary_tables import (
    STUCK,
    context_notes,
    runs_with_note,
    summary_table,
    values_text,
    with_flags,
)
from hebbrun.report.tables import Column, Table

#: crash_count's success in the thesis: this many crash-free ticks (MSc 5-2); the
#: comparison's rate unit when neither sample records its own (protocol.success_ticks,
#: protocol.segment_ticks)
PER_TICKS = 10_000
#: runs.csv column of the frozen-policy evaluation: ticks driven (learning on) until the first
#: crash-free frozen drive, empty where there was none (censored)
FROZEN_SUCCESS = "ticks_to_frozen_success"
#: the per-checkpoint table of the frozen-policy evaluation (``learn_tick`` per drive)
FROZEN_TABLE = "frozen_eval"


def _config(sample: Sample, key: str) -> Any:
    return sample.flat_config.get(key)


def _learning(sample: Sample) -> str:
    return "learning off" if _config(sample, "protocol.learning") is False else "learning on"


def _runs(sample: Sample) -> pd.DataFrame:
    frame = completed_runs(sample)
    return frame if not frame.empty else pd.DataFrame(columns=["arm", "repeat"])


def _per_arm(sample: Sample) -> str:
    counts = sorted(set(sample.runs_per_arm().values()))
    return values_text(counts) + " runs per arm"


def _diagnostics(sample: Sample, ctx: Context) -> FigureEntry:
    return FigureEntry("diagnostics", "Weight norms and modulation per episode (diagnostics "
                       "columns of episodes.csv).",
                       diagnostics_traces(completed_episodes(sample), sample.heading,
                                          ctx.styles))


# --------------------------------------------------------------------------- laps, train_eval

def laps_tables(sample: Sample, ctx: Context) -> list[Table]:
    """laps protocol: laps and crashes per run in one run of ``ticks`` ticks."""
    runs = completed_runs(sample)
    ticks = values_text(runs.get("ticks", pd.Series(dtype=float)), "ticks")
    return [summary_table(
        sample, ctx, ["laps", "crashes"],
        f"{sample.heading}: laps and crashes per run in {ticks} with {_learning(sample)}")]


def train_eval_tables(sample: Sample, ctx: Context) -> list[Table]:
    """train_eval: laps in the evaluation phase (learning off) after training."""
    episodes = completed_episodes(sample)
    ticks = {}
    if "phase" in episodes:
        for phase in ("train", "eval"):
            ticks[phase] = values_text(episodes.loc[episodes["phase"] == phase, "ticks"])
    notes = (["Published min/max of eval_laps: the range novelty-RAAHN 'performed in'."]
             if ctx.comparable else [])
    return [summary_table(
        sample, ctx, ["eval_laps", "train_laps", "eval_crashes"],
        f"{sample.heading}: laps in {ticks.get('eval', '?')} ticks with learning off after "
        f"{ticks.get('train', '?')} ticks of training", notes=notes)]


def laps_figures(sample: Sample, ctx: Context) -> list[FigureEntry]:
    """laps: laps per run per arm (sec. 2-2-4 values marked at the published scale)."""
    ticks = values_text(_runs(sample).get("ticks", []), "ticks")
    return [
        FigureEntry("laps_box", f"Laps per run in {ticks} with {_learning(sample)} "
                                f"({_per_arm(sample)}).",
                    run_box_plot(
                        _runs(sample), "laps",
                        f"Laps per run, {ticks}, {_learning(sample)} (MSc sec. 2-2-4)",
                        "laps completed per run (laps)",
                        published=ctx.published_means("laps"), styles=ctx.styles)),
        _diagnostics(sample, ctx),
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
                    run_box_plot(
                        _runs(sample), "eval_laps",
                        f"Laps in {evaluation} after training, learning off (MSc sec. 2-2-4)",
                        "laps in the evaluation phase (laps)",
                        published=ctx.published_means("eval_laps"), styles=ctx.styles)),
        _diagnostics(sample, ctx),
    ]



# --------------------------------------------------------------------------- convergence


def optimum_reward(sample: Sample) -> float:
    """The optimum of eq. 5-1 as the protocol computed it (runs.csv ``optimum_reward``), else
    from the first arm's config (:func:`optimum_terms`)."""
    runs = sample.table("runs")
    if runs is not None and "optimum_reward" in runs and runs["optimum_reward"].notna().any():
        return float(runs["optimum_reward"].dropna().iloc[0])
    terms = optimum_terms(sample)
    return terms[0][1] if terms else math.nan


def optimum_terms(sample: Sample) -> list[tuple[str, float]]:
    """Per distinct arm config: ``w_d * 1 + w_s * |(v_x, v_y)|`` with the arm's eq. 5-1
    weights and speed limits, and its value (the largest r_k the dynamics allow)."""
    terms: list[tuple[str, float]] = []
    for nodes in sample.arm_nodes().values():
        try:  # the env's schema fills the speed limits a config leaves at their defaults
            env = validate_node("env", OmegaConf.create(nodes.get("env") or {}))
        except ConfigError:
            continue
        modulation = nodes.get("modulation") or {}
        distance, speed = eq_5_1_weights(modulation)
        top = (float(env.max_speed), float(env.max_speed) * float(env.speed_y_ratio))
        text = f"{distance:g} * 1 + {speed:g} * |({top[0]:g}, {top[1]:g})|"
        entry = (text, optimum_car_reward(env, modulation))
        if entry not in terms:
            terms.append(entry)
    return terms


def convergence_tables(sample: Sample, ctx: Context) -> list[Table]:
    """convergence: mean global reward of the last episode (MSc Fig. 5-1)."""
    runs = completed_runs(sample)
    episodes = completed_episodes(sample)
    count = values_text(runs.get("episodes", pd.Series(dtype=float)))
    ticks = values_text(episodes.get("ticks", pd.Series(dtype=float)))
    terms = "; ".join(f"{text} = {value:.3f}" for text, value in optimum_terms(sample))
    return [summary_table(
        sample, ctx, ["final_mean_reward"],
        f"{sample.heading}: mean particular reward r_k of the last episode "
        f"({count} episodes of {ticks} ticks, agent kept)",
        notes=[f"Optimum of eq. 5-1 (w_d * 1 + w_s * the top speed, with the arms' weights and "
               f"speed limits): {terms or '?'} (for the thesis's 1.3 and 0.3 and speeds 15 "
               "and 12 it is 7.063; the thesis prints 6.96, an arithmetic slip)."],
    )]


def convergence_figures(sample: Sample, ctx: Context) -> list[FigureEntry]:
    """convergence: MSc Fig. 5-1 (median + IQR, mean + t CI, last-episode strip plot)."""
    optimum = optimum_reward(sample)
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
                    global_reward_convergence(
                        episodes, optimum=optimum,
                        published=ctx.published_value("final_mean_reward"), stuck=stuck,
                        title=f"Global-reward convergence, {count} episodes x {ticks} "
                              "(mirrors MSc Fig. 5-1)", styles=ctx.styles,
                        bounds=sample.contract.range_of("mean_reward"))),
        _diagnostics(sample, ctx),
    ]



# --------------------------------------------------------------------------- crash_count

def crash_count_tables(sample: Sample, ctx: Context) -> list[Table]:
    """crash_count: final laps of the crash-free episode (Fig. 5-3), episodes to success."""
    episodes = completed_episodes(sample)
    success_ticks = values_text(
        episodes.loc[pd.to_numeric(episodes.get("success", pd.Series(dtype=float)),
                                   errors="coerce") > 0, "ticks"]
        if "success" in episodes else pd.Series(dtype=float))
    if success_ticks == "?":
        success_ticks = values_text([_config(sample, "protocol.success_ticks")])
    budget = values_text([_config(sample, "protocol.max_episodes")])
    summary = summary_table(
        sample, ctx, ["final_laps", "total_crashes"],
        f"{sample.heading}: laps of the first {success_ticks}-tick crash-free episode "
        f"(at most {budget} episodes)",
        notes=[*runs_with_note(sample, "success", f"reached {success_ticks} crash-free ticks"),
               "Episodes and ticks to success are censored data: see the comparison table "
               "(Kaplan-Meier medians), never a mean over the runs that succeeded."])
    statistics = car_statistics(sample, None, name=sample.name,
                                notes=context_notes(sample, ctx), title=sample.heading)
    return [summary, statistics]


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
                    crashes_per_episode(
                        completed_episodes(sample),
                        title=f"Mean crashes per episode during training, {per_arm} "
                              "(mirrors MSc Fig. 5-2)",
                        episode_label=f"episode (>= {min_ticks}; ends at the first later "
                                      "crash)", styles=ctx.styles,
                        bounds=sample.contract.range_of("crashes"))),
        FigureEntry("fig5-3_final_laps",
                    f"Laps of the first crash-free episode per run ({per_arm}; MSc Fig. 5-3).",
                    run_box_plot(
                        _runs(sample), "final_laps",
                        "Final laps after learning not to crash (mirrors MSc Fig. 5-3)",
                        "laps in the crash-free final episode (laps)",
                        threshold=published_threshold,
                        threshold_label=f"satisfactory threshold {published_threshold:g} "
                                        "(MSc 5-1-2)" if published_threshold else "",
                        published=ctx.published_means("final_laps"), styles=ctx.styles)),
        _diagnostics(sample, ctx),
    ]



# --------------------------------------------------------------------------- figures

def global_reward_convergence(
    episodes: pd.DataFrame, optimum: float, published: float | None = None,
    stuck: pd.DataFrame | None = None, title: str = "",
    styles: Mapping[str, ArmStyle] | None = None, bounds: Bounds = UNBOUNDED,
) -> Figure:
    """MSc Fig. 5-1: mean particular reward r_k per episode, and the last episode per run.

    Left: per arm the median over runs with the interquartile band, and the mean with its
    95 % t interval. Right: every run's last-episode value (a strip plot), stuck runs as
    crosses. The outcome per run is bimodal (a run either converges or ends pinned against a
    wall), so the mean alone says little.

    Args:
        episodes: episodes.csv of a convergence sample (``arm, repeat, episode, mean_reward``).
        optimum: the attainable maximum of eq. 5-1, drawn as a line.
        published: the value Fig. 5-1 converges to (drawn dashed), None to omit.
        stuck: ``arm, repeat, stuck`` (bool) per run, for the strip plot's markers.
        title: figure title (made from the data by the caller).
        bounds: the range of ``mean_reward`` (the t interval is cut to it).
    """
    figure, axes = new_figure(1, 2, size=(11.5, 4.8), sharey=True,
                           gridspec_kw={"width_ratios": [3, 1.2]})
    ax, strip = axes[0, 0], axes[0, 1]
    arms = arms_of(episodes)
    styles = styles_for(episodes, styles)
    for index, arm in enumerate(arms):
        curve = per_group(per_episode(episodes, arm, "mean_reward"), bounds)
        colour = styles[arm].colour
        x = curve["keys"] + 1
        ax.plot(x, curve["median"], marker="o", color=colour,
                label=f"{styles[arm].label}: median of {int(curve['n'].max())} runs")
        ax.fill_between(x, curve["q25"], curve["q75"], color=colour, alpha=0.18,
                        label="interquartile range" if index == 0 else None)
        ax.plot(x, curve["mean"], linestyle="--", color=colour, linewidth=1.2,
                label=f"{styles[arm].label}: mean")
        ax.errorbar(x, curve["mean"], yerr=[curve["mean"] - curve["ci_low"],
                                            curve["ci_high"] - curve["mean"]],
                    fmt="none", ecolor=colour, elinewidth=0.9, capsize=2,
                    label="mean: 95% t interval" if index == 0 else None)
    for target in (ax, strip):
        target.axhline(optimum, color="black", linewidth=1.2,
                       label=f"optimum of eq. 5-1 ({optimum:.3f})" if target is ax else None)
        if published is not None:
            target.axhline(published, color="0.4", linestyle=":",
                           label=(f"MSc Fig. 5-1: converges to about {published:g}"
                                  if target is ax else None))
    ax.set_xlabel("episode (car reset each episode, agent kept)")
    integer_episodes(ax)
    ax.set_ylabel("mean particular reward $r_k$ per episode (eq. 5-1, reward units)")
    figure_title(ax, title or "Global-reward convergence per episode (mirrors MSc Fig. 5-1)")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right", fontsize=8)
    rng = np.random.default_rng(0)  # jitter only; fixed so the figure is reproducible
    labelled = set()
    for index, arm in enumerate(arms):
        sub = episodes[episodes["arm"].astype(str) == arm]
        if sub.empty:
            continue
        last = sub.loc[sub.groupby("repeat")["episode"].idxmax()]
        values = pd.to_numeric(last["mean_reward"], errors="coerce").to_numpy(float)
        flags = np.zeros(values.size, dtype=bool)
        if stuck is not None and not stuck.empty:
            mine = stuck[stuck["arm"].astype(str) == arm].set_index("repeat")["stuck"]
            flags = np.array([bool(mine.get(r, False)) for r in last["repeat"]], dtype=bool)
        x = index + rng.uniform(-0.15, 0.15, values.size)
        colour = styles[arm].colour
        strip.scatter(x[~flags], values[~flags], s=16, color=colour, alpha=0.8,
                      label="run" if "run" not in labelled else None)
        labelled.add("run")
        if flags.any():
            strip.scatter(x[flags], values[flags], s=28, marker="x", color="crimson",
                          label="stuck run" if "stuck" not in labelled else None)
            labelled.add("stuck")
        strip.hlines(np.nanmedian(values), index - 0.3, index + 0.3, color="black",
                     label="median" if "median" not in labelled else None)
        labelled.add("median")
    strip.set_xticks(range(len(arms)), [styles[a].label for a in arms], rotation=20, fontsize=8)
    strip.set_xlim(-0.6, max(len(arms), 1) - 0.4)
    strip.set_xlabel("arm")
    strip.set_ylabel("last episode's $r_k$ (reward units)")
    strip.set_title("last episode, per run", fontsize=10)
    strip.grid(alpha=0.3, axis="y")
    strip.legend(loc="lower right", fontsize=7)
    if episodes.empty:
        no_data(ax, "no episodes in episodes.csv")
    return figure


def crashes_per_episode(episodes: pd.DataFrame, title: str = "",
                        episode_label: str = "episode",
                        styles: Mapping[str, ArmStyle] | None = None,
                        bounds: Bounds = (0.0, None)) -> Figure:
    """MSc Fig. 5-2: mean crashes per episode with 95 % CI bands, and runs still training.

    A run that reached success has stopped learning: it counts 0 crashes in the later
    episodes (as the thesis averages "along the 5 runs"), and the lower panel shows the share
    of runs still training at each episode. The band is the t interval cut to ``bounds``
    (crashes are a count: never below 0, :mod:`hebbrun.core.stats`).
    """
    figure, axes = new_figure(2, 1, size=(8.0, 6.4), sharex=True,
                           gridspec_kw={"height_ratios": [2.2, 1]})
    top, bottom = axes[0, 0], axes[1, 0]
    styles = styles_for(episodes, styles)
    last_episode = int(episodes["episode"].max()) if not episodes.empty else 0
    for arm in arms_of(episodes):
        sub = episodes[episodes["arm"].astype(str) == arm]
        repeats = sorted(sub["repeat"].unique())
        table = sub.pivot_table(index="repeat", columns="episode", values="crashes",
                                aggfunc="first").reindex(columns=range(last_episode + 1))
        still_training = table.notna().mean(axis=0).to_numpy() * 100.0
        filled = table.fillna(0.0)
        groups = {e: filled[e].to_numpy(float) for e in filled.columns}
        curve = per_group(groups, bounds)
        keys, mean, low, high = curve["keys"], curve["mean"], curve["ci_low"], curve["ci_high"]
        colour = styles[arm].colour
        top.plot(keys + 1, mean, marker="o", markersize=3, color=colour,
                 label=f"{styles[arm].label} (mean of {len(repeats)} runs)")
        top.fill_between(keys + 1, low, high, color=colour, alpha=0.2)
        bottom.plot(keys + 1, still_training, marker="o", markersize=3, color=colour,
                    label=styles[arm].label)
    top.fill_between([], [], [], color="0.5", alpha=0.2, label="95% t interval of the mean")
    top.set_ylabel("crashes per episode (count)")
    figure_title(top, title or "Mean crashes per episode during training (mirrors MSc Fig. 5-2)")
    top.grid(alpha=0.3)
    top.legend(loc="upper right", fontsize=9)
    bottom.set_xlabel(episode_label)
    bottom.set_ylabel("runs still\ntraining (%)")
    bottom.set_ylim(-5, 105)
    integer_episodes(bottom)
    bottom.grid(alpha=0.3)
    bottom.legend(loc="upper right", fontsize=8)
    if episodes.empty:
        no_data(top, "no episodes in episodes.csv")
    return figure



# --------------------------------------------------------------------------- vs PPO on the car

def _ticks(sample: Sample | None, key: str) -> int | None:
    """A positive tick count of the sample's config (``protocol.success_ticks``), else None."""
    value = _config(sample, key) if sample is not None else None
    if isinstance(value, int | float) and not isinstance(value, bool) and value > 0:
        return int(value)
    return None


def ticks_text(ticks: int) -> str:
    """``10,000`` (the tick counts of the comparison as printed)."""
    return f"{ticks:,}"


def rate_ticks(crash: Sample | None, laps: Sample | None) -> int:
    """The unit of the laps rate: crash_count's ``success_ticks`` (the length of the episode
    that counts), else the laps run's ``segment_ticks``, else the thesis's 10,000."""
    return (_ticks(crash, "protocol.success_ticks") or _ticks(laps, "protocol.segment_ticks")
            or PER_TICKS)


def tick_curves(sample: Sample, per_ticks: int = PER_TICKS) -> pd.DataFrame:
    """Per (arm, repeat, episode) of a crash_count sample, or segment of a laps sample with
    segments: ``ticks_end`` (ticks driven up to the episode's end) and ``laps_per`` (laps
    per ``per_ticks`` ticks in the episode)."""
    episodes = completed_episodes(sample).sort_values(["arm", "repeat", "episode"], kind="stable")
    if episodes.empty:
        return pd.DataFrame(columns=["arm", "repeat", "episode", "ticks_end", "laps_per"])
    episodes = episodes.copy()
    episodes["ticks_end"] = episodes.groupby(["arm", "repeat"], sort=False)["ticks"].cumsum()
    episodes["laps_per"] = episodes["laps"] / episodes["ticks"] * per_ticks
    return episodes


def ticks_to_success(sample: Sample) -> pd.DataFrame:
    """Per (arm, repeat): ticks driven until the end of the first crash-free episode of
    ``protocol.success_ticks`` ticks (NaN when the run never had one), the episodes it took
    and its laps."""
    curves = tick_curves(sample)
    rows = []
    for (arm, repeat), run in curves.groupby(["arm", "repeat"], sort=False):
        hit = run[run["success"].astype(bool)] if "success" in run else run.iloc[0:0]
        rows.append({"arm": str(arm), "repeat": int(repeat),
                     "ticks": float(hit["ticks_end"].iloc[0]) if len(hit) else np.nan,
                     "ticks_run": float(run["ticks"].sum()),
                     "final_laps": float(hit["laps"].iloc[0]) if len(hit) else np.nan})
    return pd.DataFrame(rows, columns=["arm", "repeat", "ticks", "ticks_run", "final_laps"])


def car_styles(crash: Sample | None, laps: Sample | None) -> dict[str, ArmStyle]:
    """One label and colour per arm over both samples (arms in the order they list them)."""
    arms: list[str] = []
    configs: dict[str, Mapping[str, Any]] = {}
    for sample in (crash, laps):
        if sample is not None:
            arms.extend(a for a in sample.arms if a not in arms)
            configs = {**sample.arm_configs(), **configs}
    return arm_styles(arms, configs)


def car_curves_figure(crash: Sample | None, laps: Sample | None) -> Figure:
    """Laps per :func:`rate_ticks` ticks against ticks driven, every agent on one axis."""
    figure, axes = new_figure(size=(9.0, 5.2))
    ax = axes[0][0]
    styles = car_styles(crash, laps)
    per_ticks = rate_ticks(crash, laps)
    if crash is not None:
        curves = tick_curves(crash, per_ticks)
        for arm, frame in curves.groupby("arm", sort=False):
            colour = styles[str(arm)].colour
            for index, (_, run) in enumerate(frame.groupby("repeat", sort=True)):
                ax.plot(run["ticks_end"], run["laps_per"], marker="o", markersize=3,
                        linewidth=0.8, alpha=0.6, color=colour,
                        label=f"{styles[str(arm)].label}, crash_count (each run)"
                        if index == 0 else None)
    if laps is not None:
        curves = tick_curves(laps, per_ticks)
        for arm, frame in curves.groupby("arm", sort=False):
            mean = frame.groupby("episode", sort=True).agg(
                ticks_end=("ticks_end", "mean"), laps_per=("laps_per", "mean"))
            ax.plot(mean["ticks_end"], mean["laps_per"], linewidth=2.2, linestyle="--",
                    color=styles[str(arm)].colour,
                    label=f"{styles[str(arm)].label}, laps run (mean of "
                          f"{frame['repeat'].nunique()})")
    ax.set_xscale("log")
    plain_log_axis(ax.xaxis)
    ax.set_xlabel("ticks driven, learning on (log scale)")
    ax.set_ylabel(f"laps per {ticks_text(per_ticks)} ticks")
    figure_title(ax, "Learning curves on the car: crash_count episodes and the laps arm")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    return figure


def _seeds(frame: pd.DataFrame, arm: str) -> list[int]:
    if "root_seed" not in frame:
        return []
    seeds = frame.loc[frame["arm"].astype(str) == arm, "root_seed"].dropna()
    return sorted({int(s) for s in seeds})


def car_table(crash: Sample | None, laps: Sample | None) -> Table:
    """What ran per agent: runs, root seeds, crash-free episodes reached (k of n) and the
    wall times (reported apart from the comparison: no evidence about a learning rule); the
    outcomes and their tests are in :func:`car_statistics`."""
    rows = []
    styles = car_styles(crash, laps)
    success = _ticks(crash, "protocol.success_ticks")
    episode = f"{ticks_text(success)}-tick" if success else "success"
    crash_runs = completed_runs(crash) if crash is not None else pd.DataFrame(
        columns=["arm", "success"])
    laps_runs = completed_runs(laps) if laps is not None else pd.DataFrame(columns=["arm"])
    segments = tick_curves(laps, rate_ticks(crash, laps)) if laps is not None else None
    for arm in styles:
        mine = crash_runs[crash_runs["arm"].astype(str) == arm]
        flags = pd.to_numeric(mine.get("success", pd.Series(dtype=float)), errors="coerce")
        row: dict[str, Any] = {
            "arm": styles[arm].label, "runs": len(mine),
            "root_seeds": ", ".join(map(str, _seeds(crash_runs, arm))),
            "succeeded": f"{int((flags.fillna(0) > 0).sum())}/{len(mine)}" if len(mine) else "",
            "wall_crash": arm_wall_time(crash, arm) if crash is not None else None}
        if segments is not None:
            seg = segments[segments["arm"] == arm]
            row["laps_runs"] = int((laps_runs["arm"].astype(str) == arm).sum())
            if len(seg):
                row["laps_ticks"] = float(seg.groupby("repeat")["ticks"].sum().mean())
                row["wall_laps"] = arm_wall_time(laps, arm)
        rows.append(row)
    columns = [Column("arm", "agent"), Column("runs", "runs", 0),
               Column("root_seeds", "root seeds"),
               Column("succeeded", f"crash-free {episode} episode"),
               Column("wall_crash", "wall time crash_count (s)", 0)]
    if laps is not None:
        columns += [Column("laps_runs", "laps arm runs", 0),
                    Column("laps_ticks", "laps arm ticks", 0),
                    Column("wall_laps", "wall time laps arm (s)", 0)]
    notes = ["Crash-free episode: how many runs reached crash_count's success "
             "(protocol.success_ticks crash-free ticks; learning stops there).",
             "Wall time: the longest repeat of the arm (its repeats run batched); a property "
             "of the implementation and the machine, never evidence about a learning rule "
             "(no ratio of wall times is given)."]
    return Table(name="versus_car", title="Hebbian agents vs PPO on the car: what ran",
                 columns=columns, rows=rows, notes=notes)


def _frame_by_run(frame: pd.DataFrame) -> pd.DataFrame:
    return frame.assign(arm=frame["arm"].astype(str), repeat=frame["repeat"].astype(int))


def last_checkpoint(sample: Sample) -> pd.DataFrame:
    """Per (arm, repeat): the run tick of its last frozen-policy drive (``learn_tick`` of
    frozen_eval.csv, where a run without a crash-free drive is censored), NaN without the
    table."""
    table = completed_episodes(sample, FROZEN_TABLE)
    if table.empty or "learn_tick" not in table:
        return pd.DataFrame({"arm": pd.Series(dtype=str), "repeat": pd.Series(dtype=int),
                             "_checked": pd.Series(dtype=float)})
    table = _frame_by_run(table)
    ticks = pd.to_numeric(table["learn_tick"], errors="coerce")
    return (table.assign(_checked=ticks).groupby(["arm", "repeat"], as_index=False)
            ["_checked"].max())


def crash_outcomes(crash: Sample) -> list[Outcome]:
    """crash_count's outcomes per arm: ticks and episodes to the first crash-free episode
    (censored where a run never had one), ticks to the first crash-free frozen drive when
    runs.csv has ``ticks_to_frozen_success``, total crashes, final laps, success."""
    runs = _frame_by_run(completed_runs(crash)) if len(completed_runs(crash)) else None
    if runs is None:
        return []
    arms = [a for a in crash.arms if a in set(runs["arm"])]
    contract = crash.contract
    success_ticks = _ticks(crash, "protocol.success_ticks")
    episode = f"{ticks_text(success_ticks)}-tick" if success_ticks else "success"
    episodes = completed_episodes(crash)
    driven = ticks_to_success(crash) if not episodes.empty else None
    if driven is not None:
        runs = runs.merge(driven[["arm", "repeat", "ticks", "ticks_run"]], on=["arm", "repeat"],
                          how="left")
        counts = episodes.assign(arm=episodes["arm"].astype(str)).groupby(
            ["arm", "repeat"]).size().rename("episodes_run").reset_index()
        runs = runs.merge(counts, on=["arm", "repeat"], how="left")
    budget = _ticks(crash, "protocol.max_episodes")
    succeeded = pd.to_numeric(runs.get("success"), errors="coerce").fillna(0) > 0
    runs = runs.assign(_success=succeeded)
    seeds = {arm: _seeds(runs, arm) for arm in arms}
    outcomes: list[Outcome] = []

    def times(value: str, censor: str | float | None, event: pd.Series) -> dict[str, Times]:
        out = {}
        for arm in arms:
            mine = runs[runs["arm"] == arm]
            hit = event[mine.index].to_numpy(bool)
            at = pd.to_numeric(mine[value], errors="coerce").to_numpy(float)
            limit = (pd.to_numeric(mine[censor], errors="coerce").to_numpy(float)
                     if isinstance(censor, str) else np.full(len(mine), float(censor or np.nan)))
            t = np.where(hit, at, limit)
            keep = np.isfinite(t)
            out[arm] = Times(t[keep], hit[keep])
        return out

    # A run without the event stopped for good (its episodes used up, or learning stopped at
    # its success): it is censored at the protocol's tick budget, never at the fewer ticks it
    # drove, which would let a run that crashed its way through its episodes early count as
    # "could still succeed" (informative censoring, a median biased low).
    tick_budget = float(budget * success_ticks) if budget and success_ticks else None
    if driven is not None:
        outcomes.append(Outcome(
            "ticks_to_success", f"ticks to the first crash-free {episode} episode", TIME,
            times("ticks", tick_budget or "ticks_run", runs["_success"]), seeds,
            lower_is_better=True, bounds=NONNEGATIVE))
    if "episodes_to_success" in runs:
        censor = "episodes_run" if "episodes_run" in runs else budget
        outcomes.append(Outcome(
            "episodes_to_success", f"episodes to the first crash-free {episode} episode", TIME,
            times("episodes_to_success", censor, runs["_success"]), seeds,
            lower_is_better=True, bounds=contract.range_of("episodes_to_success")))
    if FROZEN_SUCCESS in runs:
        runs = runs.merge(last_checkpoint(crash), on=["arm", "repeat"], how="left")
        if tick_budget:  # learning stopped at the run's end: censored at the budget
            runs["_checked"] = tick_budget
        elif "ticks_run" in runs:  # else at its last checkpoint, or the ticks it drove
            runs["_checked"] = runs["_checked"].fillna(runs["ticks_run"])
        reached = pd.to_numeric(runs[FROZEN_SUCCESS], errors="coerce").notna()
        outcomes.append(Outcome(
            FROZEN_SUCCESS, "ticks to the first crash-free frozen-policy drive", TIME,
            times(FROZEN_SUCCESS, "_checked", reached), seeds, lower_is_better=True,
            bounds=NONNEGATIVE))
    for column, label, lower in (("total_crashes", "crashes in all episodes", True),
                                 ("final_laps", f"laps of the crash-free {episode} episode "
                                                "(runs that had one)", False)):
        if column in runs:
            outcomes.append(Outcome(
                column, label, VALUE,
                {arm: pd.to_numeric(runs.loc[runs["arm"] == arm, column],
                                    errors="coerce").dropna().to_numpy(float) for arm in arms},
                seeds, lower_is_better=lower, bounds=contract.range_of(column)))
    if "success" in runs:
        outcomes.append(Outcome(
            "success", f"runs with a crash-free {episode} episode", SHARE,
            {arm: runs.loc[runs["arm"] == arm, "_success"].to_numpy(bool) for arm in arms},
            seeds))
    return outcomes


def laps_outcomes(laps: Sample, per_ticks: int) -> list[Outcome]:
    """The laps arm's outcomes: ticks to its first crash-free segment (censored at the ticks
    the run drove) and laps per ``per_ticks`` ticks in its last segment."""
    segments = tick_curves(laps, per_ticks)
    if segments.empty:
        return []
    segments = _frame_by_run(segments)
    runs = _frame_by_run(completed_runs(laps))
    segment = _ticks(laps, "protocol.segment_ticks")
    window = f"{ticks_text(segment)}-tick segment" if segment else "segment"
    arms = [a for a in laps.arms if a in set(segments["arm"])]
    clean, last = {}, {}
    for arm in arms:
        mine = segments[segments["arm"] == arm]
        t, e, rate = [], [], []
        for _, run in mine.groupby("repeat", sort=True):
            free = run[pd.to_numeric(run["crashes"], errors="coerce") == 0]
            e.append(bool(len(free)))
            t.append(float(free["ticks_end"].iloc[0] if len(free) else run["ticks"].sum()))
            rate.append(float(run.loc[run["episode"].idxmax(), "laps_per"]))
        clean[arm] = Times(np.array(t), np.array(e))
        last[arm] = np.array(rate)
    seeds = {arm: _seeds(runs, arm) for arm in arms}
    return [Outcome("laps_arm_ticks_to_clean", f"laps arm: ticks to the first crash-free "
                    f"{window}", TIME, clean, seeds, lower_is_better=True,
                    bounds=NONNEGATIVE),
            Outcome("laps_arm_last_rate", f"laps arm: laps per {ticks_text(per_ticks)} ticks in "
                    f"the last {window}", VALUE, last, seeds,
                    bounds=laps.contract.range_of("laps"))]


def _settings_text(sample: Sample | None, keys: tuple[str, ...]) -> str:
    if sample is None:
        return ""
    def shown(value: Any) -> str:
        number = isinstance(value, int | float) and not isinstance(value, bool)
        return ticks_text(int(value)) if number and float(value).is_integer() else str(value)

    parts = [f"{key} = {shown(value)}" for key in keys
             if (value := _config(sample, key)) is not None]
    counts = sorted(set(sample.runs_per_arm().values()))
    seeds = ", ".join(map(str, sample.root_seeds)) or "?"
    return (f"{sample.experiment}: {', '.join(parts)}; {values_text(counts)} runs per arm, "
            f"root seed{'s' if len(sample.root_seeds) > 1 else ''} {seeds}")


CRASH_SCALE_KEYS = ("protocol.min_ticks", "protocol.success_ticks", "protocol.max_episodes",
                    "env.track")
LAPS_SCALE_KEYS = ("protocol.ticks", "protocol.segment_ticks", "env.track")


def scale_notes(crash: Sample | None, laps: Sample | None) -> list[str]:
    """The scale the comparison pooled: each experiment's settings, runs per arm, seeds."""
    lines = [_settings_text(crash, CRASH_SCALE_KEYS), _settings_text(laps, LAPS_SCALE_KEYS)]
    return ["Scale pooled: " + "; ".join(line for line in lines if line) + "."]


def car_statistics(crash: Sample | None, laps: Sample | None, name: str = "versus_car",
                   notes: list[str] | None = None,
                   title: str = "Hebbian agents vs PPO on the car") -> Table:
    """Every outcome of the car comparison per agent against the reference agent (the first
    arm the experiment lists): censored times with Kaplan-Meier medians and the log-rank test,
    counts and laps with medians and Mann-Whitney, success with Fisher; Holm over the table."""
    styles = car_styles(crash, laps)
    outcomes = [*(crash_outcomes(crash) if crash is not None else []),
                *(laps_outcomes(laps, rate_ticks(crash, laps)) if laps is not None else [])]
    reference = next(iter(styles), "")
    return comparison_table(
        f"{name}_statistics", f"{title}: outcomes per agent against "
        f"{styles[reference].label if reference else 'the first arm'}", outcomes, list(styles),
        {arm: style.label for arm, style in styles.items()}, reference,
        notes=[*(notes if notes is not None else scale_notes(crash, laps)),
               "Reference: the first arm the experiment lists."])


def car_scores(crash: Sample | None, laps: Sample | None) -> list[Scores]:
    """One score per run and task, laps per :func:`rate_ticks` ticks (higher is better):
    crash_count: laps of the crash-free episode, 0 for a run that never had one; the laps
    arm: laps in its last segment."""
    per_ticks = rate_ticks(crash, laps)
    tasks = []
    if crash is not None:
        runs = _frame_by_run(completed_runs(crash)) if len(completed_runs(crash)) else None
        if runs is not None and "final_laps" in runs:
            success = _ticks(crash, "protocol.success_ticks") or per_ticks
            score = pd.to_numeric(runs["final_laps"], errors="coerce").fillna(0.0)
            score = score * per_ticks / success
            tasks.append(Scores(f"{crash.experiment}: crash_count", {
                arm: score[runs["arm"] == arm].to_numpy(float) for arm in crash.arms},
                {arm: _seeds(runs, arm) for arm in crash.arms}))
    if laps is not None:
        rates = [o for o in laps_outcomes(laps, per_ticks) if o.kind == VALUE]
        if rates:
            tasks.append(Scores(f"{laps.experiment}: laps arm", rates[0].data, rates[0].seeds))
    return tasks


def car_aggregate(crash: Sample | None, laps: Sample | None, name: str = "versus_car"
                  ) -> tuple[Table, FigureEntry]:
    """The rliable-style summary of :func:`car_scores`: IQM and probability of improvement
    with their stratified bootstrap intervals, and the performance profiles."""
    styles = car_styles(crash, laps)
    per_ticks = ticks_text(rate_ticks(crash, laps))
    tasks = car_scores(crash, laps)
    reference = next(iter(styles), "")
    labels = {arm: style.label for arm, style in styles.items()}
    score = f"laps per {per_ticks} ticks"
    notes = [*scale_notes(crash, laps),
             f"Score per run ({score}, higher is better): crash_count: the laps of its first "
             "crash-free episode, 0 for a run that never had one (so no run is dropped); the "
             "laps arm: its laps in the last segment.",
             "Reference: the first arm the experiment lists."]
    table = aggregate_table(f"{name}_aggregate", f"Hebbian agents vs PPO on the car: IQM of "
                            f"{score} and probability of improvement over "
                            f"{labels.get(reference, reference)}", tasks, list(styles), labels,
                            reference, bounds=(0.0, None), notes=notes)
    figure = FigureEntry(
        f"{name}_profile", f"Performance profiles: the share of runs whose score ({score}; "
        "crash_count: laps of the crash-free episode, 0 without one; laps arm: last segment) "
        "is above tau, per agent, with the pointwise 95% band of a stratified bootstrap "
        "(1,000 resamples).",
        profile_figure(tasks, list(styles), styles, "Performance profiles on the car", score,
                       bounds=(0.0, None)))
    return table, figure


def versus_car(samples: list[Sample]) -> tuple[list[Table], list[FigureEntry]]:
    """The car comparison of a crash_count and a laps experiment of the same agents (each
    may be absent): its table and the learning curves."""
    crash = next((s for s in samples if "success" in s.contract.runs), None)
    laps = next((s for s in samples if "laps" in s.contract.runs), None)
    table = car_table(crash, laps)
    statistics = car_statistics(crash, laps)
    aggregate, profile = car_aggregate(crash, laps)
    per_ticks = ticks_text(rate_ticks(crash, laps))
    segment = _ticks(laps, "protocol.segment_ticks")
    segments = f"{ticks_text(segment)}-tick segments" if segment else "run"
    figure = FigureEntry("versus_car_curves", f"Laps per {per_ticks} ticks against the ticks "
                         "driven with learning on: each crash_count run's episodes end to end "
                         f"(thin, markers), the laps arm's {segments} (mean over its runs, "
                         "dashed).", car_curves_figure(crash, laps))
    return [statistics, aggregate, table], [figure, profile]


LAPS = ProtocolReport(tables=laps_tables, figures=laps_figures)
TRAIN_EVAL = ProtocolReport(tables=train_eval_tables, figures=train_eval_figures)
CONVERGENCE = ProtocolReport(tables=convergence_tables, figures=convergence_figures)
CRASH_COUNT = ProtocolReport(tables=crash_count_tables, figures=crash_count_figures,
                             combined=versus_car)
