"""Is a sample at the scale of the published protocol? Only then are the numbers compared.

The suite entry of an experiment says how the thesis measured its numbers::

    published_scale:
      runs: 200                       # runs per arm (a pooled sample may have more)
      config: {protocol.ticks: 10000, env.track: raahn}

A sample is comparable when every listed config key has the published value (for
``agent.*``, ``modulation.*`` and ``env.*`` keys: in every arm's resolved config) and each
arm the thesis reports has at least ``runs`` runs. Otherwise the report marks it "reduced
scale, not comparable", shows no published values beside it and no difference column. The
end-of-run summary applies the same check to the one run it describes.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from hebbrun.core.flat import format_value, freeze
from hebbrun.core.published import ExperimentSpec

ARM_PREFIXES = ("agent.", "modulation.", "env.")


@dataclass(frozen=True)
class ScaleCheck:
    """Whether the published numbers may stand beside ours, and why not."""

    comparable: bool
    published: str
    differences: list[str] = field(default_factory=list)

    def text(self) -> str:
        """One sentence for the report."""
        if self.comparable:
            return f"At the published scale ({self.published}): published values shown beside ours."
        if not self.published:
            return "No published protocol for this experiment: nothing to compare with."
        return ("Reduced scale, not comparable: " + "; ".join(self.differences)
                + f" (published: {self.published}). Published values and differences are "
                  "not shown.")


def _same(ours: Any, published: Any) -> bool:
    published = freeze(published)
    if isinstance(ours, bool) or isinstance(published, bool):
        return ours == published
    if isinstance(ours, int | float) and isinstance(published, int | float):
        return math.isclose(float(ours), float(published), rel_tol=1e-9, abs_tol=1e-12)
    return ours == published


def _number(value: Any) -> str:
    if isinstance(value, int | float) and not isinstance(value, bool) and float(value).is_integer():
        return f"{int(value):,}"
    return format_value(freeze(value))


def check_scale(spec: ExperimentSpec | None, config: Mapping[str, Any],
                per_arm: Mapping[str, Mapping[str, Any]],
                runs_per_arm: Mapping[str, int]) -> ScaleCheck:
    """Compare a sample with the published scale of ``spec``.

    Args:
        spec: the suite entry (None: nothing to compare with).
        config: the sample's flattened config (:func:`hebbrun.core.flat.flatten`).
        per_arm: per arm, its resolved flattened config (``agent.*``, ``modulation.*`` and
            ``env.*`` keys are checked in every arm).
        runs_per_arm: runs.csv rows per arm (the scale that was run).
    """
    scale = spec.published_scale if spec is not None else None
    if not scale:
        return ScaleCheck(False, "")
    wanted = dict(scale.get("config") or {})
    runs = scale.get("runs")
    described = [f"{runs} runs per arm"] if runs else []
    described += [f"{key} = {_number(value)}" for key, value in wanted.items()]
    differences = []
    top = config
    for key, value in wanted.items():
        if key.startswith(ARM_PREFIXES):
            values = {arm: flat.get(key, "not recorded") for arm, flat in per_arm.items()}
            wrong = {arm: v for arm, v in values.items() if not _same(v, value)}
            if wrong:
                shown = sorted({_number(v) for v in wrong.values()})
                differences.append(f"{key} = {', '.join(shown)}")
        elif not _same(top.get(key, "not recorded"), value):
            differences.append(f"{key} = {_number(top.get(key, 'not recorded'))}")
    if runs:
        reported = {arm for p in spec.published for arm in p.arms}
        counts = dict(runs_per_arm)
        considered = {a: n for a, n in counts.items() if a in reported} or counts
        fewest = min(considered.values(), default=0)
        if fewest < int(runs):
            differences.append(f"{fewest} runs per arm")
    return ScaleCheck(not differences, ", ".join(described), differences)
