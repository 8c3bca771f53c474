"""Sensor degradation (MSc sec. 2-2-4, about [1]): failure share and laps per agent against
the degraded sensor parameter, from the arms' resolved env configs.

The parameters, their thesis-protocol baselines and the claim tested are in the suite file
(``definitions.degradation`` of hebbrun/suites/msc.yaml), and so are the thresholds:
``failure_laps`` (failure in completing laps) and ``stuck_laps``. The unit of analysis is
(sample, arm): its agent + modulation names its series (with the settings in which an arm
departs from the other arms of its agent, e.g. an ablation's frozen encoder), its value of
the one parameter that is not at baseline its x. An arm whose parameters are all at baseline
belongs to every sweep (the thesis's point); one with two degraded parameters to none (listed).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from hebbrun.core.comparisons import fisher_shares, holm, mann_whitney, median_interval
from hebbrun.core.stats import (
    MEAN_CI_METHOD,
    SHARE_CI_METHOD,
    UNBOUNDED,
    Bounds,
    clip_interval,
    share_of,
    summarize,
)
from hebbrun.report import configs
from hebbrun.report.context import Context
from hebbrun.report.figures import PALETTE, figure_title, new_figure, no_data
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


def _variants(arms: dict[str, dict[str, Any]], parameters: dict[str, Any]) -> dict[str, str]:
    """Per arm, the settings (other than the degraded parameters) in which it departs from the
    most common value among the arms of its agent and modulation (an ablation's
    ``agent.encoder_learning=false``, ``agent.buffer_capacity=100``; empty for the usual
    arm): they tell the series apart, so that variants are never pooled as one agent."""
    groups: dict[tuple[str, str], list[str]] = {}
    for arm, flat in arms.items():
        key = (str(flat.get("agent.name", arm)), str(flat.get("modulation.name", "")))
        groups.setdefault(key, []).append(arm)
    out = {arm: "" for arm in arms}
    for members in groups.values():
        keys = [k for k in dict.fromkeys(k for arm in members for k in arms[arm])
                if not any(_matches(k, p) for p in parameters)]
        for key in keys:
            seen = [repr(configs.freeze(arms[arm].get(key))) for arm in members]
            if len(set(seen)) < 2:
                continue
            usual = max(dict.fromkeys(seen), key=seen.count)  # the first most common value
            for arm, value in zip(members, seen):
                if value != usual:
                    part = configs.label(arms[arm], [key])
                    out[arm] = f"{out[arm]}, {part}" if out[arm] else part
    return out


def _units(samples: list[Sample], parameters: dict[str, Any]) -> list[dict[str, Any]]:
    """(sample, arm) units with their parameter values, series key and complete runs."""
    units = []
    for sample in samples:
        runs = completed_runs(sample)
        extra_keys = [k for k in sample.label_keys
                      if not any(_matches(k, p) for p in parameters)]
        extra = configs.label(sample.flat_config, extra_keys)
        arms = sample.arm_configs()
        variants = _variants(arms, parameters)
        for arm, flat in arms.items():
            values = {p: flat.get(p, configs.freeze(spec.get("baseline")))
                      for p, spec in parameters.items()}
            agent = (str(flat.get("agent.name", arm)), str(flat.get("modulation.name", "")))
            units.append({"sample": sample, "arm": arm, "values": values, "agent": agent,
                          "variant": variants[arm], "extra": extra,
                          "runs": runs[runs["arm"].astype(str) == arm]})
    return units


def _series_labels(units: list[dict[str, Any]]) -> dict[tuple, str]:
    """``agent [+ modulation] [variant] (sample settings)`` per series key."""
    keys = list(dict.fromkeys((u["agent"], u["variant"], u["extra"]) for u in units))
    agents = [k[0][0] for k in keys]
    labels = {}
    for (agent, modulation), variant, extra in keys:
        text = agent
        if agents.count(agent) > 1 and len({k[0] for k in keys if k[0][0] == agent}) > 1:
            text += f" + {modulation}"
        if variant:
            text += f" [{variant}]"
        if extra:
            text += f" ({extra})"
        labels[((agent, modulation), variant, extra)] = text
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
    bounds = samples[0].contract.range_of(metric) if samples else (None, None)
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
            rows.append({"series": labels[(unit["agent"], unit["variant"], unit["extra"])],
                         "agent": unit["agent"][0],
                         "value": configs.freeze(unit["values"][parameter]),
                         "arm": unit["arm"], "values": laps.to_numpy(float)})
        cells = _cells(rows, failure, stuck, bounds)
        categorical = any(isinstance(v, tuple | str) for v in cells["value"])
        cells = _order(cells, baseline, categorical)
        found.append(Sweep(parameter, str(spec.get("label", parameter)), categorical,
                           spec.get("thesis"), cells, excluded))
    return found


def _cells(rows: list[dict[str, Any]], failure: float, stuck: float | None,
           bounds: Bounds = UNBOUNDED) -> pd.DataFrame:
    """Pool the units of one (series, value) and compute the statistics of the cell (the
    interval of the mean cut to the metric's ``bounds``)."""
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
        summary = summarize(laps, bounds)
        failed = share_of(laps < failure)
        middle = median_interval(laps)
        low, high = clip_interval(float("nan") if middle.low is None else middle.low,
                                  float("nan") if middle.high is None else middle.high, bounds)
        entry = {"series": series, "agent": cell["agent"], "value": value,
                 "arms": ", ".join(dict.fromkeys(cell["arms"])), "n": summary.n,
                 "mean": summary.mean, "ci_low": summary.ci_low, "ci_high": summary.ci_high,
                 "median": summary.median, "median_low": low, "median_high": high,
                 "coverage": middle.coverage, "failed": failed, "values": laps}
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
    figure_title(top, title, fontsize=10)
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


def degradation_table(sweep: Sweep, name: str, title: str, notes: list[str],
                      failure: float = 9.0, stuck: float | None = None) -> Table:
    """One row per series and value: n, the median laps with its distribution-free interval,
    mean laps with its t CI, the stuck share and the threshold-based failure share (one column
    among them, labelled with its threshold)."""
    rows = []
    for cell in sweep.cells.itertuples():
        row = {"series": cell.series, "value": value_text(cell.value), "arms": cell.arms,
               "n": cell.n, "mean": cell.mean, "ci_low": cell.ci_low,
               "ci_high": cell.ci_high, "median": cell.median,
               "median_low": cell.median_low, "median_high": cell.median_high,
               "coverage": cell.coverage,
               "failed": share_text(cell.failed), "failed_share": 100 * cell.failed.value}
        if "stuck" in sweep.cells:
            row["stuck"] = share_text(cell.stuck)
            row["stuck_share"] = 100 * cell.stuck.value
        rows.append(row)
    columns = [Column("series", "agent"), Column("value", sweep.label), Column("arms", "arms"),
               Column("n", "n", 0), Column("median", "median laps", 2),
               Column("median_low", "95% low (order statistics)", 2),
               Column("median_high", "95% high (order statistics)", 2),
               Column("coverage", "coverage", 3),
               Column("mean", "mean laps", 2),
               Column("ci_low", "95% CI low (t)", 2), Column("ci_high", "95% CI high (t)", 2)]
    if "stuck" in sweep.cells:
        columns += [Column("stuck", f"stuck (< {stuck:g} lap): k of n (share; 95% CI)"
                                    if stuck is not None else "stuck: k of n (share; 95% CI)"),
                    Column("stuck_share", "stuck (%)", 1)]
    columns += [Column("failed", f"failed (< {failure:g} laps): k of n (share; 95% CI)"),
                Column("failed_share", "failed (%)", 1)]
    return Table(name=name, title=title, columns=columns, rows=rows,
                 notes=[*notes, MEDIAN_METHOD, MEAN_CI_METHOD + ".", SHARE_CI_METHOD + "."])


MEDIAN_METHOD = ("Median laps: the sample median with the distribution-free interval "
                 "[x_(j), x_(n+1-j)] from order statistics (coverage: what it covers at this "
                 "n, at least 95% from n = 6 on; below that the range), cut to the range of "
                 "laps.")


def compared_pairs(sweep: Sweep, ctx_pairs: Any) -> list[tuple[str, str]]:
    """The (series, series) pairs compared in each cell: ``definitions.degradation.compare``
    (pairs of agent names, the first compared with the second: every variant of the first
    with the second), plus each variant against its agent's usual arm (an ablation), else
    every pair of series."""
    series = list(dict.fromkeys(sweep.cells["series"])) if not sweep.cells.empty else []
    agents = dict(zip(sweep.cells["series"], sweep.cells["agent"])) if series else {}
    if ctx_pairs:
        pairs = []
        for first, second in ctx_pairs:
            for a in series:
                for b in series:
                    if (agents[a] == str(first) and agents[b] == str(second)
                            and agents_extra(a, agents[a]) == agents_extra(b, agents[b])):
                        pairs.append((a, b))
        # an ablation: each variant of an agent also against the agent's usual arm
        for a in series:
            usual = _usual_series(a, agents[a])
            if usual != a and usual in series and (a, usual) not in pairs:
                pairs.append((a, usual))
        return pairs
    return [(a, b) for i, a in enumerate(series) for b in series[i + 1:]]


def _usual_series(series: str, agent: str) -> str:
    """The label of ``series`` without its variant (``raahn [agent.buffer=fifo] (x=1)`` ->
    ``raahn (x=1)``)."""
    rest = series[len(agent):]
    if not rest.startswith(" [") or "]" not in rest:
        return series
    return agent + rest[rest.index("]") + 1:]


def agents_extra(series: str, agent: str) -> str:
    """What a series label adds to its agent from the sample's settings (the part in
    parentheses; an arm's variant, in brackets, is not part of it: every variant of A is
    compared with B)."""
    return series[len(agent):].split(" (", 1)[1] if " (" in series[len(agent):] else ""


def comparison_rows(sweep: Sweep, pairs: list[tuple[str, str]], failure: float,
                    stuck: float | None) -> tuple[list[dict[str, Any]], int]:
    """Per value and pair (A, B): Mann-Whitney on the laps, Fisher on the failed and the stuck
    shares; every p of the table Holm-adjusted together. Returns the rows and m."""
    rows: list[dict[str, Any]] = []
    cells = {(c.series, configs.freeze(c.value)): c for c in sweep.cells.itertuples()}
    values = list(dict.fromkeys(configs.freeze(v) for v in sweep.cells["value"])) \
        if not sweep.cells.empty else []
    for value in values:
        for a, b in pairs:
            first, second = cells.get((a, value)), cells.get((b, value))
            if first is None or second is None or not (first.n and second.n):
                continue
            ranks = mann_whitney(first.values, second.values)
            row = {"value": value_text(value), "a": a, "b": b, "n_a": first.n, "n_b": second.n,
                   "median_a": first.median, "median_b": second.median,
                   "p_laps": ranks.p_value, "better": ranks.probability_of_improvement,
                   "failed_a": share_text(first.failed), "failed_b": share_text(second.failed),
                   "p_failed": fisher_shares(first.failed.k, first.failed.n, second.failed.k,
                                             second.failed.n)}
            if stuck is not None and "stuck" in sweep.cells:
                row.update(stuck_a=share_text(first.stuck), stuck_b=share_text(second.stuck),
                           p_stuck=fisher_shares(first.stuck.k, first.stuck.n,
                                                 second.stuck.k, second.stuck.n))
            rows.append(row)
    keys = [(i, key) for i, row in enumerate(rows) for key in ("p_laps", "p_stuck", "p_failed")
            if key in row]
    adjusted = holm([rows[i][key] for i, key in keys]) if keys else []
    for (i, key), p in zip(keys, adjusted, strict=True):
        rows[i][f"{key}_holm"] = float(p)
    return rows, len(keys)


def comparison_table(sweep: Sweep, name: str, title: str, notes: list[str], failure: float,
                     stuck: float | None, pairs: list[tuple[str, str]]) -> Table:
    """Between the compared series in each cell: the laps distributions (Mann-Whitney, with
    the probability that a run of A drives more laps than one of B), the stuck shares and the
    threshold-based failure shares (Fisher), Holm over every p of the table."""
    rows, m = comparison_rows(sweep, pairs, failure, stuck)
    columns = [Column("value", sweep.label), Column("a", "agent A"), Column("b", "agent B"),
               Column("n_a", "n A", 0), Column("n_b", "n B", 0),
               Column("median_a", "median laps A", 2), Column("median_b", "median laps B", 2),
               Column("better", "P(A > B) laps", 2), Column("p_laps", "p laps (MW)", 4),
               Column("p_laps_holm", "p laps (MW, Holm)", 4)]
    if stuck is not None:
        columns += [Column("stuck_a", f"stuck A (< {stuck:g} lap)"),
                    Column("stuck_b", f"stuck B (< {stuck:g} lap)"),
                    Column("p_stuck", "p stuck (Fisher)", 4),
                    Column("p_stuck_holm", "p stuck (Fisher, Holm)", 4)]
    columns += [Column("failed_a", f"failed A (< {failure:g} laps)"),
                Column("failed_b", f"failed B (< {failure:g} laps)"),
                Column("p_failed", "p failed (Fisher)", 4),
                Column("p_failed_holm", "p failed (Fisher, Holm)", 4)]
    return Table(name=name, title=title, columns=columns, rows=rows, notes=[
        *notes,
        "Pairs compared: " + ("; ".join(f"{a} (A) with {b} (B)" for a, b in pairs) or "none")
        + " (definitions.degradation.compare, else every pair of agents).",
        "p laps: two-sided Mann-Whitney U test of the whole laps distributions of A and B "
        "in the cell; P(A > B): the probability that a run of A drives more laps than a run "
        "of B (ties half).",
        "p stuck / p failed: two-sided Fisher exact test of the two shares; the failure share "
        f"depends on its threshold ({failure:g} laps): read it with the laps distributions.",
        f"Holm: the {m} p-values of this table adjusted together (Holm's step-down method)."])


def distribution_figure(sweep: Sweep, title: str, failure: float,
                        stuck: float | None) -> Figure:
    """The whole laps distribution per cell: a violin per series and value with its median
    and quartiles, the runs as points, and the failure and stuck thresholds as lines."""
    figure, axes = new_figure(size=(max(8.5, 1.1 * max(len(sweep.cells), 1)), 5.0))
    ax = axes[0, 0]
    cells = sweep.cells
    series = list(dict.fromkeys(cells["series"])) if not cells.empty else []
    width = 0.8 / max(len(series), 1)
    rng = np.random.default_rng(0)  # jitter only; fixed so the figure is reproducible
    for index, name in enumerate(series):
        mine = cells[cells["series"] == name]
        colour = PALETTE[index % len(PALETTE)]
        x = mine["position"].to_numpy(float) + (index - (len(series) - 1) / 2) * width
        data = [np.asarray(v, dtype=float) for v in mine["values"]]
        shown = [(xi, d) for xi, d in zip(x, data, strict=True) if d.size]
        if not shown:
            continue
        spread = [d for _, d in shown]
        varied = [(xi, d) for xi, d in shown if np.ptp(d) > 0]
        if varied:
            parts = ax.violinplot([d for _, d in varied], positions=[xi for xi, _ in varied],
                                  widths=width * 0.9, showextrema=False)
            for body in parts["bodies"]:
                body.set_facecolor(colour)
                body.set_alpha(0.3)
        for xi, d in shown:
            ax.scatter(xi + rng.uniform(-0.15, 0.15, d.size) * width, d, s=6, color=colour,
                       alpha=0.6, linewidths=0)
        ax.scatter([xi for xi, _ in shown], [np.median(d) for d in spread], marker="D", s=26,
                   facecolor="white", edgecolor=colour, zorder=3, label=f"{name}: median")
        q1 = [np.quantile(d, 0.25) for d in spread]
        q3 = [np.quantile(d, 0.75) for d in spread]
        ax.vlines([xi for xi, _ in shown], q1, q3, color=colour, linewidth=2.5,
                  label=f"{name}: quartiles and runs")
    ax.axhline(failure, color="crimson", linestyle="--", linewidth=1,
               label=f"failure threshold ({failure:g} laps)")
    if stuck is not None:
        ax.axhline(stuck, color="0.3", linestyle=":", linewidth=1,
                   label=f"stuck threshold ({stuck:g} lap)")
    if not cells.empty:
        ticks = cells.drop_duplicates("position").sort_values("position")
        ax.set_xticks(ticks["position"].to_numpy(float), [value_text(v) for v in ticks["value"]])
    ax.set_xlabel(sweep.label)
    ax.set_ylabel("laps per run (laps)")
    figure_title(ax, title, fontsize=10)
    ax.grid(alpha=0.3, axis="y")
    ax.legend(fontsize=7, loc="best")
    if cells.empty:
        no_data(ax, "no runs")
    return figure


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
