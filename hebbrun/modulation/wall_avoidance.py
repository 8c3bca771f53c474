"""The wall-avoidance modulation of novelty-RAAHN (MSc thesis, sec. 2-2-3, eqs. 2-13 and 2-14).

A modulation feeler (a ray of length 400 along the car's heading, provided by the
simulation as ``feeler_wall``) names the nearest wall it hits. beta is the angle in
[0, 180] degrees between the feeler direction (cos h, sin h) and a wall's direction
(end - start), ``arccos`` of the normalised dot product (lines.py ``angle_between``).
The sample (x_k, u_k) of tick k is judged after the move, at pose k+1.

Two variants (both tested):

``variant: code`` (default) -- ``ModulationScheme.wall_avoidance`` of the MSc appendix (the
RAAHN simulation's logic, which produced the published laps). With c the wall seen now
(k+1), L the wall remembered from k and A its remembered angle:

- c none, L none: m = 0 and A reset to 0 -- but only if A was not already 0; otherwise the
  previous m is kept (early return);
- c none, L a wall ("wall left"): beta = angle to L now; after: L = none, A = -1;
- c != L, L a wall ("wall changed"): beta = angle to L now; after: L = c, A = angle to c;
- c a wall, L none ("first sighting"): record L = c, A = angle to c; the previous m is kept;
- c == L ("same wall"): beta = angle to c; after: A = beta;
- then Delta = beta - A if beta > 90 else A - beta (the sign is picked by the angle at
  **k+1**), m = Delta / max_turn.

``variant: equation`` -- eqs. 2-13, 2-14 as printed: no wall at k -> m = 0; otherwise
beta_k = A, beta_{k+1} = angle to the wall seen at k (whether it is still seen, changed
or left), Delta = beta_{k+1} - beta_k if beta_k > 90 else beta_k - beta_{k+1},
m = Delta / max_turn; then L, A = the wall seen now and its angle (a first sighting only
records). Never keeps an old m.

max_turn (Theta_max) = 2 degrees, the largest heading change per tick for u in [0, 1].
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numba
import numpy as np

from hebbrun.core.config import bounded
from hebbrun.core.declarations import REAL_TIME
from hebbrun.envs.geometry import feeler_wall_angle
from hebbrun.modulation.base import Credit, Modulation, ModulationContext, register_modulation


@dataclass
class WallAvoidanceConfig:
    """Schema of ``conf/modulation/wall_avoidance.yaml``."""

    name: str = "wall_avoidance"
    #: "code" (thesis appendix / RAAHN, default) or "equation" (eqs. 2-13, 2-14 as printed)
    variant: Literal["code", "equation"] = "code"
    #: Theta_max of eq. 2-14: the largest heading change per tick, degrees
    max_turn: float = bounded(2.0, above=0.0)


@numba.njit(cache=True, inline="always")
def wall_turn_delta(beta_k, beta_next, beta_judged):
    """Eq. 2-13: Delta = beta_{k+1} - beta_k if the judged angle > 90 else beta_k - beta_{k+1}.

    The equation judges by beta_k (``beta_judged = beta_k``); the appendix code judges by
    the angle at k+1 (``variant: code``). Scalars (numba; callable from Python)."""
    if beta_judged > 90.0:
        return beta_next - beta_k
    return beta_k - beta_next


@numba.njit(cache=True, inline="always")
def wall_modulation(delta, max_turn):
    """Eq. 2-14: m_k = Delta / Theta_max (scalars or arrays)."""
    return delta / max_turn


@numba.njit(cache=True)
def wall_avoidance_code_step(heading, feeler_wall, walls, last_wall, last_angle, modulation,
                             max_turn):
    """One tick of the appendix code's ``wall_avoidance`` for every car, in place.

    Args:
        heading: (B,) degrees at k+1. feeler_wall: (B,) int wall index seen at k+1, -1 none.
        walls: (W, 4) segments. last_wall (B,) int, last_angle (B,) float (NaN = never
            set, like the code's ``None``), modulation (B,): the per-car memory, updated.
    """
    for b in range(heading.shape[0]):
        h = heading[b]
        c = feeler_wall[b]
        last = last_wall[b]
        if c < 0:
            if last < 0:
                if last_angle[b] != 0.0:  # True for NaN (the code's None) as well
                    last_angle[b] = 0.0
                    modulation[b] = 0.0
                continue  # nothing to modulate: m is kept otherwise
            beta = feeler_wall_angle(h, walls, last)  # just left a wall
            new_last_angle = -1.0
        elif c != last:
            if last >= 0:  # the wall changed: compare with the wall seen at k
                beta = feeler_wall_angle(h, walls, last)
                new_last_angle = feeler_wall_angle(h, walls, c)
            else:  # first sighting: record only, m is kept
                last_angle[b] = feeler_wall_angle(h, walls, c)
                last_wall[b] = c
                continue
        else:  # the same wall
            beta = feeler_wall_angle(h, walls, c)
            new_last_angle = beta
        # eq. 2-13 with beta_k = the remembered angle, judged by the angle at k+1; eq. 2-14
        modulation[b] = wall_modulation(wall_turn_delta(last_angle[b], beta, beta), max_turn)
        last_angle[b] = new_last_angle
        last_wall[b] = c


@numba.njit(cache=True)
def wall_avoidance_equation_step(heading, feeler_wall, walls, last_wall, last_angle,
                                 modulation, max_turn):
    """One tick of eqs. 2-13, 2-14 as printed for every car, in place (see module doc)."""
    for b in range(heading.shape[0]):
        h = heading[b]
        last = last_wall[b]
        if last < 0:
            modulation[b] = 0.0  # no wall seen at k (a first sighting only records)
        else:
            beta_k = last_angle[b]
            beta_next = feeler_wall_angle(h, walls, last)
            modulation[b] = wall_modulation(wall_turn_delta(beta_k, beta_next, beta_k), max_turn)
        c = feeler_wall[b]
        last_wall[b] = c
        last_angle[b] = feeler_wall_angle(h, walls, c) if c >= 0 else math.nan


@register_modulation
class WallAvoidance(Modulation):
    """Per-car wall-avoidance state and its per-tick update (eqs. 2-13, 2-14).

    Built with the track's walls (``context.env.data["walls"]``, (W, 4) segments; the
    direction start -> end matters). Every sample gets its modulation at once (``has`` is
    true for every seed).
    """

    name = "wall_avoidance"
    config_class = WallAvoidanceConfig
    kind = REAL_TIME
    requires_signals = ("heading", "feeler_wall")
    requires_statics = ("walls",)

    def __init__(self, cfg, context: ModulationContext) -> None:
        super().__init__(cfg, context)
        batch_size = self.batch_size
        self.walls = np.ascontiguousarray(context.env.data["walls"], dtype=np.float64)
        self.last_wall = np.full(batch_size, -1, dtype=np.int64)
        self.last_angle = np.full(batch_size, np.nan)
        self.modulation = np.zeros(batch_size)
        self._step = STEPS[self.cfg.variant]

    def update(self, heading: np.ndarray, feeler_wall: np.ndarray) -> np.ndarray:
        """Advance one tick with the feeler at the new pose; returns m_k, shape (B,)."""
        self._step(np.ascontiguousarray(heading, dtype=np.float64),
                   np.ascontiguousarray(feeler_wall, dtype=np.int64), self.walls,
                   self.last_wall, self.last_angle, self.modulation, self.cfg.max_turn)
        return self.modulation

    def step(self, pre: np.ndarray, post: np.ndarray, feedback) -> Credit:
        """The sample of tick k judged at pose k+1 (``feedback.after``)."""
        after = feedback.after
        return self.update(after.heading, after.feeler_wall), pre, post, self._everyone

    def reset(self, mask: np.ndarray | None = None) -> None:
        """Forget the last wall, its angle and the kept m (a new ModulationScheme, as the
        thesis' episode loops create one per episode)."""
        mask = slice(None) if mask is None else np.asarray(mask, dtype=bool)
        self.last_wall[mask] = -1
        self.last_angle[mask] = np.nan
        self.modulation[mask] = 0.0


STEPS = {"code": wall_avoidance_code_step, "equation": wall_avoidance_equation_step}
