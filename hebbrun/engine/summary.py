"""What a run says when it ends: one short table per arm, printed and written to run.log.

For every arm, each of the protocol's headline columns (``Protocol.headline``, runs.csv
columns, e.g. crash_count: success, episodes_to_success, final_laps) over the runs whose
status is ``complete``:

- a 0/1 column (the protocol writes booleans): ``k of n`` with the 95 % Clopper-Pearson
  interval of the share;
- any other column: the mean with the 95 % Student t interval and n (the finite values;
  an empty field, e.g. never succeeded, is left out of n).

The statistics, the published values and the rule "compare only at the published scale" are
the report's (:mod:`hebbrun.core.stats`, :func:`hebbrun.report.metrics.summary_rows`,
:func:`hebbrun.report.scale.check_scale`): at the published scale the published value stands
beside ours (a published minimum over several arms gets a row of its own with our minimum);
otherwise the table says "reduced scale: no published comparison" and why. Then the wall
time, the results folder and the next command (``hebbrun-report <run dir>``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import yaml

from hebbrun.core.stats import share_of
from hebbrun.engine import results
from hebbrun.report.load import RunData, read_csv
from hebbrun.report.metrics import Context, completed_runs, incomplete_runs, summary_rows
from hebbrun.report.pool import Sample, group_runs
from hebbrun.report.published import DEFAULT_SUITES_DIR, References, load_suites
from hebbrun.report.scale import ScaleCheck, check_scale

HEADERS = ("arm", "metric", "value", "95 % CI", "n")
METHOD = ("value: mean [95 % Student t interval] or k of n [95 % Clopper-Pearson interval]; "
          "n: complete runs with a value")


def read_sample(run_dir: Path) -> Sample:
    """The run folder as a one-run report sample (its runs.csv, config and manifest)."""
    run_dir = Path(run_dir)
    config = yaml.safe_load((run_dir / "config.yaml").read_text()) or {}
    manifest = results.read_manifest(run_dir)
    run = RunData(path=run_dir, experiment=str(manifest.get("experiment") or run_dir.parent.name),
                  run_id=run_dir.name, protocol=(config.get("protocol") or {}).get("name"),
                  status=str(manifest.get("status")), config=config, manifest=manifest,
                  tables={"runs": read_csv(run_dir / "runs.csv")})
    return group_runs([run])[0]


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


def headline_rows(sample: Sample, headline: Sequence[str], binary: Sequence[str],
                  ctx: Context) -> list[dict[str, str]]:
    """The table's rows (printed cells): per arm each headline column, then the published
    values that are not one arm's mean (e.g. a minimum over two arms)."""
    runs = completed_runs(sample)
    arms = sample.arms
    rows: list[tuple[int, int, dict[str, str]]] = []
    for order, metric in enumerate(headline):
        if metric not in runs:
            continue
        for stat in summary_rows(runs, metric, arms, ctx):
            arm = str(stat["arm"])
            cells = {"arm": arm, "metric": metric, "published": _published(stat)}
            if arm in arms and stat.get("statistic") == "mean":
                if metric in binary:
                    values = runs.loc[runs["arm"].astype(str) == arm, metric].dropna()
                    share = share_of(values.astype(float) > 0)
                    cells.update(value=f"{share.text()}",
                                 ci=_interval(share.low, share.high, percent=True),
                                 n=str(share.n))
                else:
                    cells.update(value=_number(stat["value"]),
                                 ci=_interval(stat["ci_low"], stat["ci_high"]),
                                 n=str(stat["n"]))
                rows.append((arms.index(arm), order, cells))
            else:  # a published statistic over several arms (or of an arm we did not run)
                cells.update(metric=f"{metric} ({stat.get('statistic')})",
                             value=_number(stat.get("value", math.nan)), ci="",
                             n=str(stat.get("n", 0)))
                rows.append((len(arms), order, cells))
    return [cells for *_, cells in sorted(rows, key=lambda item: item[:2])]


def scale_lines(scale: ScaleCheck) -> list[str]:
    """Whether published values are shown, and why not."""
    if scale.comparable:
        return ["at the published scale: published values beside ours",
                f"  the published scale: {scale.published}"]
    if not scale.published:
        return ["no published values for this experiment"]
    return [f"reduced scale: no published comparison ({'; '.join(scale.differences)})",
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


def _excluded_line(sample: Sample) -> list[str]:
    parts = [f"{arm} {count} {status}" for arm, status, count in incomplete_runs(sample)]
    return ["not in the figures (see run.log): " + ", ".join(parts)] if parts else []


def run_summary(run_dir: Path, headline: Sequence[str], binary: Sequence[str] = (),
                wall_time_s: float | None = None, resumed: bool = False,
                references: References | None = None) -> str:
    """The end-of-run table of a complete run folder (see the module docstring).

    Args:
        run_dir: the run folder (manifest, config.yaml and runs.csv written).
        headline: the protocol's headline runs.csv columns, in order.
        binary: those of them that are 0/1 (the protocol wrote booleans).
        wall_time_s: this process's wall time (None: the manifest's).
        resumed: the run was resumed (the wall time is this resume's).
        references: published values (default: the suites in ``hebbrun/suites``).
    """
    sample = read_sample(run_dir)
    if references is None:
        references = References(load_suites(DEFAULT_SUITES_DIR))
    spec = references.spec_for(sample.experiment, sample.protocol)
    scale = check_scale(sample, spec)
    ctx = Context(spec=spec, scale=scale, definitions=references.definitions)
    rows = headline_rows(sample, headline, binary, ctx)
    per_arm = sample.runs_per_arm()
    repeats = sorted(set(per_arm.values()))
    counts = (f"{len(per_arm)} arm(s) x {repeats[0]} repeat(s)" if len(repeats) == 1 else
              ", ".join(f"{arm} {n}" for arm, n in per_arm.items()) + " repeats")
    manifest = sample.members[0].manifest
    wall = wall_time_s if wall_time_s is not None else manifest.get("wall_time_s")
    took = f", wall time {wall_time_text(float(wall))}" if wall is not None else ""
    lines = [f"{sample.experiment} {Path(run_dir).name}: {counts}, "
             f"{manifest.get('status', '?')}{took}{' (this resume)' if resumed and took else ''}"]
    if rows:
        lines += _layout(rows, with_published=any(r["published"] for r in rows))
        lines.append(METHOD)
        lines += scale_lines(scale)
    else:
        lines.append(f"protocol {sample.protocol} declares no headline figures")
    lines += _excluded_line(sample)
    objective = manifest.get("objective") or {}
    if objective.get("spec"):
        value = objective.get("value")
        lines.append(f"objective {objective['spec']}: "
                     f"{'nan' if value is None else format(float(value), '.6g')}")
    lines.append(f"results: {run_dir}")
    lines.append(f"next: hebbrun-report {run_dir}")
    return "\n".join(lines)
