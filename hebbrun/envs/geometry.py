"""Segment geometry for the car track: intersection, ray casting and wall angles.

Semantics follow the RAAHN/thesis ``LineSegment`` (``lines.py`` in the MSc appendix):

- Intersection is **inclusive**: segments that only touch at an endpoint intersect, so a car
  whose move would end exactly on a wall is blocked, and a ray reaching a wall with its tip
  sees it (at distance = its length, i.e. activation 0).
- Parallel, non-collinear segments never intersect. Collinear overlapping segments intersect;
  the hit distance along the first segment is that of the first shared point.
- ``angle_between`` (:func:`angle_between_deg`; the feeler's beta is
  :func:`feeler_wall_angle`) is the arccos of the normalised dot product of the two *directions*
  (start -> end), in degrees, in [0, 180]; it depends on the orientation of the wall as
  stored (start -> end) but not on positions.

The original tests intersections with slopes and y-intercepts and a 1e-5 "vertical"
threshold; we use the parametric (cross-product) form instead, which gives the same answers
away from degenerate cases and is well-conditioned for near-vertical walls. The AABB
pre-test of the original survives as a cheap cull inside the simulation kernels (it never
changes a result).

All kernels are numba ``njit(cache=True)`` scalar functions so the batched simulation core
(:mod:`hebbrun.envs.car_track`) can inline them; the ``*_np`` wrappers are for tests and
plotting.
"""

from __future__ import annotations

import math

import numba
import numpy as np

# Relative tolerance for calling two segments parallel: |r x s| <= EPS * |r| |s|.
PARALLEL_EPS = 1e-12

NO_HIT = math.inf


@numba.njit(cache=True, inline="always")
def segment_hit_t(px, py, rx, ry, ax, ay, bx, by) -> float:
    """Fraction t in [0, 1] along segment p -> p+r of its first point on segment a -> b.

    Returns ``inf`` when the segments do not intersect (endpoints included).
    """
    sx = bx - ax
    sy = by - ay
    qpx = ax - px
    qpy = ay - py
    denom = rx * sy - ry * sx
    rr = rx * rx + ry * ry
    ss = sx * sx + sy * sy
    if abs(denom) <= PARALLEL_EPS * math.sqrt(rr * ss):
        # Parallel: only collinear segments can share points.
        if rr == 0.0:
            return NO_HIT
        if abs(qpx * ry - qpy * rx) > PARALLEL_EPS * math.sqrt(rr) * max(
            math.sqrt(qpx * qpx + qpy * qpy), 1.0
        ):
            return NO_HIT
        t0 = (qpx * rx + qpy * ry) / rr
        t1 = t0 + (sx * rx + sy * ry) / rr
        lo = min(t0, t1)
        hi = max(t0, t1)
        if hi < 0.0 or lo > 1.0:
            return NO_HIT
        return max(lo, 0.0)
    # Compare numerators against the denominator (no division) for exact inclusive bounds.
    t_num = qpx * sy - qpy * sx
    u_num = qpx * ry - qpy * rx
    if denom < 0.0:
        denom = -denom
        t_num = -t_num
        u_num = -u_num
    if t_num < 0.0 or t_num > denom or u_num < 0.0 or u_num > denom:
        return NO_HIT
    return t_num / denom


@numba.njit(cache=True, inline="always")
def angle_between_deg(ux, uy, vx, vy) -> float:
    """Angle in degrees in [0, 180] between directions u and v (arccos of the cosine)."""
    norm = math.sqrt((ux * ux + uy * uy) * (vx * vx + vy * vy))
    if norm == 0.0:
        return math.nan
    c = (ux * vx + uy * vy) / norm
    # Clip: rounding can push |c| a hair above 1 for (anti)parallel directions.
    c = min(1.0, max(-1.0, c))
    return math.degrees(math.acos(c))


@numba.njit(cache=True, inline="always")
def feeler_wall_angle(heading_deg, walls, w) -> float:
    """beta: the angle in degrees in [0, 180] between the feeler direction (cos h, sin h) of
    a car heading ``heading_deg`` and wall ``w``'s direction (end - start) -- the one
    definition used by the sense kernel and the wall-avoidance
    modulation (eqs. 2-13, 2-14)."""
    rad = math.radians(heading_deg)
    return angle_between_deg(math.cos(rad), math.sin(rad),
                             walls[w, 2] - walls[w, 0], walls[w, 3] - walls[w, 1])


@numba.njit(cache=True)
def _intersect_many(seg: np.ndarray, walls: np.ndarray) -> np.ndarray:
    out = np.empty(walls.shape[0])
    for w in range(walls.shape[0]):
        out[w] = segment_hit_t(
            seg[0], seg[1], seg[2] - seg[0], seg[3] - seg[1],
            walls[w, 0], walls[w, 1], walls[w, 2], walls[w, 3],
        )
    return out


def hit_fraction_np(segment: np.ndarray, walls: np.ndarray) -> np.ndarray:
    """For a segment [x1,y1,x2,y2], the fraction t along it of its first point on each wall.

    Args:
        segment: (4,) float array.
        walls: (W, 4) float array.

    Returns:
        (W,) array, ``inf`` where the segment misses the wall.
    """
    seg = np.ascontiguousarray(segment, dtype=np.float64)
    w = np.ascontiguousarray(np.atleast_2d(walls), dtype=np.float64)
    return _intersect_many(seg, w)


def ray_distance(
    origin: tuple[float, float], angle_deg: float, length: float, walls: np.ndarray
) -> tuple[float, int]:
    """Distance from ``origin`` to the nearest wall along a ray, and that wall's index.

    Returns (``length``, -1) when the ray of that length hits nothing.
    """
    rad = math.radians(angle_deg)
    seg = np.array(
        [origin[0], origin[1], origin[0] + math.cos(rad) * length,
         origin[1] + math.sin(rad) * length]
    )
    t = hit_fraction_np(seg, walls)
    if t.size == 0 or not np.isfinite(t).any():
        return float(length), -1
    i = int(np.argmin(t))
    return float(t[i] * length), i


def point_segment_distance(point: np.ndarray, walls: np.ndarray) -> np.ndarray:
    """Euclidean distance from a point (2,) to each wall segment of (W, 4)."""
    p = np.asarray(point, dtype=np.float64)
    w = np.atleast_2d(np.asarray(walls, dtype=np.float64))
    a = w[:, :2]
    d = w[:, 2:] - a
    dd = np.einsum("ij,ij->i", d, d)
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.where(dd > 0, np.einsum("ij,ij->i", p - a, d) / dd, 0.0)
    t = np.clip(t, 0.0, 1.0)
    closest = a + t[:, None] * d
    return np.hypot(*(closest - p).T)
