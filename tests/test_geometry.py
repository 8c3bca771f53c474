"""Segment geometry: hand-computed cases and properties (hypothesis)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hebbrun.envs.geometry import (
    angle_between_deg,
    hit_fraction_np,
    point_segment_distance,
    ray_distance,
)


def t_of(seg, wall):
    return float(hit_fraction_np(np.array(seg, float), np.array([wall], float))[0])


def segments_intersect(a, b) -> bool:
    """True when segments a and b ([x1,y1,x2,y2]) share at least one point."""
    return bool(np.isfinite(t_of(a, b)))


# ---------------------------------------------------------------- hand-computed cases


def test_crossing_segments_hit_at_the_expected_fraction():
    # Horizontal (0,0)->(10,0) against the vertical wall x=4 from y=-1 to y=1: t = 4/10.
    assert t_of([0, 0, 10, 0], [4, -1, 4, 1]) == pytest.approx(0.4)
    # Diagonal (0,0)->(4,4) against the anti-diagonal (0,4)->(4,0): meet at (2,2), t=0.5.
    assert t_of([0, 0, 4, 4], [0, 4, 4, 0]) == pytest.approx(0.5)


def test_disjoint_segments_miss():
    assert math.isinf(t_of([0, 0, 10, 0], [4, 1, 4, 3]))  # the wall stops above the line
    assert math.isinf(t_of([0, 0, 3, 0], [4, -1, 4, 1]))  # the segment stops before it


def test_parallel_segments_never_intersect():
    assert math.isinf(t_of([0, 0, 10, 0], [0, 1, 10, 1]))
    assert math.isinf(t_of([0, 0, 10, 10], [1, 0, 11, 10]))
    # Vertical, parallel (the original's "bothVertical" branch with different x).
    assert math.isinf(t_of([5, 0, 5, 10], [6, 0, 6, 10]))


def test_collinear_overlap_hits_at_the_first_shared_point():
    # (0,0)->(10,0) and the collinear wall from x=3 to x=20: first shared point x=3.
    assert t_of([0, 0, 10, 0], [3, 0, 20, 0]) == pytest.approx(0.3)
    # Same wall stored in the other direction: the same first point.
    assert t_of([0, 0, 10, 0], [20, 0, 3, 0]) == pytest.approx(0.3)
    # A wall that contains the whole segment: hit at its start.
    assert t_of([0, 0, 10, 0], [-5, 0, 20, 0]) == pytest.approx(0.0)
    # Collinear but disjoint.
    assert math.isinf(t_of([0, 0, 10, 0], [11, 0, 20, 0]))
    # Vertical collinear overlap (x = 2, y from 0 to 8; wall from y = 5 to y = 12).
    assert t_of([2, 0, 2, 8], [2, 5, 2, 12]) == pytest.approx(5 / 8)


def test_touching_endpoints_count_as_intersections():
    # The segment ends exactly on the wall: inclusive, as the original valueInBounds.
    assert t_of([0, 0, 4, 0], [4, -1, 4, 1]) == pytest.approx(1.0)
    # The segment touches the wall's endpoint.
    assert t_of([0, 0, 10, 0], [4, 0, 4, 3]) == pytest.approx(0.4)
    # End to end, collinear: share exactly one point.
    assert t_of([0, 0, 4, 0], [4, 0, 9, 0]) == pytest.approx(1.0)
    # End to end at an angle (a corner of two walls).
    assert t_of([0, 0, 4, 0], [4, 0, 6, 5]) == pytest.approx(1.0)


def test_vertical_walls_and_vertical_segments():
    # Vertical moving segment against a horizontal wall: y=3 on (1,0)->(1,10): t=0.3.
    assert t_of([1, 0, 1, 10], [0, 3, 5, 3]) == pytest.approx(0.3)
    # Both near-vertical (the original's 1e-5 threshold would call this vertical).
    assert t_of([0, 0, 1e-7, 10], [-1, 5, 1, 5]) == pytest.approx(0.5)
    # A vertical wall hit from the right-hand side going left.
    assert t_of([10, 2, 0, 2], [3, 0, 3, 4]) == pytest.approx(0.7)


def test_ray_distance_and_nearest_wall():
    walls = np.array([[5, -10, 5, 10], [3, -10, 3, 10], [-2, -10, -2, 10]], float)
    d, i = ray_distance((0.0, 0.0), 0.0, 350.0, walls)
    assert (d, i) == (pytest.approx(3.0), 1)
    d, i = ray_distance((0.0, 0.0), 180.0, 350.0, walls)
    assert (d, i) == (pytest.approx(2.0), 2)
    d, i = ray_distance((0.0, 0.0), 90.0, 350.0, walls)
    assert (d, i) == (350.0, -1)


def test_angle_between_is_the_angle_of_the_directions():
    assert angle_between_deg(1, 0, 0, 1) == pytest.approx(90.0)
    assert angle_between_deg(1, 0, 1, 1) == pytest.approx(45.0)
    assert angle_between_deg(1, 0, -1, -1) == pytest.approx(135.0)
    assert angle_between_deg(1, 0, -3, 0) == pytest.approx(180.0)
    assert angle_between_deg(2, 2, 5, 5) == pytest.approx(0.0)  # rounding-safe (clipped)
    assert math.isnan(angle_between_deg(0, 0, 1, 0))


def test_point_segment_distance():
    walls = np.array([[0, 0, 10, 0], [0, 0, 0, 0]], float)
    d = point_segment_distance(np.array([5.0, 3.0]), walls)
    assert d[0] == pytest.approx(3.0) and d[1] == pytest.approx(math.hypot(5, 3))
    assert point_segment_distance(np.array([13.0, 4.0]), walls[:1])[0] == pytest.approx(5.0)


# ---------------------------------------------------------------- properties

coord = st.floats(-1000, 1000, allow_nan=False, allow_infinity=False)
segment = st.tuples(coord, coord, coord, coord)


def orientation(ax, ay, bx, by, cx, cy):
    return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)


@settings(max_examples=300, deadline=None)
@given(segment, segment)
def test_strict_crossings_agree_with_the_orientation_test(a, b):
    # Independent check: a proper crossing (each segment's endpoints strictly on opposite
    # sides of the other) must be found, and its point must lie on both segments.
    o1 = orientation(*a[:2], *a[2:], *b[:2])
    o2 = orientation(*a[:2], *a[2:], *b[2:])
    o3 = orientation(*b[:2], *b[2:], *a[:2])
    o4 = orientation(*b[:2], *b[2:], *a[2:])
    scale = 1e-6 * (1 + max(map(abs, a + b))) ** 2
    proper = o1 * o2 < 0 and o3 * o4 < 0 and min(map(abs, (o1, o2, o3, o4))) > scale
    separated = (o1 * o2 > 0 and min(abs(o1), abs(o2)) > scale) or (
        o3 * o4 > 0 and min(abs(o3), abs(o4)) > scale
    )
    t = t_of(a, b)
    if proper:
        assert 0.0 <= t <= 1.0
        p = np.array([a[0] + t * (a[2] - a[0]), a[1] + t * (a[3] - a[1])])
        assert point_segment_distance(p, np.array([b]))[0] <= 1e-6 * (1 + np.abs(p).max())
    if separated:
        assert math.isinf(t)


@settings(max_examples=200, deadline=None)
@given(segment, segment)
def test_intersection_is_symmetric(a, b):
    assert segments_intersect(np.array(a), np.array(b)) == segments_intersect(
        np.array(b), np.array(a)
    ) or min(
        abs(orientation(*a[:2], *a[2:], *b[:2])), abs(orientation(*a[:2], *a[2:], *b[2:])),
        abs(orientation(*b[:2], *b[2:], *a[:2])), abs(orientation(*b[:2], *b[2:], *a[2:])),
    ) < 1e-6 * (1 + max(map(abs, a + b))) ** 2  # only borderline (touching) cases may differ
