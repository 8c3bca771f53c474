"""What a table or figure builder needs besides the data: the suite entry of the sample's
experiment, whether the sample is at its published scale, and the suites' definitions."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from hebbrun.core.published import ExperimentSpec, PublishedValue, References
from hebbrun.core.scale import ScaleCheck, check_scale
from hebbrun.report.figures import ArmStyle, arm_styles
from hebbrun.report.pool import Sample


@dataclass
class Context:
    """The suite entry, the scale check and the definitions of one sample."""

    spec: ExperimentSpec | None
    scale: ScaleCheck
    #: thresholds from the suite files' ``definitions`` (stuck_laps, failure_laps, ...)
    definitions: dict[str, Any] = field(default_factory=dict)
    #: label and colour of each arm in the sample's figures and tables
    styles: dict[str, ArmStyle] = field(default_factory=dict)

    @property
    def comparable(self) -> bool:
        """Published values may stand beside ours."""
        return self.scale.comparable and self.spec is not None

    def setting(self, key: str, default: Any = None) -> Any:
        """An experiment's own setting (suite entry), else the suite's definition."""
        if self.spec is not None and key in self.spec.extras:
            return self.spec.extras[key]
        return self.definitions.get(key, default)

    def published(self, metric: str) -> list[PublishedValue]:
        """The published values of ``metric``, at the published scale only."""
        if not self.comparable:
            return []
        return [p for p in self.spec.published if p.metric == metric]

    def published_means(self, metric: str) -> dict[str, float]:
        """Single-arm published means of ``metric`` at the published scale (markers)."""
        return {p.arms[0]: p.value for p in self.published(metric)
                if p.statistic == "mean" and len(p.arms) == 1}

    def published_value(self, metric: str) -> float | None:
        """The first single-arm published mean of ``metric`` (None: none, or not comparable)."""
        means = list(self.published_means(metric).values())
        return means[0] if means else None


def context_for(sample: Sample, references: References) -> Context:
    """The suite entry, the scale check and the definitions for one sample."""
    spec = references.spec_for(sample.experiment, sample.protocol)
    definitions = {**references.definitions, **(spec.definitions if spec else {})}
    scale = check_scale(spec, sample.flat_config, sample.arm_configs(), sample.runs_per_arm())
    return Context(spec=spec, scale=scale, definitions=definitions,
                   styles=arm_styles(sample.arms, sample.arm_configs()))
