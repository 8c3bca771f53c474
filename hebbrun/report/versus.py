"""Hebbian learning vs PPO (issue 11 section 4; docs/versus.md): the report parts of the
presets versus_car (+ versus_car_laps), versus_pendulum and versus_generalise, and of any
``evaluate`` run.

- **car**: learning curves of every agent on one axis (x: ticks driven, log scale; y: laps per
  10,000 ticks), from crash_count's episodes (each run's episodes end to end) and from the laps
  arm's 10,000-tick segments; a table of the ticks to the first crash-free 10,000-tick
  episode, the final laps and the wall time.
- **pendulum**: evaluation accuracy (balanced share) against training env steps per start
  pair and agent, and a table of the final accuracy, steps and wall time.
- **evaluate**: the generalisation matrix, train track x eval track (mean laps and crashes, or
  balanced share, over the saved agents).

The presets are found by name (a scale suffix such as ``_smoke`` is ignored), so a report of
any results folder that holds them gets these sections.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pandas as pd

from hebbrun.core.published import preset_name
from hebbrun.report import load
from hebbrun.report.figures import arm_colour, arm_label, new_figure
from hebbrun.report.metrics import TABLE_BUILDERS, Context, completed_episodes, completed_runs
from hebbrun.report.pool import Sample, pooled_line
from hebbrun.report.tables import Column, Table

#: the car run is crash-free over this many ticks: the protocol's success (MSc 5-2)
PER_TICKS = 10_000
CAR, CAR_LAPS, PENDULUM = "versus_car", "versus_car_laps", "versus_pendulum"

# the evaluate protocol's CSVs (results/README.md) for hebbrun.report.load's checks
load.SCHEMA.setdefault("evaluate", {
    "episodes": ["arm", "repeat", "episode", "trained_arm", "trained_repeat", "agent",
                 "trained_env", "env", "steps", "laps", "crashes", "balanced_share"],
    "runs": ["arm", "repeat", "seed", "status", "agents", "mean_laps", "mean_crashes",
             "mean_balanced_share"],
})


def colours(names: list[str]) -> dict[str, str]:
    """A distinct colour per name: the report's fixed arm colours where a name has one, the
    other colours of the cycle for the rest."""
    from hebbrun.report.figures import ARM_COLOURS

    fixed = {name: ARM_COLOURS[name] for name in names if name in ARM_COLOURS}
    free = [c for c in (arm_colour("", i) for i in range(10)) if c not in fixed.values()]
    rest = [name for name in names if name not in fixed]
    return {**fixed, **{name: free[i % len(free)] for i, name in enumerate(rest)}}


def _wall(sample: Sample) -> pd.DataFrame:
    """Per (arm, repeat) the wall time of the stage ``total`` (s)."""
    timings = sample.table("timings")
    if timings is None or timings.empty:
        return pd.DataFrame(columns=["arm", "repeat", "wall_time_s"])
    total = timings[timings["stage"].astype(str) == "total"]
    return total[["arm", "repeat", "wall_time_s"]]


def _arm_wall(sample: Sample, arm: str) -> float | None:
    """The wall time of an arm: the longest repeat (the repeats of an arm run batched, so a
    repeat's total is the time from the batch's start to its end)."""
    wall = _wall(sample)
    values = wall.loc[wall["arm"].astype(str) == arm, "wall_time_s"]
    return float(values.max()) if len(values) else None


# --------------------------------------------------------------------------- car


def tick_curves(sample: Sample) -> pd.DataFrame:
    """Per (arm, repeat, episode) of a crash_count sample, or segment of a laps sample with
    segments: ``ticks_end`` (ticks driven up to the episode's end) and ``laps_per`` (laps
    per 10,000 ticks in the episode)."""
    episodes = completed_episodes(sample).sort_values(["arm", "repeat", "episode"], kind="stable")
    if episodes.empty:
        return pd.DataFrame(columns=["arm", "repeat", "episode", "ticks_end", "laps_per"])
    episodes = episodes.copy()
    episodes["ticks_end"] = episodes.groupby(["arm", "repeat"], sort=False)["ticks"].cumsum()
    episodes["laps_per"] = episodes["laps"] / episodes["ticks"] * PER_TICKS
    return episodes


def ticks_to_success(sample: Sample) -> pd.DataFrame:
    """Per (arm, repeat): ticks driven until the end of the first crash-free 10,000-tick
    episode (NaN when the run never had one), the episodes it took and its laps."""
    curves = tick_curves(sample)
    rows = []
    for (arm, repeat), run in curves.groupby(["arm", "repeat"], sort=False):
        hit = run[run["success"].astype(bool)] if "success" in run else run.iloc[0:0]
        rows.append({"arm": str(arm), "repeat": int(repeat),
                     "ticks": float(hit["ticks_end"].iloc[0]) if len(hit) else np.nan,
                     "ticks_run": float(run["ticks"].sum()),
                     "final_laps": float(hit["laps"].iloc[0]) if len(hit) else np.nan})
    return pd.DataFrame(rows, columns=["arm", "repeat", "ticks", "ticks_run", "final_laps"])


def car_curves_figure(crash: Sample | None, laps: Sample | None):
    """Laps per 10,000 ticks against ticks driven, every agent on one axis."""
    figure, axes = new_figure(size=(9.0, 5.2))
    ax = axes[0][0]
    arms: list[str] = []
    for sample in (crash, laps):
        if sample is not None:
            arms.extend(a for a in sample.arms if a not in arms)
    palette = colours(arms)
    if crash is not None:
        curves = tick_curves(crash)
        for arm, frame in curves.groupby("arm", sort=False):
            colour = palette[str(arm)]
            for index, (_, run) in enumerate(frame.groupby("repeat", sort=True)):
                ax.plot(run["ticks_end"], run["laps_per"], marker="o", markersize=3,
                        linewidth=0.8, alpha=0.6, color=colour,
                        label=f"{arm_label(str(arm))}, crash_count (each run)"
                        if index == 0 else None)
    if laps is not None:
        curves = tick_curves(laps)
        for arm, frame in curves.groupby("arm", sort=False):
            mean = frame.groupby("episode", sort=True).agg(
                ticks_end=("ticks_end", "mean"), laps_per=("laps_per", "mean"))
            ax.plot(mean["ticks_end"], mean["laps_per"], linewidth=2.2, linestyle="--",
                    color=palette[str(arm)],
                    label=f"{arm_label(str(arm))}, laps run (mean of {frame['repeat'].nunique()})")
    ax.set_xscale("log")
    ax.set_xlabel("ticks driven, learning on (log scale)")
    ax.set_ylabel("laps per 10,000 ticks")
    ax.set_title("Learning curves on the car: crash_count episodes and the laps arm")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    return figure


def _spread(values: pd.Series) -> dict[str, float | None]:
    values = values.dropna()
    if values.empty:
        return {"mean": None, "median": None, "min": None, "max": None}
    return {"mean": float(values.mean()), "median": float(values.median()),
            "min": float(values.min()), "max": float(values.max())}


def car_table(crash: Sample | None, laps: Sample | None) -> Table:
    """Ticks to the first crash-free 10,000-tick episode, final laps and wall time per agent."""
    rows = []
    arms: list[str] = []
    for sample in (crash, laps):
        if sample is not None:
            arms.extend(a for a in sample.arms if a not in arms)
    success = ticks_to_success(crash) if crash is not None else pd.DataFrame(
        columns=["arm", "repeat", "ticks", "ticks_run", "final_laps"])
    segments = tick_curves(laps) if laps is not None else pd.DataFrame(
        columns=["arm", "repeat", "episode", "ticks_end", "laps_per"])
    for arm in arms:
        mine = success[success["arm"] == arm]
        spread = _spread(mine["ticks"])
        row: dict[str, Any] = {
            "arm": arm_label(arm), "runs": len(mine),
            "succeeded": f"{int(mine['ticks'].notna().sum())}/{len(mine)}" if len(mine) else "",
            "ticks_median": spread["median"], "ticks_min": spread["min"],
            "ticks_max": spread["max"], "final_laps": _spread(mine["final_laps"])["mean"],
            "wall_crash": _arm_wall(crash, arm) if crash is not None else None}
        seg = segments[segments["arm"] == arm]
        if len(seg):
            last = seg[seg["episode"] == seg["episode"].max()]
            row["laps_last"] = float(last["laps_per"].mean())
            row["laps_ticks"] = float(seg.groupby("repeat")["ticks"].sum().mean())
            first_clean = []
            for _, run in seg.groupby("repeat"):
                clean = run[run["crashes"] == 0]
                first_clean.append(float(clean["ticks_end"].iloc[0]) if len(clean) else np.nan)
            row["laps_clean"] = _spread(pd.Series(first_clean))["median"]
            row["wall_laps"] = _arm_wall(laps, arm)
        rows.append(row)
    columns = [Column("arm", "agent"), Column("runs", "runs", 0),
               Column("succeeded", "crash-free 10k episode"),
               Column("ticks_median", "ticks to it, median", 0),
               Column("ticks_min", "min", 0), Column("ticks_max", "max", 0),
               Column("final_laps", "final laps (mean)", 2),
               Column("wall_crash", "wall time crash_count (s)", 0)]
    if laps is not None:
        columns += [Column("laps_ticks", "laps arm ticks", 0),
                    Column("laps_clean", "laps arm: ticks to a crash-free 10k segment, median",
                           0),
                    Column("laps_last", "laps arm: laps in the last 10k ticks (mean)", 2),
                    Column("wall_laps", "wall time laps arm (s)", 0)]
    notes = ["Ticks to the first crash-free 10,000-tick episode: ticks driven (learning on) up "
             "to the end of that episode of crash_count (the protocol's success; learning stops "
             "there); the median, min and max are over the runs that had one "
             "(crash-free 10k episode: how many).",
             "Final laps: laps of that episode (MSc Fig. 5-3).",
             "Wall time: the longest repeat of the arm (its repeats run batched)."]
    if laps is not None:
        notes.append("Laps arm (versus_car_laps): the same agents learning for the whole tick "
                     "budget in one laps run (no stopping rule, no resets), one row per 10,000 "
                     "ticks; a crash-free segment: 10,000 ticks without a crash.")
    return Table(name="versus_car", title="Hebbian agents vs PPO on the car", columns=columns,
                 rows=rows, notes=notes)


# --------------------------------------------------------------------------- pendulum


def _agent_labels(sample: Sample) -> dict[str, str]:
    """Arm -> agent label (agent + modulation) from the resolved arm configs."""
    labels = {}
    for arm, flat in sample.arm_configs().items():
        agent, modulation = flat.get("agent.name"), flat.get("modulation.name")
        labels[arm] = str(agent) if modulation in (None, "none") else f"{agent}+{modulation}"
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
    palette = colours(list(dict.fromkeys(labels.values())))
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
        ax.set_title(f"theta0 = {theta:.2f}, phi0 = {phi:.2f}")
        ax.set_xlabel("training env steps (log scale)")
        ax.grid(True, alpha=0.3)
    axes[0][0].set_ylabel("balanced share of evaluation episodes (%)")
    axes[0][0].legend(fontsize=7, loc="best")
    figure.suptitle("Learning curves on the double pendulum (deterministic evaluation at each "
                    "checkpoint)")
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
                     "wall": _arm_wall(sample, str(arm))})
    columns = [Column("agent", "agent"), Column("pair", "(theta0, phi0)"),
               Column("runs", "runs", 0), Column("accuracy", "final eval accuracy % (mean)", 1),
               Column("accuracy_min", "min", 1), Column("accuracy_max", "max", 1),
               Column("steps", "training steps (mean)", 0),
               Column("episodes", "training episodes (mean)", 0),
               Column("wall", "wall time (s)", 0)]
    notes = ["Final eval accuracy: % of the evaluation episodes (deterministic policy, no "
             "output noise) that balanced for the whole horizon, at the end of training.",
             "Training ends at 10^4 episodes, the step budget, or once the last 100 training "
             "episodes all balanced; LQR does not learn (0 steps).",
             "Wall time: the longest repeat of the arm (online learners run their repeats "
             "batched; PPO trains one repeat after the other, so there it is one repeat's)."]
    return Table(name="versus_pendulum", title="Hebbian agents vs PPO vs LQR on the double "
                 "pendulum", columns=columns, rows=rows, notes=notes)


# --------------------------------------------------------------------------- evaluate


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
    envs = list(dict.fromkeys(frame["env"].astype(str)))
    car = frame["laps"].notna().any()
    rows = []
    for (arm, trained_env), group in frame.groupby(["trained_arm", "trained_env"], sort=False):
        row: dict[str, Any] = {"trained_arm": arm_label(str(arm)),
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


def generalisation_figure(sample: Sample):
    """Heat map of the generalisation matrix (mean laps, or balanced share)."""
    frame = generalisation(sample)
    car = frame["laps"].notna().any()
    value = "laps" if car else "balanced_share"
    frame = frame.assign(row=frame["trained_arm"].astype(str).map(arm_label) + " ("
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


TABLE_BUILDERS.setdefault("evaluate", evaluate_tables)


# --------------------------------------------------------------------------- sections


def figure_builders(entry: Callable[..., Any]) -> dict[str, Callable[[Sample, Context], list]]:
    """FIGURE_BUILDERS entries of this module (``entry``: build.FigureEntry)."""
    return {"evaluate": lambda sample, ctx: [entry(
        "generalisation", "Mean laps (or balanced share) of the saved agents, trained on one "
        "env (rows) and driven with learning off on another (columns).",
        generalisation_figure(sample))]}


def versus_sections(samples: list[Sample], section: Callable[..., Any],
                    entry: Callable[..., Any]) -> list[Any]:
    """The car and pendulum comparison sections of the versus presets found in ``samples``
    (``section``/``entry``: build.Section / build.FigureEntry)."""
    by_preset: dict[str, Sample] = {}
    for sample in samples:
        by_preset.setdefault(preset_name(sample.experiment), sample)  # first (newest config)
    out = []
    crash, laps = by_preset.get(CAR), by_preset.get(CAR_LAPS)
    if crash is not None or laps is not None:
        members = [r for s in (crash, laps) if s is not None for r in s.members]
        car = section(heading="Hebbian learning vs PPO: the car", protocol=None,
                      members=members,
                      about=[f"{s.experiment}: {pooled_line(s)}" for s in (crash, laps)
                             if s is not None])
        car.tables.append(car_table(crash, laps))
        car.figures.append(entry("versus_car_curves", "Laps per 10,000 ticks against the ticks "
                                 "driven with learning on: each crash_count run's episodes end to "
                                 "end (thin, markers), the laps arm's 10,000-tick segments (mean "
                                 "over its runs, dashed).", car_curves_figure(crash, laps)))
        out.append(car)
    pendulum = by_preset.get(PENDULUM)
    if pendulum is not None:
        block = section(heading="Hebbian learning vs PPO: the double pendulum",
                        protocol="angle_sweep", members=pendulum.members,
                        about=[pooled_line(pendulum)])
        block.tables.append(pendulum_table(pendulum))
        block.figures.append(entry("versus_pendulum_curves", "Evaluation accuracy against "
                                   "training env steps per start pair (each run; LQR dotted: it "
                                   "does not learn).", pendulum_figure(pendulum)))
        out.append(block)
    return out
