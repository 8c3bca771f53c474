"""The columns every car protocol writes per episode, typed for the protocols' contracts
(:mod:`hebbrun.protocols.car_session` names them and fills them), and the stuck rule they
share."""

from __future__ import annotations

from hebbrun.protocols.base import ShareRule, columns
from hebbrun.protocols.car_session import CAR_EPISODE_COLUMNS, DIAGNOSTIC_COLUMNS

#: ticks, laps, crashes, blocked ticks, mean particular reward (eq. 5-1) and speed
CAR_EPISODES = columns(*CAR_EPISODE_COLUMNS, ticks=int, crashes=int, blocked_ticks=int)
#: the learner's diagnostics (empty where an agent has no such part, e.g. no encoder)
DIAGNOSTICS = columns(*DIAGNOSTIC_COLUMNS)


def stuck_laps(metric: str, phase: str) -> ShareRule:
    """Stuck: fewer than ``definitions.stuck_laps`` laps of ``metric`` in ``phase`` (the car
    stopped moving forward around the track: pinned against a wall or oscillating)."""
    return ShareRule.stuck_below(metric, "stuck_laps",
                                 f"fewer than {{threshold:g}} lap(s) {phase}")
