"""A minimal protocol for runner tests: draws per-seed numbers, can fail or sleep on demand.

Loaded through HEBBRUN_PLUGINS (the extension mechanism users have), so the runner's
mechanics (seeding, parts, resume, workers, CSVs) are tested independently of any learner.
"""

from __future__ import annotations

import os
import signal
import time
from dataclasses import dataclass

from hebbrun.engine.results import RepeatResult
from hebbrun.protocols.base import Protocol, ReportContract, columns, register_protocol


@dataclass
class CountingConfig:
    name: str = "counting"
    episodes: int = 3
    fail_repeat: int = -1
    sleep_s: float = 0.0
    #: the process running this repeat kills itself (SIGKILL), as the OOM killer would
    die_repeat: int = -1


@register_protocol
class CountingProtocol(Protocol):
    name = "counting"
    config_class = CountingConfig
    contract = ReportContract(episodes=columns("value", "flag", flag=bool),
                              runs=columns("total"), headline=("total",),
                              objective="total:mean")

    def budget(self, arm):
        return int(self.cfg.episodes)

    def run(self, arm, jobs, progress):
        rng = self.batch_rng(jobs)
        draws = rng.random((int(self.cfg.episodes),))
        for b, job in enumerate(jobs):
            if job.repeat == self.cfg.fail_repeat:
                raise ValueError("scripted failure")
            if job.repeat == self.cfg.die_repeat:
                os.kill(os.getpid(), signal.SIGKILL)
            time.sleep(self.cfg.sleep_s)
            rows = [{"value": float(v), "flag": bool(v > 0.5)} for v in draws[b]]
            yield RepeatResult(repeat=job.repeat, episodes=rows,
                               run={"status": "complete", "total": float(draws[b].sum())},
                               timing=[{"stage": "total", "wall_time_s": 0.0, "steps": 3}])


@dataclass
class CountingEnvConfig:
    name: str = "counting_env"
    size: int = 1


@dataclass
class CountingAgentConfig:
    name: str = "counting_agent"
    rate: float = 0.5


@dataclass
class CountingModulationConfig:
    name: str = "counting_modulation"


from hebbrun.core.config import register_schema  # noqa: E402

register_schema("env", "counting_env")(CountingEnvConfig)
register_schema("agent", "counting_agent")(CountingAgentConfig)
register_schema("modulation", "counting_modulation")(CountingModulationConfig)
