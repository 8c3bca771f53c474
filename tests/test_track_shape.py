"""A map must make sense as a track: the start in a closed lane, the lap centre off
it; and loaded tracks are cached by content, so the run uses the object the check built."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest
import yaml
from omegaconf import OmegaConf

from hebbrun.core.config import ConfigError, validate_node
from hebbrun.envs.car_track import CarTrackConfig, make_car_sim
from hebbrun.envs.track_shape import WallGraph, check_track_shape, escaping_ray
from hebbrun.envs.tracks import BUILTIN_TRACKS, load_track, load_track_file

OUTER = [[0, 0], [300, 0], [300, 300], [0, 300]]
INNER = [[100, 100], [200, 100], [200, 200], [100, 200]]


def ring(**changes) -> dict:
    """A square ring in the plain format: lane between 0..300 and the island 100..200."""
    data = {"start": {"x": 50, "y": 50, "heading": 0}, "centre": [150, 150],
            "loops": [OUTER, INNER]}
    data.update(changes)
    return data


def refused(tmp_path, data: dict) -> str:
    path = tmp_path / "track.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError) as err:
        load_track(str(path))
    message = str(err.value)
    assert message.startswith(f"{path}: ") and "\n" not in message
    return message[len(str(path)) + 2:]


@pytest.mark.parametrize("name", BUILTIN_TRACKS)
def test_the_builtin_tracks_and_the_original_map_pass(name):
    track = load_track(name)  # checked on load
    graph = WallGraph(track.walls)
    # Two closed wall loops; the start is inside exactly one (the outer), the centre in both.
    assert len(graph.components) == 2
    assert sorted(face >= 0 for face in graph.locate(track.start[:2])) == [False, True]
    assert graph.locate(tuple(track.centre)) == (0, 0)
    assert escaping_ray(track.walls, track.start[:2]) is None


def test_a_start_outside_every_wall_is_refused(tmp_path):
    message = refused(tmp_path, ring(start={"x": 500, "y": 150}))
    assert message == ("start pose (500, 150) is not enclosed by the walls: the ray at 0 "
                       "degrees from it hits no wall (a start outside every wall, or an open "
                       "ring)")


def test_an_open_ring_is_refused_when_a_ray_escapes(tmp_path):
    # The outer wall as an open polyline: its left side (x = 0) is missing.
    message = refused(tmp_path, ring(loops=[INNER], polylines=[OUTER]))
    assert message.startswith("start pose (50, 50) is not enclosed by the walls: the ray at "
                              "112.5 degrees from it hits no wall")


def test_an_open_ring_is_refused_when_its_gap_is_between_the_rays(tmp_path):
    # A 2-unit gap in the left wall at y = 60..62: the rays from (50, 50) at 157.5 and 180
    # degrees meet the wall at y = 70.7 and 50, so all 16 hit; the face test finds the gap.
    outer = [[0, 62], [0, 300], [300, 300], [300, 0], [0, 0], [0, 60]]
    data = ring(loops=[INNER], polylines=[outer])
    assert escaping_ray(np.array(ring_walls(data)), (50.0, 50.0)) is None
    message = refused(tmp_path, data)
    assert message == ("start pose (50, 50) is not enclosed by the walls: a gap lets the car "
                       "out, though each of the 16 rays from it hits a wall (an open ring?)")
    # Closing the gap makes it a track.
    closed = ring(loops=[INNER], polylines=[[*outer, [0, 62]]])
    path = tmp_path / "closed.yaml"
    path.write_text(yaml.safe_dump(closed))
    load_track(str(path))


def ring_walls(data: dict) -> list[list[float]]:
    walls = []
    for loop in data.get("loops", []):
        walls += [[*a, *b] for a, b in zip(loop, loop[1:] + loop[:1])]
    for line in data.get("polylines", []):
        walls += [[*a, *b] for a, b in zip(line[:-1], line[1:])]
    return walls


def test_a_start_on_the_island_is_refused(tmp_path):
    message = refused(tmp_path, ring(start={"x": 150, "y": 130}))
    assert message == ("start pose (150, 130) lies inside an inner wall loop (the one through "
                       "wall 4), not in the lane (inside the outer loop and outside every "
                       "inner one)")


def test_a_lap_centre_in_the_lane_is_refused(tmp_path):
    message = refused(tmp_path, ring(centre=[250, 250]))
    assert message == ("lap centre (250, 250) lies in the lane the car drives in; laps are "
                       "counted around it, so it must lie off the lane (e.g. inside the inner "
                       "wall loop)")
    # Also on the far side of the ring, out of sight of the start.
    assert refused(tmp_path, ring(centre=[280, 280])).startswith("lap centre (280, 280)")


def test_a_lap_centre_outside_the_track_is_refused(tmp_path):
    # A lap around the ring turns 0 degrees around a point outside it: no laps would count.
    message = refused(tmp_path, ring(centre=[1000, 1000]))
    assert message == ("lap centre (1000, 1000) lies outside the outer wall loop: a lap does "
                       "not go around it, so laps would not count (it must lie off the lane, "
                       "e.g. inside the inner wall loop)")


def test_a_wall_soup_of_crossing_walls_is_split_into_faces(tmp_path):
    # Every wall of the ring overshoots its corners by 20 units: no endpoint is shared, the
    # walls cross. Still a track; its centre in the lane is still refused.
    def overshoot(loop):
        walls = []
        for a, b in zip(loop, loop[1:] + loop[:1]):
            a, b = np.array(a, float), np.array(b, float)
            d = (b - a) / np.hypot(*(b - a)) * 20
            walls.append([float(v) for v in (*(a - d), *(b + d))])
        return walls

    soup = {"start": {"x": 50, "y": 50}, "centre": [150, 150],
            "walls": overshoot(OUTER) + overshoot(INNER)}
    path = tmp_path / "soup.yaml"
    path.write_text(yaml.safe_dump(soup))
    load_track(str(path))
    assert refused(tmp_path, dict(soup, centre=[50, 250])).startswith("lap centre (50, 250)")
    graph = WallGraph(np.array(soup["walls"]))
    assert len(graph.components) == 2  # the outer and inner crossings join into two graphs


def test_check_track_shape_names_its_source():
    walls = np.array(ring_walls(ring()), dtype=float)
    with pytest.raises(ConfigError, match=r"^my map: lap centre \(50, 60\)"):
        check_track_shape(walls, (50.0, 50.0, 0.0), np.array([50.0, 60.0]), "my map")


# ---------------------------------------------------------------- cache


def test_loads_are_cached_by_content(tmp_path):
    path = tmp_path / "track.yaml"
    path.write_text(yaml.safe_dump(ring()))
    first, where, digest = load_track_file(str(path))
    assert where == path and digest == hashlib.sha256(path.read_bytes()).hexdigest()
    assert load_track(str(path)) is first
    assert not first.walls.flags.writeable and not first.centre.flags.writeable
    # A changed file is loaded and checked afresh.
    path.write_text(yaml.safe_dump(ring(start={"x": 60, "y": 50})))
    second = load_track(str(path))
    assert second is not first and second.start[0] == 60
    path.write_text(yaml.safe_dump(ring(centre=[250, 250])))
    with pytest.raises(ConfigError, match="lap centre"):
        load_track(str(path))


def test_the_run_uses_the_track_object_the_config_check_built(tmp_path):
    (tmp_path / "track.yaml").write_text(yaml.safe_dump(ring()))
    node = validate_node("env", OmegaConf.create({"name": "car_track", "track": "track.yaml"}))
    records = CarTrackConfig.prepare(node, tmp_path, "env")
    path = tmp_path / "track.yaml"
    assert node.track == str(path)
    assert records == {"env.track": {"spec": "track.yaml", "path": str(path),
                                     "sha256": hashlib.sha256(path.read_bytes()).hexdigest()}}
    sim = make_car_sim(node, 2)
    assert sim.track is load_track_file("track.yaml", tmp_path)[0]
    # The sim drives on its own copy of the walls (the shared track stays read-only).
    assert sim._walls.flags.writeable and np.array_equal(sim._walls, sim.track.walls)


def test_the_cli_refuses_a_bad_track_before_creating_anything(tmp_path):
    import subprocess
    import sys

    (tmp_path / "open.yaml").write_text(yaml.safe_dump(ring(loops=[INNER], polylines=[OUTER])))
    done = subprocess.run(
        [sys.executable, "-m", "hebbrun.engine.cli", "env.track=open.yaml", "repeats=1",
         "protocol.ticks=10", f"runner.results_dir={tmp_path / 'results'}"],
        cwd=tmp_path, capture_output=True, text=True)
    assert done.returncode == 2
    assert done.stderr.splitlines()[-1] == (
        f"hebbrun: error: {tmp_path / 'open.yaml'}: start pose (50, 50) is not enclosed by "
        "the walls: the ray at 112.5 degrees from it hits no wall (a start outside every "
        "wall, or an open ring)")
    assert not (tmp_path / "results" / "laps").exists()  # no run folder
