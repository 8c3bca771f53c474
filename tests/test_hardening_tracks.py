"""Track files that would exhaust the machine or break the arithmetic: bounded YAML alias
expansion, coordinate and wall-count limits, and the shape check's grid (the same planar
graph as testing every pair of walls)."""

from __future__ import annotations

import json
import math
import tracemalloc

import numpy as np
import pytest
import yaml

from hebbrun.core.config import ConfigError
from hebbrun.envs import tracks
from hebbrun.envs.geometry import hit_fraction_np
from hebbrun.envs.track_shape import WallGraph, nearby_walls
from hebbrun.envs.tracks import load_track, load_yaml_bounded


def ring(n: int) -> dict:
    """A circular lane of two closed loops of n/2 walls each (start on its top)."""
    def loop(radius: float, k: int) -> list[list[float]]:
        return [[2000 + radius * math.cos(2 * math.pi * i / k),
                 1500 + radius * math.sin(2 * math.pi * i / k)] for i in range(k)]
    return {"start": {"x": 2000, "y": 350, "heading": 0}, "centre": [2000, 1500],
            "loops": [loop(1300, n // 2), loop(1000, n // 2)]}


def test_a_yaml_billion_laughs_is_refused_before_it_is_expanded(tmp_path):
    """9^9 strings in 352 bytes: refused from the composed graph, which stays small."""
    lines = ['a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]']
    for prev, name in zip("abcdefgh", "bcdefghi"):
        lines.append(f"{name}: &{name} [{','.join([f'*{prev}'] * 9)}]")
    path = tmp_path / "laughs.yaml"
    path.write_text("\n".join([*lines, "walls: *i"]) + "\n")
    tracemalloc.start()
    try:
        with pytest.raises(ConfigError) as refused:
            load_track(str(path))
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert str(refused.value) == (
        f"{path}: its aliases ('*name' repeats the value anchored as '&name') expand to more "
        "than 2,000,000 values; a map needs far fewer")
    assert peak < 20 * 2**20  # the expanded document would be gigabytes


def test_aliases_within_the_bound_load_as_plain_yaml():
    text = "w: &w [0, 0, 10, 0]\nwalls: [*w, *w]\n"
    assert load_yaml_bounded(text, "t.yaml") == {"w": [0, 0, 10, 0],
                                                 "walls": [[0, 0, 10, 0], [0, 0, 10, 0]]}
    # the mapping, its 2 keys, [0, 0, 10, 0] (5 values) and walls: 1 list + 2 x 5 values
    assert tracks.expanded_size(yaml.compose(text), 100) == 1 + 2 + 5 + 11


@pytest.mark.parametrize("field, value, message", [
    ("centre", [1e10, 0], "centre point has a coordinate beyond +-1e+09 units (1e+10)"),
    ("start", {"x": -2e9, "y": 0}, "start pose has a coordinate beyond +-1e+09 units (-2e+09)"),
])
def test_coordinates_beyond_the_limit_are_refused(tmp_path, field, value, message):
    path = tmp_path / "far.json"
    path.write_text(json.dumps({**ring(8), field: value}))
    with pytest.raises(ConfigError) as refused:
        load_track(str(path))
    assert str(refused.value) == f"{path}: {message}; a map's coordinates must be within it"


def test_a_map_of_more_walls_than_the_limit_is_refused(tmp_path, monkeypatch):
    monkeypatch.setattr(tracks, "MAX_WALLS", 10)
    path = tmp_path / "many.json"
    path.write_text(json.dumps(ring(12)))
    with pytest.raises(ConfigError) as refused:
        load_track(str(path))
    assert str(refused.value) == f"{path}: 12 walls, more than the 10 a map may have"


def brute_force_points(walls: np.ndarray, graph: WallGraph) -> np.ndarray:
    """The graph's vertices as testing every pair of walls finds them: each wall's cut
    fractions from every other wall, the cut points merged within the graph's tolerance."""
    ends = np.vstack([walls[:, :2], walls[:, 2:]])
    cut_points = []
    for i, (x1, y1, x2, y2) in enumerate(walls):
        d = np.array([x2 - x1, y2 - y1])
        t = hit_fraction_np(walls[i], walls)
        rel = ends - np.array([x1, y1])
        s = np.clip(rel @ d / (d @ d), 0.0, 1.0)
        near = np.hypot(*(rel - s[:, None] * d).T) <= graph.tol
        cuts = np.unique(np.concatenate([[0.0, 1.0], t[np.isfinite(t)], s[near]]))
        cut_points.append(np.array([x1, y1]) + cuts[:, None] * d)
    flat = np.vstack(cut_points)
    vertex = graph._merge(flat)
    points = np.zeros((int(vertex.max()) + 1, 2))
    points[vertex] = flat
    return points


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_grid_finds_every_wall_a_wall_meets(seed):
    """Random soups (short walls, a few long ones spanning the grid, walls ending on others):
    the candidates of each wall include every wall that crosses it or ends on it, and the
    graph's vertices are those of testing every pair."""
    rng = np.random.default_rng(seed)
    short = rng.uniform(0, 1000, (400, 2))
    walls = np.hstack([short, short + rng.normal(0, 15, (400, 2))])
    long = rng.uniform(0, 1000, (6, 4))
    touching = np.hstack([walls[:20, 2:], walls[:20, 2:] + rng.normal(0, 30, (20, 2))])
    walls = np.vstack([walls, long, touching])
    graph = WallGraph(walls)
    candidates = nearby_walls(walls, graph.tol)
    ends = np.vstack([walls[:, :2], walls[:, 2:]])
    for i, found in enumerate(candidates):
        meets = np.isfinite(hit_fraction_np(walls[i], walls))
        d = walls[i, 2:] - walls[i, :2]
        rel = ends - walls[i, :2]
        s = np.clip(rel @ d / (d @ d), 0.0, 1.0)
        near = np.hypot(*(rel - s[:, None] * d).T) <= graph.tol
        near = near[:len(walls)] | near[len(walls):]
        assert set(np.flatnonzero(meets | near).tolist()) <= set(found.tolist()), i
    assert len(graph.edges) > len(walls)  # walls cross: some are split
    np.testing.assert_array_equal(graph.points, brute_force_points(walls, graph))


def test_the_built_in_tracks_build_the_same_graph_as_every_pair():
    """The grid changes no built-in track's graph."""
    for name in tracks.BUILTIN_TRACKS:
        walls = load_track(name).walls
        graph = WallGraph(walls)
        np.testing.assert_array_equal(graph.points, brute_force_points(walls, graph))


@pytest.mark.slow
def test_a_map_of_30000_walls_is_checked(tmp_path):
    """The shape check of a large map runs (about linear time with the grid; it was
    quadratic: 30,000 walls took minutes)."""
    path = tmp_path / "ring.json"
    path.write_text(json.dumps(ring(30_000)))
    assert load_track(str(path)).walls.shape == (30_000, 4)
