"""What a run says when it ends: one short table per arm, printed and written to run.log.

For every arm, each of the protocol's headline columns (``ReportContract.headline``, runs.csv
columns, e.g. crash_count: success, episodes_to_success, final_laps) over the runs whose
status is ``complete``:

- a 0/1 column (``bool`` in the contract): ``k of n`` with the 95 % Clopper-Pearson
  interval of the share;
- any other column: the mean with the 95 % Student t interval and n (the finite values;
  an empty field, e.g. never succeeded, is left out of n);
- a time to an event the contract declares censored (``ReportContract.censored``, e.g.
  crash_count's ``episodes_to_success``): below its mean over the runs that got there, a
  ``(KM median)`` row over all runs, the others censored at the budget (Kaplan-Meier median
  with the interval where the log-log band crosses 1/2; "not reached" when too few got there).

The statistics (:mod:`hebbrun.core.stats`), the published values
(:mod:`hebbrun.core.published`) and the rule "compare only at the published scale"
(:mod:`hebbrun.core.scale`) are the ones the report uses: at the published scale the
published value stands beside ours (a published minimum over several arms gets a row of its
own with our minimum); otherwise the table says "reduced scale: no published comparison"
and why. Then the wall time, the results folder and the next command
(``hebbrun-report <run dir>``).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import yaml

from hebbrun.core.flat import flatten
from hebbrun.core.published import (
    DEFAULT_SUITES_DIR,
    PublishedValue,
    References,
    arm_mean,
    load_suites,
    references_of,
)
from hebbrun.core.scale import ScaleCheck, check_scale
from hebbrun.core.stats import share_of, statistic, summarize
from hebbrun.engine import results
from hebbrun.engine.run_configs import flat_arm_configs

HEADERS = ("arm", "metric", "value", "95 % CI", "n")
METHOD = ("value: mean [95 % Student t interval, cut at 0 for a count] or k of n [95 % "
          "Clopper-Pearson interval]; n: complete runs with a value")
CENSORED_METHOD = ("(KM median): Kaplan-Meier median over all complete runs, a run without "
                   "its event censored at {budgets} [95 % log-log interval]; n: runs (with "
                   "the event); the mean above it is over the runs with the event only")


class RunTable:
    """The runs.csv of one run folder with its config and manifest."""

    def __init__(self, run_dir: Path) -> None:
        self.run_dir = Path(run_dir)
        self.config: dict[str, Any] = yaml.safe_load(
            (self.run_dir / "config.yaml").read_text()) or {}
        self.manifest = results.read_manifest(self.run_dir)
        self.runs = pd.read_csv(self.run_dir / "runs.csv", dtype={"arm": str})
        self.experiment = str(self.manifest.get("experiment") or self.run_dir.parent.name)
        self.protocol = (self.config.get("protocol") or {}).get("name")
        self.arms = list(dict.fromkeys(self.runs["arm"]))
        status = self.runs["status"].astype(str)
        self.complete = self.runs[status == "complete"]
        self.incomplete = self.runs[status != "complete"]

    @functools.cached_property
    def contract(self) -> Any:
        """The run's contract as its manifest recorded it (a ``ReportContract``, parsed once),
        or None when the manifest records none or an unreadable one."""
        from hebbrun.protocols.base import ReportContract  # the contract as recorded

        try:
            return ReportContract.from_manifest(self.manifest["contract"])
        except (KeyError, ValueError):
            return None

    def bounds(self, metric: str) -> tuple[float | None, float | None]:
        """The range of ``metric`` the run's contract declares (a count cannot be negative:
        its interval is cut at 0); unbounded when the manifest records no contract."""
        return (None, None) if self.contract is None else self.contract.range_of(metric)

    def censoring(self, metric: str) -> tuple[str, str, float] | None:
        """(event column, budget key, budget) of a censored time-to-event ``metric`` (the
        contract's ``censored`` entry, the budget read from the run's config); else None."""
        if self.contract is None or metric not in self.contract.censored:
            return None
        event, key = self.contract.censored[metric]
        try:
            return event, key, float(flatten(self.config)[key])
        except (KeyError, ValueError, TypeError):
            return None

    def runs_per_arm(self) -> dict[str, int]:
        """Rows of runs.csv per arm (every status: the scale that was run)."""
        counts = self.runs.groupby("arm", sort=False).size()
        return {arm: int(counts.get(arm, 0)) for arm in self.arms}

    def scale(self, references: References) -> tuple[ScaleCheck, Any]:
        """The published-scale check of this run and its suite entry."""
        spec = references.spec_for(self.experiment, self.protocol)
        return check_scale(spec, flatten(self.config), flat_arm_configs(self.config),
                           self.runs_per_arm()), spec


def _number(value: float) -> str:
    return "" if value is None or not math.isfinite(value) else f"{value:.3f}"


def _interval(low: float, high: float, percent: bool = False) -> str:
    if not (math.isfinite(low) and math.isfinite(high)):
        return ""
    if percent:
        return f"[{100 * low:.0f} %, {100 * high:.0f} %]"
    return f"[{low:.3f}, {high:.3f}]"


def _published(row: dict[str, Any]) -> str:
    if "published" not in row:
        return ""
    statistic = row.get("statistic", "mean")
    return f"{row['published']:g}" + ("" if statistic == "mean" else f" ({statistic})")


def _values(frame: pd.DataFrame, metric: str) -> pd.Series:
    return pd.to_numeric(frame[metric], errors="coerce")


def _cells(frame: pd.DataFrame, metric: str, binary: bool,
           bounds: tuple[float | None, float | None] = (None, None)) -> dict[str, str]:
    """value, interval (cut to ``bounds``) and n of one arm's metric."""
    values = _values(frame, metric).dropna()
    if binary:
        share = share_of(values > 0)
        return {"value": share.text(), "ci": _interval(share.low, share.high, percent=True),
                "n": str(share.n)}
    summary = summarize(values, bounds)
    return {"value": _number(summary.mean), "ci": _interval(summary.ci_low, summary.ci_high),
            "n": str(summary.n)}


def _km_cells(frame: pd.DataFrame, metric: str, event: str, _key: str,
              budget: float) -> dict[str, str]:
    """The Kaplan-Meier median [interval] of one arm's censored ``metric``."""
    from hebbrun.core.comparisons import km_median

    hit = (_values(frame, event) > 0).to_numpy()
    times = _values(frame, metric).where(hit, budget).to_numpy(float)
    keep = np.isfinite(times)
    estimate = km_median(times[keep], hit[keep]) if keep.any() else None
    if estimate is None or estimate.median is None:
        value, ci = "not reached", ""
    else:
        value = _number(estimate.median)
        ci = "[{}, {}]".format(*("-" if b is None else f"{b:.3f}"
                                 for b in (estimate.low, estimate.high)))
    return {"value": value, "ci": ci, "n": f"{int(keep.sum())} ({int(hit[keep].sum())})"}


def _pooled(table: RunTable, metric: str, reference: PublishedValue) -> dict[str, str]:
    """A published statistic over several arms (or of an arm that was not run) and ours
    over the same pooled runs."""
    ran = set(reference.arms) & set(table.arms)
    arms = " + ".join(reference.arms) + ("" if ran else " (not run)")
    values = _values(table.complete[table.complete["arm"].isin(reference.arms)], metric)
    ours = statistic(values, reference.statistic) if ran else math.nan
    return {"arm": arms, "metric": f"{metric} ({reference.statistic})", "value": _number(ours),
            "ci": "", "n": str(int(values.notna().sum()) if ran else 0),
            "published": _published(reference)}


def _published(reference: PublishedValue | None) -> str:
    if reference is None:
        return ""
    return f"{reference.value:g}" + ("" if reference.statistic == "mean"
                                     else f" ({reference.statistic})")


def headline_rows(table: RunTable, headline: Sequence[str], binary: Sequence[str],
                  references: Sequence[PublishedValue]) -> list[dict[str, str]]:
    """The table's rows (printed cells): per arm each headline column, then the published
    values that are not one arm's mean (e.g. a minimum over two arms).

    Args:
        references: the published values to show (none below the published scale).
    """
    runs = table.complete
    rows: list[tuple[int, int, dict[str, str]]] = []
    for order, metric in enumerate(headline):
        if metric not in runs:
            continue
        mine = [r for r in references if r.metric == metric]
        for index, arm in enumerate(table.arms):
            reference = next((r for r in mine if arm_mean(r, arm)), None)
            cells = {"arm": arm, "metric": metric, "published": _published(reference),
                     **_cells(runs[runs["arm"] == arm], metric, metric in binary,
                              table.bounds(metric))}
            rows.append((index, order, cells))
            censoring = table.censoring(metric)
            if censoring:
                rows.append((index, order + 0.5, {
                    "arm": arm, "metric": f"{metric} (KM median)", "published": "",
                    **_km_cells(runs[runs["arm"] == arm], metric, *censoring)}))
        for reference in mine:
            if not (len(reference.arms) == 1 and arm_mean(reference, reference.arms[0])
                    and reference.arms[0] in table.arms):
                rows.append((len(table.arms), order, _pooled(table, metric, reference)))
    return [cells for *_, cells in sorted(rows, key=lambda item: item[:2])]


def scale_lines(scale: ScaleCheck) -> list[str]:
    """Whether published values are shown, and why not."""
    if scale.comparable:
        return ["at the published scale: published values beside ours",
                f"  the published scale: {scale.published}"]
    if not scale.published:
        return ["no published values for this experiment"]
    return [f"{scale.kind}: no published comparison ({'; '.join(scale.differences)})",
            f"  the published scale: {scale.published}"]


def wall_time_text(seconds: float) -> str:
    """``8.4 s``, ``3 min 05 s``, ``2 h 07 min``."""
    if seconds < 60:
        return f"{seconds:.1f} s"
    minutes, secs = divmod(int(round(seconds)), 60)
    if minutes < 60:
        return f"{minutes} min {secs:02d} s"
    hours, minutes = divmod(minutes, 60)
    return f"{hours} h {minutes:02d} min"


def _layout(rows: list[dict[str, str]], with_published: bool) -> list[str]:
    keys = ["arm", "metric", "value", "ci", "n"] + (["published"] if with_published else [])
    headers = list(HEADERS) + (["published"] if with_published else [])
    right = {"value", "n"}
    widths = [max(len(h), *(len(r.get(k, "")) for r in rows)) for k, h in zip(keys, headers)]

    def line(cells: list[str]) -> str:
        return "  ".join(c.rjust(w) if k in right else c.ljust(w)
                         for k, c, w in zip(keys, cells, widths)).rstrip()

    return [line(headers), *(line([r.get(k, "") for k in keys]) for r in rows)]


def _excluded_line(table: RunTable) -> list[str]:
    other = table.incomplete
    counts = other.groupby([other["arm"], other["status"].astype(str)], sort=False).size()
    parts = [f"{arm} {int(count)} {status}" for (arm, status), count in counts.items()]
    return ["not in the figures (see run.log): " + ", ".join(parts)] if parts else []


def run_summary(run_dir: Path, headline: Sequence[str], binary: Sequence[str] = (),
                wall_time_s: float | None = None, resumed: bool = False,
                references: References | None = None) -> str:
    """The end-of-run table of a complete run folder (see the module docstring).

    Args:
        run_dir: the run folder (manifest, config.yaml and runs.csv written).
        headline: the protocol's headline runs.csv columns, in order.
        binary: those of them that are 0/1 (``bool`` in the protocol's contract).
        wall_time_s: this process's wall time (None: the manifest's).
        resumed: the run was resumed (the wall time is this resume's).
        references: published values (default: the suites in ``hebbrun/suites``).
    """
    table = RunTable(run_dir)
    if references is None:
        references = References(load_suites(DEFAULT_SUITES_DIR))
    scale, spec = table.scale(references)
    shown = [r for m in headline for r in references_of(spec, m)] if scale.comparable else []
    rows = headline_rows(table, headline, binary, shown)
    per_arm = table.runs_per_arm()
    repeats = sorted(set(per_arm.values()))
    counts = (f"{len(per_arm)} arm(s) x {repeats[0]} repeat(s)" if len(repeats) == 1 else
              ", ".join(f"{arm} {n}" for arm, n in per_arm.items()) + " repeats")
    manifest = table.manifest
    wall = wall_time_s if wall_time_s is not None else manifest.get("wall_time_s")
    took = f", wall time {wall_time_text(float(wall))}" if wall is not None else ""
    lines = [f"{table.experiment} {Path(run_dir).name}: {counts}, "
             f"{manifest.get('status', '?')}{took}{' (this resume)' if resumed and took else ''}"]
    if rows:
        lines += _layout(rows, with_published=any(r["published"] for r in rows))
        lines.append(METHOD)
        budgets = {m: table.censoring(m) for m in headline if table.censoring(m)}
        if budgets and any(r["metric"].endswith("(KM median)") for r in rows):
            lines.append(CENSORED_METHOD.format(budgets=", ".join(
                f"its budget ({m}: {key} = {budget:g})"
                for m, (_, key, budget) in budgets.items())))
        lines += scale_lines(scale)
    else:
        lines.append(f"protocol {table.protocol} declares no headline figures")
    lines += _excluded_line(table)
    objective = manifest.get("objective") or {}
    if objective.get("spec"):
        value = objective.get("value")
        lines.append(f"objective {objective['spec']}: "
                     f"{'nan' if value is None else format(float(value), '.6g')}")
    lines.append(f"results: {run_dir}")
    lines.append(f"next: hebbrun-report {run_dir}")
    return "\n".join(lines)
