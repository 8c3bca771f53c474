"""The number a run returns to a hyperparameter sweeper (Optuna): ``objective``.

The top-level config key ``objective`` names ``<runs.csv column>:<aggregate>``, e.g.
``final_laps:mean``; the aggregate is one of :data:`AGGREGATES` (``mean``, ``median``,
``min``, ``max``: the report's statistics, :data:`hebbrun.core.stats.STATISTICS`, so the
sweep optimises exactly what the report's tune figure shows) and may be left out
(``final_laps`` means ``final_laps:mean``). Unset, it is the protocol's default
(:attr:`hebbrun.protocols.base.Protocol.objective`, e.g. ``final_mean_reward:mean`` for
convergence). The value is the aggregate over the finite values of the column in the rows
of runs.csv whose status is ``complete`` (all arms); NaN when there are none. A sweeper
treats NaN as a failed trial (Optuna marks it ``FAIL`` and goes on).

Where it is recorded: ``config.yaml`` holds the resolved spec (``objective:``), the
manifest ``objective: {"spec", "value"}`` once the run is complete, and, for a point of a
multirun, ``sweep: {"sweeper", "direction", "job", "dir"}`` (``direction``: the sweeper's
``maximize``/``minimize`` when it has one, e.g. Optuna; else null).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

from hebbrun.core.config import ConfigError, did_you_mean

#: the aggregates an objective may use (the report's statistics; a test keeps them equal)
AGGREGATES = ("mean", "median", "min", "max")


@dataclass(frozen=True)
class Objective:
    """``final_mean_reward:mean``: a runs.csv column and an aggregate over the runs."""

    column: str
    aggregate: str

    def __str__(self) -> str:
        return f"{self.column}:{self.aggregate}"

    def value(self, rows: Iterable[dict[str, Any]]) -> float:
        """The aggregate of ``column`` over the ``complete`` rows (NaN when none is finite)."""
        from hebbrun.core.stats import statistic

        values = []
        for row in rows:
            if row.get("status") != "complete":
                continue
            value = row.get(self.column)
            try:
                values.append(math.nan if value is None else float(value))
            except (TypeError, ValueError):
                values.append(math.nan)
        return statistic(values, self.aggregate)


def parse_objective(text: str, columns: Sequence[str], protocol: str,
                    where: str = "objective") -> Objective:
    """Read ``<column>[:<aggregate>]``; ConfigError naming ``where`` unless the column is
    one of the protocol's runs.csv ``columns`` and the aggregate one of :data:`AGGREGATES`."""
    column, _, aggregate = str(text).strip().partition(":")
    aggregate = aggregate or "mean"
    if aggregate not in AGGREGATES:
        raise ConfigError(f"{where}: aggregate '{aggregate}' is not one of "
                          f"{', '.join(AGGREGATES)}{did_you_mean(aggregate, AGGREGATES)} "
                          "(the form is <runs.csv column>:<aggregate>)")
    if column not in columns:
        known = ", ".join(columns) or "none"
        raise ConfigError(f"{where}: '{column}' is not a runs.csv column of protocol "
                          f"{protocol}{did_you_mean(column, list(columns))} (columns: {known})")
    return Objective(column, aggregate)


def resolve_objective(text: str | None, protocol: Any) -> Objective | None:
    """The run's objective: ``text`` (the config key), else the protocol's default; None
    when neither names one. ``protocol`` is the protocol instance: its contract may hold
    columns its config switched on (e.g. ``ticks_to_frozen_success`` with
    ``protocol.eval_every`` > 0), so the columns are read from the instance's contract."""
    spec = text if text not in (None, "") else getattr(protocol, "objective", "")
    if not spec:
        return None
    return parse_objective(str(spec), tuple(protocol.contract.runs), protocol.name)
