"""Sensor degradation (MSc sec. 2-2-4, about [1]): failure share and laps per agent against
the degraded sensor parameter, from the arms' resolved env configs.

The parameters, their thesis-protocol baselines and the claim tested are in the suite file
(``definitions.degradation`` of hebbrun/suites/msc.yaml), and so are the thresholds:
``failure_laps`` (failure in completing laps) and ``stuck_laps``. The unit of analysis is
(sample, arm): its agent + modulation names its series, its value of the one parameter that
is not at baseline its x. An arm whose parameters are all at baseline belongs to every sweep
(the thesis's point); one with two degraded parameters to none (listed).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from hebbrun.core.stats import MEAN_CI_METHOD, SHARE_CI_METHOD, share_of, summarize
from hebbrun.report import configs
from hebbrun.report.context import Context
from hebbrun.report.figures import PALETTE, new_figure
from hebbrun.report.pool import Sample, completed_runs
from hebbrun.report.summary_tables import share_text, values_text
from hebbrun.report.tables import Column, Table


@dataclass
class Sweep:
    """One degraded parameter: its cells (series x value) with their statistics."""

    parameter: str
    label: str
    categorical: bool
    thesis: Any
    cells: pd.DataFrame
    excluded: list[str] = field(default_factory=list)


def settings(ctx: Context) -> dict[str, Any] | None:
    """``definitions.degradation`` of the suites (None when no suite defines it)."""
    block = ctx.setting("degradation")
    return (block if isinstance(block, dict) and block.get("parameters") and block.get("metric")
            else None)


def _matches(key: str, parameter: str) -> bool:
    return key == parameter or key.endswith("." + parameter)


def _units(samples: list[Sample], parameters: dict[str, Any]) -> list[dict[str, Any]]:
    """(sample, arm) units with their parameter values, series key and complete runs."""
    units = []
    for sample in samples:
        runs = completed_runs(sample)
        extra_keys = [k for k in sample.label_keys
                      if not any(_matches(k, p) for p in parameters)]
        extra = configs.label(sample.flat_config, extra_keys)
        for arm, flat in sample.arm_configs().items():
            values = {p: flat.get(p, configs.freeze(spec.get("baseline")))
                      for p, spec in parameters.items()}
            agent = (str(flat.get("agent.name", arm)), str(flat.get("modulation.name", "")))
            units.append({"sample": sample, "arm": arm, "values": values, "agent": agent,
                          "extra": extra, "runs": runs[runs["arm"].astype(str) == arm]})
    return units


def _series_labels(units: list[dict[str, Any]]) -> dict[tuple, str]:
    keys = list(dict.fromkeys((u["agent"], u["extra"]) for u in units))
    agents = [k[0][0] for k in keys]
    labels = {}
    for (agent, modulation), extra in keys:
        text = agent
        if agents.count(agent) > 1 and len({k[0] for k in keys if k[0][0] == agent}) > 1:
            text += f" + {modulation}"
        if extra:
            text += f" ({extra})"
        labels[((agent, modulation), extra)] = text
    return labels


def _same(a: Any, b: Any) -> bool:
    a, b = configs.freeze(a), configs.freeze(b)
    if isinstance(a, int | float) and isinstance(b, int | float):
        return math.isclose(float(a), float(b), rel_tol=1e-9, abs_tol=1e-12)
    return a == b


def sweeps(samples: list[Sample], ctx: Context) -> list[Sweep]:
    """The sweeps found in ``samples``: one per declared parameter that varies."""
    block = settings(ctx)
    if block is None:
        return []
    parameters: dict[str, dict] = block["parameters"]
    metric = str(block["metric"])
    failure = float(ctx.setting("failure_laps", 9))
    stuck = ctx.setting("stuck_laps")
    units = [u for u in _units(samples, parameters) if metric in u["runs"]]
    labels = _series_labels(units)
    found = []
    for parameter, spec in parameters.items():
        baseline = spec.get("baseline")
        values = {configs.freeze(u["values"][parameter]) for u in units}
        if len(values) < 2:
            continue
        rows, excluded = [], []
        for unit in units:
            others = [p for p in parameters if p != parameter
                      and not _same(unit["values"][p], parameters[p].get("baseline"))]
            if others:
                if not _same(unit["values"][parameter], baseline):
                    excluded.append(f"{unit['arm']} ({', '.join(others)} also degraded)")
                continue
            laps = pd.to_numeric(unit["runs"][metric], errors="coerce").dropna()
            rows.append({"series": labels[(unit["agent"], unit["extra"])],
                         "agent": unit["agent"][0],
                         "value": configs.freeze(unit["values"][parameter]),
                         "arm": unit["arm"], "values": laps.to_numpy(float)})
        cells = _cells(rows, failure, stuck)
        categorical = any(isinstance(v, tuple | str) for v in cells["value"])
        cells = _order(cells, baseline, categorical)
        found.append(Sweep(parameter, str(spec.get("label", parameter)), categorical,
                           spec.get("thesis"), cells, excluded))
    return found


def _cells(rows: list[dict[str, Any]], failure: float, stuck: float | None) -> pd.DataFrame:
    """Pool the units of one (series, value) and compute the statistics of the cell."""
    merged: dict[tuple, dict[str, Any]] = {}
    for row in rows:
        key = (row["series"], row["value"])
        if key in merged:
            merged[key]["values"] = np.concatenate([merged[key]["values"], row["values"]])
            merged[key]["arms"].append(row["arm"])
        else:
            merged[key] = {**row, "arms": [row["arm"]]}
    out = []
    for (series, value), cell in merged.items():
        laps = cell["values"]
        summary = summarize(laps)
        failed = share_of(laps < failure)
        entry = {"series": series, "agent": cell["agent"], "value": value,
                 "arms": ", ".join(dict.fromkeys(cell["arms"])), "n": summary.n,
                 "mean": summary.mean, "ci_low": summary.ci_low, "ci_high": summary.ci_high,
                 "median": summary.median, "failed": failed}
        if stuck is not None:
            entry["stuck"] = share_of(laps < float(stuck))
        out.append(entry)
    return pd.DataFrame(out)


def _order(cells: pd.DataFrame, baseline: Any, categorical: bool) -> pd.DataFrame:
    """Series in the order the arms list them; values ascending, or for categories (dead
    sensor sets) the baseline first and then the order of the arms."""
    if cells.empty:
        return cells
    values = list(dict.fromkeys(configs.freeze(v) for v in cells["value"]))
    if categorical:
        order = sorted(values, key=lambda v: (not _same(v, baseline), values.index(v)))
    else:
        order = sorted(values, key=float)
    position = {v: i for i, v in enumerate(order)}
    series = {name: i for i, name in enumerate(dict.fromkeys(cells["series"]))}
    cells = cells.assign(position=[position[configs.freeze(v)] for v in cells["value"]],
                         series_order=[series[name] for name in cells["series"]])
    return (cells.sort_values(["series_order", "position"], kind="stable")
            .drop(columns="series_order").reset_index(drop=True))


def value_text(value: Any) -> str:
    """An x value as printed: ``none`` for no dead sensors, ``4, 6`` for two."""
    frozen = configs.freeze(value)
    if isinstance(frozen, tuple):
        return ", ".join(configs.format_value(v) for v in frozen) if frozen else "none"
    return configs.format_value(frozen)


def degradation_figure(sweep: Sweep, title: str, failure: float, stuck: float | None) -> Figure:
    """Failure share (Clopper-Pearson intervals) and mean laps (t intervals) per series."""
    figure, axes = new_figure(2, 1, size=(8.5, 7.0), sharex=True,
                           gridspec_kw={"height_ratios": [1.1, 1]})
    top, bottom = axes[0, 0], axes[1, 0]
    cells = sweep.cells
    series = list(dict.fromkeys(cells["series"])) if not cells.empty else []
    if sweep.categorical:
        ticks = cells.drop_duplicates("position").sort_values("position")
        xs = {row.position: float(row.position) for row in ticks.itertuples()}
        width = 0.05
    else:
        xs = {row.position: float(row.value) for row in cells.itertuples()}
        spread = (max(xs.values()) - min(xs.values())) if xs else 1.0
        width = 0.006 * (spread or 1.0)
    # Categories (dead sensor sets) have no order between them: markers only, no lines.
    line = "none" if sweep.categorical else "-"
    slots = 2 * len(series)
    for index, name in enumerate(series):
        mine = cells[cells["series"] == name]
        colour = PALETTE[index % len(PALETTE)]
        x0 = np.array([xs[p] for p in mine["position"]])
        x = x0 + (2 * index - (slots - 1) / 2) * width
        failed = mine["failed"].tolist()
        share = np.array([100 * f.value for f in failed])
        top.errorbar(x, share, yerr=[share - [100 * f.low for f in failed],
                                     [100 * f.high for f in failed] - share],
                     marker="o", linestyle=line, color=colour, capsize=3,
                     label=f"{name}: failed (< {failure:g} laps)")
        if stuck is not None and "stuck" in mine:
            stuck_shares = mine["stuck"].tolist()
            value = np.array([100 * f.value for f in stuck_shares])
            top.errorbar(x + width, value,
                         yerr=[value - [100 * f.low for f in stuck_shares],
                               [100 * f.high for f in stuck_shares] - value],
                         marker="v", linestyle="none" if sweep.categorical else ":",
                         color=colour, alpha=0.6, capsize=2,
                         label=f"{name}: stuck (< {stuck:g} lap)")
        mean = mine["mean"].to_numpy(float)
        bottom.errorbar(x, mean, yerr=[mean - mine["ci_low"].to_numpy(float),
                                       mine["ci_high"].to_numpy(float) - mean],
                        marker="o", linestyle=line, color=colour, capsize=3,
                        label=f"{name}: mean laps")
        bottom.scatter(x + width, mine["median"].to_numpy(float), marker="D", s=22,
                       facecolor="white", edgecolor=colour, zorder=3,
                       label="median" if index == 0 else None)
    if sweep.thesis is not None and not sweep.categorical:
        for target in (top, bottom):
            target.axvline(float(sweep.thesis), color="0.35", linestyle="--", linewidth=1,
                           label=(f"thesis protocol: {value_text(sweep.thesis)}"
                                  if target is top else None))
    top.set_ylabel("runs (%), 95% Clopper-Pearson CI")
    top.set_ylim(-5, 105)
    top.set_title(title, fontsize=10)
    top.grid(alpha=0.3)
    top.legend(fontsize=7, loc="best")
    bottom.set_ylabel("laps per run (mean, 95% t CI)")
    bottom.set_xlabel(sweep.label)
    bottom.grid(alpha=0.3)
    bottom.legend(fontsize=7, loc="best")
    if sweep.categorical and not cells.empty:
        labels = cells.drop_duplicates("position").sort_values("position")
        bottom.set_xticks(labels["position"].to_numpy(float),
                          [value_text(v) for v in labels["value"]])
    if cells.empty:
        top.text(0.5, 0.5, "no runs", ha="center", va="center", transform=top.transAxes)
    return figure


def degradation_table(sweep: Sweep, name: str, title: str, notes: list[str]) -> Table:
    """One row per series and value: n, mean laps with its t CI, median, failed, stuck."""
    rows = []
    for cell in sweep.cells.itertuples():
        row = {"series": cell.series, "value": value_text(cell.value), "arms": cell.arms,
               "n": cell.n, "mean": cell.mean, "ci_low": cell.ci_low,
               "ci_high": cell.ci_high, "median": cell.median,
               "failed": share_text(cell.failed), "failed_share": 100 * cell.failed.value}
        if "stuck" in sweep.cells:
            row["stuck"] = share_text(cell.stuck)
            row["stuck_share"] = 100 * cell.stuck.value
        rows.append(row)
    columns = [Column("series", "agent"), Column("value", sweep.label), Column("arms", "arms"),
               Column("n", "n", 0), Column("mean", "mean laps", 2),
               Column("ci_low", "95% CI low (t)", 2), Column("ci_high", "95% CI high (t)", 2),
               Column("median", "median laps", 2),
               Column("failed", "failed: k of n (share; 95% CI)"),
               Column("failed_share", "failed (%)", 1)]
    if "stuck" in sweep.cells:
        columns += [Column("stuck", "stuck: k of n (share; 95% CI)"),
                    Column("stuck_share", "stuck (%)", 1)]
    return Table(name=name, title=title, columns=columns, rows=rows,
                 notes=[*notes, MEAN_CI_METHOD + ".", SHARE_CI_METHOD + "."])


def definition_notes(ctx: Context) -> list[str]:
    """The failure and stuck definitions, with their justification, for captions."""
    failure = float(ctx.setting("failure_laps", 9))
    notes = [f"Failure in completing laps: fewer than {failure:g} laps in the run "
             f"(definitions.failure_laps: {ctx.setting('failure_justification', '')})."]
    stuck = ctx.setting("stuck_laps")
    if stuck is not None:
        notes.append(f"Stuck: fewer than {float(stuck):g} lap in the run "
                     "(definitions.stuck_laps).")
    block = settings(ctx) or {}
    if block.get("note"):
        notes.append(str(block["note"]))
    return notes


def sweep_title(experiment: str, sweep: Sweep, samples: list[Sample]) -> str:
    """Figure and table title from the data: ticks and runs per cell."""
    ticks = values_text(pd.concat([completed_runs(s).get("ticks", pd.Series(dtype=float))
                                   for s in samples]), "ticks")
    per_cell = values_text(sweep.cells["n"]) if not sweep.cells.empty else "0"
    return (f"{experiment}: failure in completing laps against {sweep.label}\n"
            f"laps run of {ticks}, {per_cell} runs per cell")
