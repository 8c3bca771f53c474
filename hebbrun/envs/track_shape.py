"""Does a map make sense as a track? The driveable region of the start, and the lap centre.

Rules (each refusal is one :class:`~hebbrun.core.config.ConfigError` line naming the file):

1. **The start lies in the driveable region.** The walls, split where they cross or touch,
   form a planar graph (:class:`WallGraph`); the region the car can reach from the start is
   the face of that graph containing it. That face must be bounded (the car cannot drive
   off to infinity), and it must not be an island: on a ring of two closed wall loops, the
   start lies inside the outer loop and outside every inner one. For wall soups whose walls
   are not closed loops this implies that a ray from the start hits a wall in every one of
   16 directions (checked first: the message then names the escaping direction); the face
   test also finds gaps no ray of the 16 passes through (an open ring).
2. **The lap centre is not in the driveable region**, nor outside the walls that enclose
   it: laps are counted as the angle the car turns around the centre, which is only a lap
   count when the lane goes around it.

Faces are found exactly (no rasterising): every half-edge of the graph belongs to one face
boundary walk; a point lies in a bounded face of a connected component when a ray from it
crosses that face's walk an odd number of times. Two points lie in the same face of the
whole graph when they do in every component (its components are disjoint compact
connected sets, so this is Janiszewski's theorem). Wall endpoints closer than
``1e-9 x`` the map's size count as joined.
"""

from __future__ import annotations

import math

import numpy as np

from hebbrun.core.config import ConfigError
from hebbrun.envs.geometry import hit_fraction_np, ray_distance

#: Directions of the soup rule's rays (every 22.5 degrees).
RAY_DIRECTIONS = 16
#: Endpoints closer than this fraction of the map's diagonal are joined.
JOIN_TOLERANCE = 1e-9


class _UnionFind:
    """Disjoint sets of 0..n-1 (path halving)."""

    def __init__(self, n: int) -> None:
        self.parent = list(range(n))

    def root(self, i: int) -> int:
        while self.parent[i] != i:
            self.parent[i] = self.parent[self.parent[i]]
            i = self.parent[i]
        return i

    def join(self, i: int, j: int) -> None:
        self.parent[self.root(i)] = self.root(j)


class WallGraph:
    """The walls as a planar graph: vertices where walls end, touch or cross.

    Args:
        walls: (W, 4) wall segments [x1, y1, x2, y2] (non-zero length).
    """

    def __init__(self, walls: np.ndarray) -> None:
        walls = np.asarray(walls, dtype=np.float64)
        lo, hi = walls.reshape(-1, 2).min(axis=0), walls.reshape(-1, 2).max(axis=0)
        self.tol = JOIN_TOLERANCE * max(float(np.hypot(*(hi - lo))), 1.0)
        points, wall_of_edge, edges = self._split(walls)
        self.points = points
        self.edges = edges
        self.edge_wall = wall_of_edge
        self._faces()

    # --- construction ---------------------------------------------------------------

    def _split(self, walls: np.ndarray):
        """Cut every wall where another crosses it or ends on it; merge coincident points."""
        ends = np.vstack([walls[:, :2], walls[:, 2:]])
        raw: list[np.ndarray] = []
        owner: list[int] = []
        for i, (x1, y1, x2, y2) in enumerate(walls):
            d = np.array([x2 - x1, y2 - y1])
            t = hit_fraction_np(walls[i], walls)  # first shared point with each wall
            t = t[np.isfinite(t)]
            rel = ends - np.array([x1, y1])
            s = np.clip(rel @ d / (d @ d), 0.0, 1.0)  # other walls' endpoints on this wall
            near = np.hypot(*(rel - s[:, None] * d).T) <= self.tol
            cuts = np.unique(np.concatenate([[0.0, 1.0], t, s[near]]))
            raw.append(np.array([x1, y1]) + cuts[:, None] * d)
            owner.append(i)
        flat = np.vstack(raw)
        vertex = self._merge(flat)
        points = np.zeros((int(vertex.max()) + 1, 2))
        points[vertex] = flat
        edges: dict[tuple[int, int], int] = {}
        k = 0
        for i, pts in zip(owner, raw):
            ids = vertex[k:k + len(pts)]
            k += len(pts)
            for a, b in zip(ids[:-1], ids[1:]):
                if a != b:
                    edges.setdefault((min(a, b), max(a, b)), i)
        pairs = np.array(list(edges), dtype=np.int64).reshape(-1, 2)
        return points, np.array(list(edges.values()), dtype=np.int64), pairs

    def _merge(self, flat: np.ndarray) -> np.ndarray:
        """Vertex id of each point: points within ``tol`` of each other share one."""
        cell_of: dict[tuple[int, int], list[int]] = {}
        groups = _UnionFind(len(flat))
        for i, (x, y) in enumerate(flat):
            cx, cy = math.floor(x / self.tol), math.floor(y / self.tol)
            for dx in (-1, 0, 1):
                for dy in (-1, 0, 1):
                    for j in cell_of.get((cx + dx, cy + dy), ()):
                        if math.hypot(x - flat[j, 0], y - flat[j, 1]) <= self.tol:
                            groups.join(i, j)
            cell_of.setdefault((cx, cy), []).append(i)
        _, vertex = np.unique([groups.root(i) for i in range(len(flat))], return_inverse=True)
        return vertex

    def _faces(self) -> None:
        """Components, and the boundary walk of every face (outer walk of each component)."""
        n = len(self.points)
        neighbours: list[list[int]] = [[] for _ in range(n)]
        for a, b in self.edges:
            neighbours[a].append(b)
            neighbours[b].append(a)
        # Neighbours of each vertex sorted by angle (counter-clockwise in x-right, y-up terms).
        self._around = []
        for v in range(n):
            d = self.points[neighbours[v]] - self.points[v]
            order = np.argsort(np.arctan2(d[:, 1], d[:, 0]), kind="stable")
            self._around.append([neighbours[v][k] for k in order])
        self._position = [{w: k for k, w in enumerate(ring)} for ring in self._around]
        groups = _UnionFind(n)
        for a, b in self.edges:
            groups.join(int(a), int(b))
        comp = [groups.root(v) for v in range(n)]
        roots = sorted({comp[int(a)] for a, _ in self.edges})
        index_of = {r: k for k, r in enumerate(roots)}
        self.components = [{"vertices": np.flatnonzero(np.array(comp) == r), "outer": None,
                            "bounded": []} for r in roots]
        # The outer face walk of a component passes its leftmost vertex v0 and leaves it
        # along the first edge counter-clockwise after the direction 180 degrees (nothing of
        # the component lies left of v0): the smallest angle.
        outer_edge = []
        for c in self.components:
            pts = self.points[c["vertices"]]
            v0 = int(c["vertices"][np.lexsort((pts[:, 1], pts[:, 0]))[0]])
            outer_edge.append((v0, self._around[v0][0]))
        seen: set[tuple[int, int]] = set()
        for a, b in self.edges:
            for u, v in ((int(a), int(b)), (int(b), int(a))):
                if (u, v) in seen:
                    continue
                vertices, half_edges = self._walk(u, v, seen)
                k = index_of[comp[u]]
                if outer_edge[k] in half_edges:
                    self.components[k]["outer"] = vertices
                else:
                    self.components[k]["bounded"].append(vertices)

    def _walk(self, u: int, v: int, seen: set) -> tuple[np.ndarray, set]:
        """The face boundary walk through half-edge u -> v: its vertices and half-edges
        (the walk goes on along the first edge counter-clockwise after the way back)."""
        start = (u, v)
        vertices = [u]
        half_edges = set()
        while True:
            seen.add((u, v))
            half_edges.add((u, v))
            vertices.append(v)
            ring = self._around[v]
            w = ring[(self._position[v][u] + 1) % len(ring)]
            u, v = v, w
            if (u, v) == start:
                break
        return np.array(vertices[:-1]), half_edges

    # --- queries --------------------------------------------------------------------

    def _odd_crossings(self, walk: np.ndarray, point: tuple[float, float]) -> bool:
        px, py = point
        a = self.points[walk]
        b = np.roll(a, -1, axis=0)
        straddle = (a[:, 1] > py) != (b[:, 1] > py)
        with np.errstate(divide="ignore", invalid="ignore"):
            x_cross = a[:, 0] + (py - a[:, 1]) * (b[:, 0] - a[:, 0]) / (b[:, 1] - a[:, 1])
        return bool(np.count_nonzero(straddle & (x_cross > px)) % 2)

    def locate(self, point: tuple[float, float]) -> tuple[int, ...]:
        """Per component, the index of the bounded face containing ``point`` (-1: its
        unbounded face). Equal tuples = the same face of the whole graph."""
        out = []
        for c in self.components:
            found = -1
            for k, walk in enumerate(c["bounded"]):
                if self._odd_crossings(walk, point):
                    found = k
                    break
            out.append(found)
        return tuple(out)

    def outer_area(self, k: int) -> float:
        """Area enclosed by the outer walk of component ``k`` (shoelace formula)."""
        p = self.points[self.components[k]["outer"]]
        q = np.roll(p, -1, axis=0)
        return abs(float(np.sum(p[:, 0] * q[:, 1] - q[:, 0] * p[:, 1]))) / 2.0

    def component_wall(self, k: int) -> int:
        """The lowest wall index among the walls of component ``k``."""
        members = set(self.components[k]["vertices"].tolist())
        return int(min(w for (a, _), w in zip(self.edges, self.edge_wall) if int(a) in members))


def escaping_ray(walls: np.ndarray, point: tuple[float, float]) -> float | None:
    """The first of :data:`RAY_DIRECTIONS` directions (degrees) in which a ray from
    ``point`` hits no wall, or None when every ray hits one."""
    reach = 2.0 * float(np.hypot(*(walls.reshape(-1, 2) - np.asarray(point)).T).max()) + 1.0
    for k in range(RAY_DIRECTIONS):
        angle = 360.0 * k / RAY_DIRECTIONS
        if ray_distance(point, angle, reach, walls)[1] < 0:
            return angle
    return None


def check_track_shape(walls: np.ndarray, start: tuple[float, float, float],
                      centre: np.ndarray, source: str) -> None:
    """Raise ConfigError (one line naming ``source``) unless the start lies in a bounded lane
    that is not an island and the lap centre lies outside that lane (module docstring)."""
    graph = WallGraph(walls)
    sx, sy = float(start[0]), float(start[1])
    where = graph.locate((sx, sy))
    enclosing = [k for k, face in enumerate(where) if face >= 0]
    pose = f"start pose ({sx:g}, {sy:g})"
    if not enclosing:
        angle = escaping_ray(walls, (sx, sy))
        if angle is not None:
            raise ConfigError(
                f"{source}: {pose} is not enclosed by the walls: the ray at {angle:g} degrees "
                "from it hits no wall (a start outside every wall, or an open ring)")
        raise ConfigError(
            f"{source}: {pose} is not enclosed by the walls: a gap lets the car out, though "
            f"each of the {RAY_DIRECTIONS} rays from it hits a wall (an open ring?)")
    if len(enclosing) > 1:
        inner = min(enclosing, key=graph.outer_area)  # the innermost loop around the start
        raise ConfigError(
            f"{source}: {pose} lies inside an inner wall loop (the one through wall "
            f"{graph.component_wall(inner)}), not in the lane (inside the outer loop and "
            "outside every inner one)")
    cx, cy = float(centre[0]), float(centre[1])
    at_centre = graph.locate((cx, cy))
    if at_centre == where:
        raise ConfigError(
            f"{source}: lap centre ({cx:g}, {cy:g}) lies in the lane the car drives in; laps "
            "are counted around it, so it must lie off the lane (e.g. inside the inner wall "
            "loop)")
    if at_centre[enclosing[0]] < 0:
        raise ConfigError(
            f"{source}: lap centre ({cx:g}, {cy:g}) lies outside the outer wall loop: a lap "
            "does not go around it, so laps would not count (it must lie off the lane, e.g. "
            "inside the inner wall loop)")
