"""The wall-avoidance modulation of novelty-RAAHN (thesis 2-2-3, eqs. 2-13 and 2-14).

A modulation feeler (a ray of length 400 along the car's heading, provided by the
simulation as ``feeler_wall``) names the nearest wall it hits. beta is the angle in
[0, 180] degrees between the feeler direction (cos h, sin h) and a wall's direction
(end - start), ``arccos`` of the normalised dot product (lines.py ``angle_between``).
The sample (x_k, u_k) of tick k is judged after the move, at pose k+1.

Two variants (DESIGN 4; both tested):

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

from hebbrun.config import bounded, register_schema


@register_schema("modulation", "wall_avoidance")
@dataclass
class WallAvoidanceConfig:
    """Schema of ``conf/modulation/wall_avoidance.yaml``."""

    name: str = "wall_avoidance"
    #: "code" (thesis appendix / RAAHN, default) or "equation" (eqs. 2-13, 2-14 as printed)
    variant: Literal["code", "equation"] = "code"
    #: Theta_max of eq. 2-14: the largest heading change per tick, degrees
    max_turn: float = bounded(2.0, above=0.0)


def wall_turn_delta(beta_k: np.ndarray, beta_next: np.ndarray) -> np.ndarray:
    """Eq. 2-13: Delta = beta_{k+1} - beta_k if beta_k > 90 else beta_k - beta_{k+1}."""
    return np.where(beta_k > 90.0, beta_next - beta_k, beta_k - beta_next)


def wall_modulation(delta: np.ndarray, max_turn: float = 2.0) -> np.ndarray:
    """Eq. 2-14: m_k = Delta / Theta_max."""
    return delta / max_turn


@numba.njit(cache=True, inline="always")
def _feeler_wall_angle(hx, hy, walls, w):
    """beta: angle in degrees between the feeler direction and wall w's direction."""
    vx = walls[w, 2] - walls[w, 0]
    vy = walls[w, 3] - walls[w, 1]
    norm = math.sqrt((hx * hx + hy * hy) * (vx * vx + vy * vy))
    c = (hx * vx + hy * vy) / norm
    c = min(1.0, max(-1.0, c))
    return math.degrees(math.acos(c))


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
        rad = math.radians(heading[b])
        hx, hy = math.cos(rad), math.sin(rad)
        c = feeler_wall[b]
        last = last_wall[b]
        if c < 0:
            if last < 0:
                if last_angle[b] != 0.0:  # True for NaN (the code's None) as well
                    last_angle[b] = 0.0
                    modulation[b] = 0.0
                continue  # nothing to modulate: m is kept otherwise
            beta = _feeler_wall_angle(hx, hy, walls, last)  # just left a wall
            new_last_angle = -1.0
        elif c != last:
            if last >= 0:  # the wall changed: compare with the wall seen at k
                beta = _feeler_wall_angle(hx, hy, walls, last)
                new_last_angle = _feeler_wall_angle(hx, hy, walls, c)
            else:  # first sighting: record only, m is kept
                last_angle[b] = _feeler_wall_angle(hx, hy, walls, c)
                last_wall[b] = c
                continue
        else:  # the same wall
            beta = _feeler_wall_angle(hx, hy, walls, c)
            new_last_angle = beta
        delta = beta - last_angle[b]
        if beta > 90.0:
            modulation[b] = delta / max_turn
        else:
            modulation[b] = -delta / max_turn
        last_angle[b] = new_last_angle
        last_wall[b] = c


@numba.njit(cache=True)
def wall_avoidance_equation_step(heading, feeler_wall, walls, last_wall, last_angle,
                                 modulation, max_turn):
    """One tick of eqs. 2-13, 2-14 as printed for every car, in place (see module doc)."""
    for b in range(heading.shape[0]):
        rad = math.radians(heading[b])
        hx, hy = math.cos(rad), math.sin(rad)
        last = last_wall[b]
        if last < 0:
            modulation[b] = 0.0  # no wall seen at k (a first sighting only records)
        else:
            beta_k = last_angle[b]
            beta_next = _feeler_wall_angle(hx, hy, walls, last)
            if beta_k > 90.0:
                modulation[b] = (beta_next - beta_k) / max_turn
            else:
                modulation[b] = (beta_k - beta_next) / max_turn
        c = feeler_wall[b]
        last_wall[b] = c
        last_angle[b] = _feeler_wall_angle(hx, hy, walls, c) if c >= 0 else math.nan


class WallAvoidance:
    """Per-car wall-avoidance state and its per-tick update (eqs. 2-13, 2-14).

    Args:
        cfg: a :class:`WallAvoidanceConfig` (or a config node with its keys).
        batch_size: B cars.
        walls: (W, 4) wall segments of the track (direction start -> end matters).
    """

    delayed = False

    def __init__(self, cfg, batch_size: int, walls: np.ndarray) -> None:
        if cfg.variant not in ("code", "equation"):
            raise ValueError(f"modulation.variant: unknown '{cfg.variant}' (code | equation)")
        self.variant = str(cfg.variant)
        self.max_turn = float(cfg.max_turn)
        self.walls = np.ascontiguousarray(walls, dtype=np.float64)
        self.last_wall = np.full(batch_size, -1, dtype=np.int64)
        self.last_angle = np.full(batch_size, np.nan)
        self.modulation = np.zeros(batch_size)
        self._step = (wall_avoidance_code_step if self.variant == "code"
                      else wall_avoidance_equation_step)

    def update(self, heading: np.ndarray, feeler_wall: np.ndarray) -> np.ndarray:
        """Advance one tick with the feeler at the new pose; returns m_k, shape (B,)."""
        self._step(np.ascontiguousarray(heading, dtype=np.float64),
                   np.ascontiguousarray(feeler_wall, dtype=np.int64), self.walls,
                   self.last_wall, self.last_angle, self.modulation, self.max_turn)
        return self.modulation

    def reset(self, mask: np.ndarray | None = None) -> None:
        """Forget the last wall, its angle and the kept m (a new ModulationScheme, as the
        thesis' episode loops create one per episode)."""
        mask = slice(None) if mask is None else np.asarray(mask, dtype=bool)
        self.last_wall[mask] = -1
        self.last_angle[mask] = np.nan
        self.modulation[mask] = 0.0
