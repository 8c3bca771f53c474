"""One function per figure; each takes DataFrames read from the CSVs and returns the Figure.

Nothing here reads files or writes them (see :mod:`hebbrun.report.build`), so tests can
inspect the returned :class:`matplotlib.figure.Figure` (axis labels, line labels, series).
Every figure names the thesis figure it mirrors in its title.
"""

from __future__ import annotations

import math
import warnings

import matplotlib

matplotlib.use("Agg")  # headless: reports are rendered on servers and in CI

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.ticker import MaxNLocator, StrMethodFormatter  # noqa: E402

from hebbrun.core.stats import per_group  # noqa: E402

#: Fixed colours so an arm looks the same in every figure of a report.
ARM_COLOURS = {"hebbian": "tab:blue", "raahn": "tab:orange", "global_reward": "tab:green",
               "sign_net": "tab:purple", "ppo": "tab:red"}
_CYCLE = ["tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown",
          "tab:pink", "tab:gray", "tab:olive", "tab:cyan"]
ARM_LABELS = {"hebbian": "Hebbian", "raahn": "novelty-RAAHN", "global_reward": "global reward",
              "sign_net": "sign net, literal m = 1 - R",
              "sign_net_optimum": "sign net, m = R - 1, eta 0.1",
              "car_structure": "car structure (eq. 5-3)"}


def arm_colour(arm: str, index: int) -> str:
    """The colour of an arm: fixed for the thesis arms, else from the cycle by position."""
    return ARM_COLOURS.get(arm, _CYCLE[index % len(_CYCLE)])


def arm_label(arm: str) -> str:
    """Legend label of an arm (the thesis's name where it has one)."""
    return ARM_LABELS.get(arm, arm)


def new_figure(rows: int = 1, cols: int = 1, size: tuple[float, float] = (8.0, 4.8), **kw):
    figure = Figure(figsize=size, dpi=110, layout="constrained")
    axes = figure.subplots(rows, cols, squeeze=False, **kw)
    return figure, axes


def _arms(frame: pd.DataFrame) -> list[str]:
    return list(dict.fromkeys(frame["arm"].astype(str))) if "arm" in frame else []


def _per_episode(frame: pd.DataFrame, arm: str, column: str) -> dict[int, np.ndarray]:
    """Values of ``column`` per episode for one arm (one value per repeat)."""
    sub = frame[frame["arm"].astype(str) == arm]
    values = pd.to_numeric(sub[column], errors="coerce")
    return {int(e): values[sub["episode"] == e].to_numpy(float)
            for e in sorted(sub["episode"].unique())}


def _integer_episodes(ax) -> None:
    """Episodes are counts: no 1.5 ticks."""
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))


def _no_data(axes, message: str) -> None:
    axes.text(0.5, 0.5, message, ha="center", va="center", transform=axes.transAxes,
              fontsize=11, color="0.4")


def global_reward_convergence(
    episodes: pd.DataFrame, optimum: float = 7.0628, published: float | None = None,
    stuck: pd.DataFrame | None = None, title: str = "",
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
    """
    figure, axes = new_figure(1, 2, size=(11.5, 4.8), sharey=True,
                           gridspec_kw={"width_ratios": [3, 1.2]})
    ax, strip = axes[0, 0], axes[0, 1]
    arms = _arms(episodes)
    for index, arm in enumerate(arms):
        curve = per_group(_per_episode(episodes, arm, "mean_reward"))
        colour = arm_colour(arm, index)
        x = curve["keys"] + 1
        ax.plot(x, curve["median"], marker="o", color=colour,
                label=f"{arm_label(arm)}: median of {int(curve['n'].max())} runs")
        ax.fill_between(x, curve["q25"], curve["q75"], color=colour, alpha=0.18,
                        label="interquartile range" if index == 0 else None)
        ax.plot(x, curve["mean"], linestyle="--", color=colour, linewidth=1.2,
                label=f"{arm_label(arm)}: mean")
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
    _integer_episodes(ax)
    ax.set_ylabel("mean particular reward $r_k$ per episode (eq. 5-1, reward units)")
    ax.set_title(title or "Global-reward convergence per episode (mirrors MSc Fig. 5-1)")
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
        colour = arm_colour(arm, index)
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
    strip.set_xticks(range(len(arms)), [arm_label(a) for a in arms], rotation=20, fontsize=8)
    strip.set_xlim(-0.6, max(len(arms), 1) - 0.4)
    strip.set_xlabel("arm")
    strip.set_ylabel("last episode's $r_k$ (reward units)")
    strip.set_title("last episode, per run", fontsize=10)
    strip.grid(alpha=0.3, axis="y")
    strip.legend(loc="lower right", fontsize=7)
    if episodes.empty:
        _no_data(ax, "no episodes in episodes.csv")
    return figure


def crashes_per_episode(episodes: pd.DataFrame, title: str = "",
                        episode_label: str = "episode") -> Figure:
    """MSc Fig. 5-2: mean crashes per episode with 95 % CI bands, and runs still training.

    A run that reached success has stopped learning: it counts 0 crashes in the later
    episodes (as the thesis averages "along the 5 runs"), and the lower panel shows the share
    of runs still training at each episode.
    """
    figure, axes = new_figure(2, 1, size=(8.0, 6.4), sharex=True,
                           gridspec_kw={"height_ratios": [2.2, 1]})
    top, bottom = axes[0, 0], axes[1, 0]
    last_episode = int(episodes["episode"].max()) if not episodes.empty else 0
    for index, arm in enumerate(_arms(episodes)):
        sub = episodes[episodes["arm"].astype(str) == arm]
        repeats = sorted(sub["repeat"].unique())
        table = sub.pivot_table(index="repeat", columns="episode", values="crashes",
                                aggfunc="first").reindex(columns=range(last_episode + 1))
        still_training = table.notna().mean(axis=0).to_numpy() * 100.0
        filled = table.fillna(0.0)
        groups = {e: filled[e].to_numpy(float) for e in filled.columns}
        curve = per_group(groups)
        keys, mean, low, high = curve["keys"], curve["mean"], curve["ci_low"], curve["ci_high"]
        colour = arm_colour(arm, index)
        top.plot(keys + 1, mean, marker="o", markersize=3, color=colour,
                 label=f"{arm_label(arm)} (mean of {len(repeats)} runs)")
        top.fill_between(keys + 1, low, high, color=colour, alpha=0.2)
        bottom.plot(keys + 1, still_training, marker="o", markersize=3, color=colour,
                    label=arm_label(arm))
    top.fill_between([], [], [], color="0.5", alpha=0.2, label="95% t interval of the mean")
    top.set_ylabel("crashes per episode (count)")
    top.set_title(title or "Mean crashes per episode during training (mirrors MSc Fig. 5-2)")
    top.grid(alpha=0.3)
    top.legend(loc="upper right", fontsize=9)
    bottom.set_xlabel(episode_label)
    bottom.set_ylabel("runs still\ntraining (%)")
    bottom.set_ylim(-5, 105)
    _integer_episodes(bottom)
    bottom.grid(alpha=0.3)
    bottom.legend(loc="upper right", fontsize=8)
    if episodes.empty:
        _no_data(top, "no episodes in episodes.csv")
    return figure


def laps_box_plot(
    runs: pd.DataFrame,
    metric: str,
    title: str,
    ylabel: str,
    threshold: float | None = None,
    threshold_label: str = "",
    published: dict[str, float] | None = None,
) -> Figure:
    """Box plot of a per-run laps metric per arm, every run as a dot, published means marked.

    Used for MSc Fig. 5-3 (``final_laps`` with the 9.64 threshold) and for the laps of the
    sec. 2-2-4 experiments.
    """
    figure, axes = new_figure(size=(7.0, 4.8))
    ax = axes[0, 0]
    arms = _arms(runs)
    data = [pd.to_numeric(runs.loc[runs["arm"].astype(str) == a, metric],
                          errors="coerce").dropna().to_numpy(float) for a in arms]
    positions = np.arange(1, len(arms) + 1)
    if arms:
        boxes = ax.boxplot(data, positions=positions, widths=0.5, patch_artist=True,
                           showfliers=False, medianprops={"color": "black"})
        for index, (box, arm) in enumerate(zip(boxes["boxes"], arms, strict=True)):
            box.set_facecolor(arm_colour(arm, index))
            box.set_alpha(0.35)
        rng = np.random.default_rng(0)  # jitter only; fixed so the figure is reproducible
        for index, (position, values) in enumerate(zip(positions, data, strict=True)):
            ax.scatter(position + rng.uniform(-0.12, 0.12, values.size), values, s=18,
                       color=arm_colour(arms[index], index), zorder=3,
                       label="runs" if index == 0 else None)
        ax.set_xticks(positions, [f"{arm_label(a)}\n(n = {d.size})" for a, d in zip(arms, data,
                                                                                   strict=True)])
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
        _no_data(ax, f"no {metric} values in runs.csv")
    ax.legend(loc="upper center", fontsize=9, ncol=3)
    return figure


def cartpole_learning_curves(
    episodes: pd.DataFrame, window: int = 100, solve_return: float = 195.0,
    published_episodes: float | None = None,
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
    arms = _arms(episodes)
    for index, arm in enumerate(arms):
        colour = arm_colour(arm, index)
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
                label=f"{arm_label(arm)}: median over runs still training "
                      f"(mean of last {window}; thin: each of {len(curves)} runs)")
        solved_at = []
        for _, run in mine.groupby("repeat"):
            returns = pd.to_numeric(run.sort_values("episode")["return"], errors="coerce")
            means = returns.rolling(window).mean()
            hit = np.flatnonzero(means.to_numpy() >= solve_return)
            solved_at.append(hit[0] + 1 if len(hit) else np.inf)
        x = np.arange(1, longest + 1)
        share = [100.0 * np.mean(np.asarray(solved_at) <= e) for e in x] if curves else []
        share_ax.plot(x, share, color=colour, linewidth=1.8, label=arm_label(arm))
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
        _no_data(ax, "no episodes in episodes.csv")
    ax.legend(loc="lower right", fontsize=7)
    share_ax.legend(loc="lower right", fontsize=7)
    return figure


DIAGNOSTIC_PANELS = [
    ("weight_norm_output", "Hebbian layer |W|\n(Frobenius, no unit)"),
    ("weight_norm_encoder", "autoencoder |W|\n(Frobenius, no unit)"),
    ("mean_modulation", "modulation m (no unit)\nmean ± SD in episode"),
    ("reconstruction_error", "autoencoder error\n(mean squared)"),
]


def diagnostics_traces(episodes: pd.DataFrame, experiment: str = "") -> Figure:
    """Weight-norm and modulation traces per episode (the diagnostics columns), per arm.

    Panels whose column is empty for every arm (e.g. the encoder of a pure Hebbian run)
    are left out. Lines are means over runs; the modulation band is the mean within-episode SD.
    """
    panels = [(c, label) for c, label in DIAGNOSTIC_PANELS
              if c in episodes and pd.to_numeric(episodes[c], errors="coerce").notna().any()]
    if not episodes.empty and episodes["episode"].nunique() <= 2:
        return _diagnostics_per_run(episodes, panels, experiment)
    figure, axes = new_figure(max(len(panels), 1), 1, size=(8.0, 1.9 * max(len(panels), 1) + 1.0),
                           sharex=True)
    for row, (column, label) in enumerate(panels):
        ax = axes[row, 0]
        for index, arm in enumerate(_arms(episodes)):
            groups = _per_episode(episodes, arm, column)
            keys = np.array(sorted(groups), dtype=float)
            if not np.isfinite(np.concatenate([groups[int(k)] for k in keys])).any():
                continue
            mean = np.array([np.nanmean(groups[int(k)]) for k in keys])
            colour = arm_colour(arm, index)
            ax.plot(keys + 1, mean, color=colour, marker=".", label=arm_label(arm))
            if column == "mean_modulation" and "sd_modulation" in episodes:
                spread = _per_episode(episodes, arm, "sd_modulation")
                sd = np.array([np.nanmean(spread[int(k)]) for k in keys])
                ax.fill_between(keys + 1, mean - sd, mean + sd, color=colour, alpha=0.15)
        ax.set_ylabel(label, fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    if not panels:
        _no_data(axes[0, 0], "no diagnostics columns with values")
    axes[-1, 0].set_xlabel("episode")
    _integer_episodes(axes[-1, 0])
    name = f" ({experiment})" if experiment else ""
    axes[0, 0].set_title(f"Weight-norm and modulation traces{name} (diagnostics; no thesis figure)")
    return figure


def _diagnostics_per_run(episodes: pd.DataFrame, panels: list[tuple[str, str]],
                         experiment: str) -> Figure:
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
        for index, arm in enumerate(_arms(episodes)):
            for episode, suffix in sorted(episode_names.items()):
                values = pd.to_numeric(episodes[(episodes["arm"] == arm)
                                                & (episodes["episode"] == episode)][column],
                                       errors="coerce").dropna()
                if values.empty:
                    continue
                data.append(values.to_numpy())
                names.append(f"{arm_label(arm)}{suffix}")
                colours.append(arm_colour(arm, index))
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
        _no_data(axes[0, 0], "no diagnostics columns with values")
    name = f" ({experiment})" if experiment else ""
    figure.suptitle(f"Diagnostics at the end of each run{name} (no thesis figure)", fontsize=11)
    return figure


# --- BSc Figs. 10-13: PPO per start pair --------------------------------------------------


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
                panel.plot(x, y, marker="o", color=_CYCLE[index % 10], label=_pair_label(*pair))
        _log_episodes(panel)
        panel.set_yscale("log")
        panel.set_ylabel(ylabel + ", log scale")
        panel.set_title(who)
        panel.grid(alpha=0.3, which="both")
        if frame.empty:
            _no_data(panel, "no data")
        else:
            panel.legend(fontsize=8, title="start (rad)", title_fontsize=8)
    figure.suptitle("PPO reward aggregation per start pair (mirrors BSc Fig. 10)")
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
    for index, pair in enumerate(_pairs(thesis, ours)):
        colour = _CYCLE[index % 10]
        if not ours.empty:
            x, y = _per_pair_curve(ours, pair, column)
            if x.size:
                ax.plot(x, y, marker="o", color=colour, label=f"ours {_pair_label(*pair)}")
        if not thesis.empty:
            x, y = _per_pair_curve(thesis, pair, thesis_column)
            if x.size:
                ax.plot(x, y, marker="s", markersize=3, linestyle="--", color=colour, alpha=0.7,
                        label=f"BSc {_pair_label(*pair)}")
    _log_episodes(ax)
    if log_y:
        ax.set_yscale("log")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(alpha=0.3, which="both")
    if ours.empty and thesis.empty:
        _no_data(ax, "no data")
    else:
        # Outside the axes: with 7 start pairs x 2 sources it would hide the curves.
        ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0),
                  title="solid: ours\ndashed: BSc", title_fontsize=8)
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
    ax.set_title(title)
    ax.grid(axis="y", alpha=0.3)
    ax.legend(handles=bars, loc="best", fontsize=9)
    if not pairs:
        _no_data(ax, "no data")
    return figure
