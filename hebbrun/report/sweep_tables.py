"""The PPO angle sweep in the layouts of BSc Tables 5 and 6, ours beside the thesis's.

The thesis's columns and our differences are shown only when the sample is at the published
scale (the five checkpoints, 100 evaluation episodes; :mod:`hebbrun.core.scale`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pandas as pd

from hebbrun.core.published import ExperimentSpec, thesis_minutes
from hebbrun.report.metrics import Context, context_notes
from hebbrun.report.pool import Sample
from hebbrun.report.tables import Column, Table

SWEEP_ROUND = 3
#: columns that hold the thesis's values or our difference to them
THESIS_COLUMNS = {"thesis_reward", "thesis_accuracy", "thesis_time_min", "accuracy_diff",
                  "time_diff"}


def sweep_checkpoints(run: Sample) -> pd.DataFrame:
    """checkpoints.csv joined with the wall time of each checkpoint (timings ``ep<N>``).

    Columns added: ``theta``, ``phi`` (rounded start pair) and ``time_min``.
    """
    checkpoints = run.table("checkpoints")
    if checkpoints is None or checkpoints.empty:
        return pd.DataFrame()
    frame = checkpoints.copy()
    frame["theta"] = frame["start_theta"].astype(float).round(SWEEP_ROUND)
    frame["phi"] = frame["start_phi"].astype(float).round(SWEEP_ROUND)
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


def published_sweep(spec: ExperimentSpec | None, key: str) -> tuple[pd.DataFrame, str]:
    """A BSc table from the suite (``published_checkpoints`` / ``published_overall``) and
    its source; adds rounded ``theta``/``phi`` and ``time_min`` (decimal minutes)."""
    block = (spec.extras.get(key) if spec else None) or {}
    rows = pd.DataFrame(block.get("rows", []))
    if not rows.empty:
        rows["theta"] = rows["theta"].astype(float).round(SWEEP_ROUND)
        rows["phi"] = rows["phi"].astype(float).round(SWEEP_ROUND)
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
    return published_sweep(ctx.spec, key)


def _shown(ctx: Context, columns: list[Column]) -> list[Column]:
    return [c for c in columns if ctx.comparable or c.key not in THESIS_COLUMNS]


def _checkpoints(ours: pd.DataFrame) -> str:
    if ours.empty:
        return "(none)"
    return ", ".join(f"{int(e):,}" for e in sorted(ours["episodes"].astype(int).unique()))


def sweep_checkpoint_table(run: Sample, ctx: Context) -> Table:
    """BSc Table 6 layout: per start pair and checkpoint, our values beside the thesis's."""
    ours = sweep_checkpoints(run)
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


def sweep_overall_table(run: Sample, ctx: Context) -> Table:
    """BSc Table 5 layout: per start pair, the last checkpoint and checkpoint-averaged accuracy."""
    ours = sweep_checkpoints(run)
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
