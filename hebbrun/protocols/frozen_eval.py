"""Frozen-policy evaluation of the car protocols: every ``protocol.eval_every`` ticks of a
run, a snapshot of each seed's current policy drives ``protocol.eval_ticks`` ticks with
learning and exploration noise off on a separate simulator of the same track.

What a learner's frozen policy is (:meth:`hebbrun.agents.base.Learner.frozen_policy`): PPO's
and SAC's mean action, the Hebbian agents' output without its output noise; no weight,
autoencoder, novelty-buffer or modulation update, no draw from the learner's streams. Only
learners that declare one (``Learner.has_frozen_policy``) can be evaluated; any other is
refused before the run.

Schedule: a checkpoint at every run tick t (env ticks the seed's run has driven on the
learning simulator, counted per seed) that is a multiple of ``eval_every``, from t = 0 (the
initial policy) while the run goes on; a crash_count run ends at its success, so its last
checkpoint is the last multiple of ``eval_every`` it reached. All seeds of a job batch that
are due drive together, one frozen car per seed (leading batch axis).

The frozen simulator is the env's own (``EnvDeclaration.make_sim``: same track, physics
and sensor degradation); each drive starts at the protocol's start (the track's start pose)
and its random streams (sensor noise) come from keys derived from the seed's key
(:func:`frozen_keys`), restarted at every checkpoint: the learning run's streams are never
touched, so its CSVs are byte-identical with evaluation on or off, and every checkpoint of a
seed meets the same noise (differences between checkpoints are the policy's).

Output: ``frozen_eval.csv`` (an extra table of the protocol's contract, one row per (arm,
repeat, checkpoint): :data:`FROZEN_EVAL_COLUMNS`) and the runs.csv column
``ticks_to_frozen_success`` (:func:`ticks_to_frozen_success`), both only when evaluation is
on (``eval_every`` > 0). The default is off, so no thesis preset changes.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from hebbrun.core.config import ConfigError, bounded
from hebbrun.core.rng import splitmix64
from hebbrun.protocols.base import FRACTION, Arm, ReportContract, columns, nonnegative

#: the extra table (``frozen_eval.csv``) and the runs.csv column evaluation adds
FROZEN_EVAL_TABLE = "frozen_eval"
FROZEN_SUCCESS = "ticks_to_frozen_success"
#: one row per checkpoint: the run tick it was taken at, the frozen drive's laps
#: (|accumulated angle| / 360), crashes, and the share of its ticks the car was blocked
FROZEN_EVAL_COLUMNS = columns("learn_tick", "laps", "crashes", "blocked_share",
                              learn_tick=int, crashes=int)
#: what separates the frozen drives' sensor-noise keys from the learning run's
_FROZEN_STREAM = np.uint64(0x6A09E667F3BCC909)


@dataclass
class FrozenEvalConfig:
    """The frozen-evaluation fields of the car protocols' schemas (crash_count, convergence,
    laps; see the module docstring).

    ``eval_every`` defaults to 0 (off): the thesis protocols have no frozen evaluation, so
    no thesis preset's numbers move; a comparison preset sets it (2,500 ticks, a quarter of
    crash_count's crash-free episode).
    """

    #: run ticks between frozen evaluations (0: none); checkpoints at 0, eval_every, ...
    eval_every: int = bounded(0, min=0)
    #: ticks of each frozen drive (crash_count's crash-free episode: 10,000)
    eval_ticks: int = bounded(10_000, min=1)


def frozen_eval_on(cfg: Any) -> bool:
    """Whether a protocol config asks for frozen evaluation (a config without the fields:
    no)."""
    return int(getattr(cfg, "eval_every", 0) or 0) > 0


def with_frozen_eval(contract: ReportContract, cfg: Any) -> ReportContract:
    """``contract`` with ``frozen_eval.csv`` and runs.csv's ``ticks_to_frozen_success`` when
    ``cfg`` turns evaluation on; ``contract`` itself otherwise."""
    if not frozen_eval_on(cfg):
        return contract
    return dataclasses.replace(
        contract, runs={**contract.runs, FROZEN_SUCCESS: int},
        tables={**contract.tables, FROZEN_EVAL_TABLE: FROZEN_EVAL_COLUMNS},
        ranges={**contract.ranges, **nonnegative("laps"), "blocked_share": FRACTION})


def check_frozen_eval(arm: Arm, cfg: Any) -> None:
    """ConfigError (one line) when evaluation is on and the arm's learner declares no
    frozen policy (``Learner.has_frozen_policy``)."""
    if not frozen_eval_on(cfg):
        return
    from hebbrun.agents.base import learner_class

    learner = learner_class(arm.agent, f"arms.{arm.name}.agent")
    if not learner.has_frozen_policy:
        raise ConfigError(f"arms.{arm.name}.agent: agent '{arm.agent.name}' has no frozen "
                          "policy (Learner.frozen_policy) to evaluate; set "
                          "protocol.eval_every=0")


def checkpoints_in(ticks: int, eval_every: int) -> int:
    """Checkpoints of a run of ``ticks`` run ticks: t = 0, eval_every, ... <= ticks."""
    return int(ticks) // int(eval_every) + 1 if int(eval_every) > 0 else 0


def frozen_ticks(cfg: Any, ticks: int) -> int:
    """Frozen ticks one seed drives in a run of at most ``ticks`` run ticks (0 when off)."""
    if not frozen_eval_on(cfg):
        return 0
    return checkpoints_in(ticks, int(cfg.eval_every)) * int(cfg.eval_ticks)


def checkpoint_due(run_ticks: np.ndarray, running: np.ndarray, eval_every: int) -> np.ndarray:
    """(B,) bool: the running seeds whose run tick is a multiple of ``eval_every``."""
    return np.asarray(running, dtype=bool) & (np.asarray(run_ticks) % int(eval_every) == 0)


def frozen_keys(keys: np.ndarray) -> np.ndarray:
    """The frozen drives' per-seed keys: a hash of each seed's own key (independent of its
    batch-mates, distinct from the learning run's stream)."""
    with np.errstate(over="ignore"):
        return splitmix64(np.asarray(keys, dtype=np.uint64) ^ _FROZEN_STREAM)


def ticks_to_frozen_success(rows: list[dict]) -> int | None:
    """``learn_tick`` of the first checkpoint whose frozen drive had no crash; None when no
    drive of the run was crash-free (censored: it did not happen within the run)."""
    for row in rows:
        if int(row["crashes"]) == 0:
            return int(row["learn_tick"])
    return None


class FrozenEvaluator:
    """The frozen drives of one job batch (see the module docstring).

    Args:
        make_sim: the env declaration's ``make_sim(batch_size, keys)``.
        learner: the batch's learner (``frozen_policy``).
        keys: (B,) the seeds' keys (the learning run's ``BatchRNG.keys``).
        eval_every, eval_ticks: the protocol's options.

    ``on_drive(seeds, ticks)`` (set by the protocol, for its progress bar) is called after
    each drive with the number of seeds that drove and the ticks driven.
    """

    def __init__(self, make_sim: Callable[..., Any], learner: Any, keys: np.ndarray,
                 eval_every: int, eval_ticks: int) -> None:
        self.make_sim = make_sim
        self.learner = learner
        self.keys = frozen_keys(keys)
        self.eval_every = int(eval_every)
        self.eval_ticks = int(eval_ticks)
        self.batch_size = int(len(keys))
        self.rows: list[list[dict]] = [[] for _ in range(self.batch_size)]
        self.wall_time_s = np.zeros(self.batch_size)
        self.on_drive: Callable[[int, int], None] | None = None

    def checkpoint(self, run_ticks: np.ndarray, running: np.ndarray) -> None:
        """Drive the running seeds whose run tick is a checkpoint (:func:`checkpoint_due`)."""
        due = checkpoint_due(run_ticks, running, self.eval_every)
        if due.any():
            self.drive(due, run_ticks)

    def drive(self, due: np.ndarray, run_ticks: np.ndarray,
              progress: Callable[[range], Any] | None = None) -> None:
        """One frozen drive of the ``due`` seeds' current policies; a row each.
        ``progress`` wraps the drive's ticks (a progress bar), if given."""
        started = time.perf_counter()
        cars = np.flatnonzero(due)
        act = self.learner.frozen_policy()
        sim = self.make_sim(len(cars), self.keys[cars])  # at the start pose, fresh streams
        observations = np.zeros((self.batch_size, sim.activations.shape[1]))
        blocked = np.zeros(len(cars), dtype=np.int64)
        ticks = range(self.eval_ticks)
        for _ in ticks if progress is None else progress(ticks):
            observations[cars] = sim.activations
            sim.step(act(observations)[cars])
            blocked += sim.blocked
        for i, car in enumerate(cars):
            self.rows[car].append({"learn_tick": int(run_ticks[car]),
                                   "laps": float(sim.laps[i]),
                                   "crashes": int(sim.crashes[i]),
                                   "blocked_share": float(blocked[i]) / self.eval_ticks})
        self.wall_time_s[cars] += time.perf_counter() - started
        if self.on_drive is not None:
            self.on_drive(len(cars), self.eval_ticks)

    def drives(self, car: int) -> int:
        """Checkpoints seed ``car`` has had so far."""
        return len(self.rows[car])

    def timing(self, car: int) -> dict[str, Any]:
        """Seed ``car``'s timings.csv row (stage ``frozen_eval``): the wall time of the drives
        it took part in (batched with its batch-mates) and its frozen ticks."""
        return {"stage": FROZEN_EVAL_TABLE, "wall_time_s": float(self.wall_time_s[car]),
                "steps": self.drives(car) * self.eval_ticks}
