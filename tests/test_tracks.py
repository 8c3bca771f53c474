"""Track model and loaders: built-ins, RAAHN XML, the plain YAML/JSON format, bad maps."""

from __future__ import annotations

import hashlib
import json
import logging
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import REFERENCE_MAP  # noqa: E402  (the built-in raahn map file)

from hebbrun.core.config import ConfigError
from hebbrun.envs.geometry import point_segment_distance
from hebbrun.envs.tracks import (
    BUILTIN_PARAMS,
    BUILTIN_TRACKS,
    Track,
    clear_track_cache,
    cornered_ring,
    generate_builtin,
    load_track,
    track_from_dict,
)

# A square ring: outer loop 0..300, inner loop (the island, with the lap centre) 100..200.
SQUARE = {
    "name": "square",
    "start": {"x": 50, "y": 50, "heading": 0},
    "centre": [150, 150],
    "loops": [[[0, 0], [300, 0], [300, 300], [0, 300]],
              [[100, 100], [200, 100], [200, 200], [100, 200]]],
}


def xml_map(walls, start=(50.0, 50.0, 0.0), centre=(150.0, 150.0)) -> str:
    parts = ['<?xml version="1.0" encoding="utf-8"?>\n<Map>']
    if start is not None:
        parts.append(f"<Robot><X>{start[0]}</X><Y>{start[1]}</Y><Angle>{start[2]}</Angle></Robot>")
    for x, y, rx, ry in walls:
        parts.append(
            f'<Entity Type="Wall"><X>{x}</X><Y>{y}</Y><RelX>{rx}</RelX><RelY>{ry}</RelY>'
            "<Angle>0</Angle></Entity>"
        )
    if centre is not None:
        parts.append(
            f'<Entity Type="Point"><X>{centre[0]}</X><Y>{centre[1]}</Y><RelX>0</RelX>'
            "<RelY>0</RelY><Angle>0</Angle></Entity>"
        )
    return "\n".join(parts + ["</Map>"])


# The same ring as RAAHN XML walls (X, Y, RelX, RelY): outer walls 0-3, inner walls 4-7.
BOX_WALLS = [(0, 0, 300, 0), (300, 0, 0, 300), (300, 300, -300, 0), (0, 300, 0, -300),
             (100, 100, 100, 0), (200, 100, 0, 100), (200, 200, -100, 0), (100, 200, 0, -100)]


@pytest.mark.parametrize("name", BUILTIN_TRACKS)
def test_builtin_tracks_load_and_are_closed_rings(name):
    track = load_track(name)
    assert isinstance(track, Track) and track.name == name
    assert track.walls.dtype == np.float64 and track.walls.shape[1] == 4
    assert track.centre.shape == (2,) and len(track.start) == 3
    assert track.source == f"builtin:{name}"
    # The start lies in the lane: well clear of every wall (the original map's start is
    # 46 units from the inner wall).
    clearance = 40 if name == "raahn" else 100
    assert point_segment_distance(np.array(track.start[:2]), track.walls).min() > clearance


def test_builtin_raahn_is_the_unmodified_original_map_with_its_licence():
    folder = Path(__file__).resolve().parents[1] / "hebbrun" / "envs" / "tracks"
    # sha256 of the RAAHN simulation's XMap (the file shipped as hebbrun/envs/tracks/raahn)
    digest = hashlib.sha256((folder / "raahn.xml").read_bytes()).hexdigest()
    assert digest == "3b5ecb93a7e9df1e699ee2a00241c2be6c43f098d9678f015e95c35a2e2e9779"
    assert "Apache License" in (folder / "LICENSE-raahn.txt").read_text()
    assert "Copyright 2016 Joshua Bowren" in (folder / "NOTICE-raahn.txt").read_text()
    track = load_track("raahn")
    assert track.walls.shape == (107, 4)
    assert track.start[:2] == pytest.approx((1561.93, 505.79), abs=0.01)


def wall_loops(walls: np.ndarray, tol: float = 1.0) -> list[np.ndarray]:
    """Group walls into chains that share endpoints (the two closed walls of a ring)."""
    label = list(range(len(walls)))

    def root(i):
        while label[i] != i:
            i = label[i]
        return i

    ends = np.vstack([walls[:, :2], walls[:, 2:]])
    owner = np.concatenate([np.arange(len(walls))] * 2)
    for i, p in enumerate(ends):
        for j in np.flatnonzero(np.hypot(*(ends - p).T) < tol):
            label[root(owner[i])] = root(owner[j])
    roots = np.array([root(i) for i in range(len(walls))])
    return [walls[roots == r] for r in np.unique(roots)]


def lane_widths(track: Track, step: float = 20.0) -> np.ndarray:
    """Lane width along the track: from points every ``step`` units along each wall loop,
    the distance to the other loop."""
    loops = wall_loops(track.walls)
    assert len(loops) == 2
    widths = []
    for mine, other in (loops, loops[::-1]):
        for x1, y1, x2, y2 in mine:
            n = max(1, int(np.hypot(x2 - x1, y2 - y1) / step))
            for t in np.arange(n) / n:
                p = np.array([x1 + t * (x2 - x1), y1 + t * (y2 - y1)])
                widths.append(point_segment_distance(p, other).min())
    return np.array(widths)


def test_default_cross_track_has_the_specified_size_and_lane():
    track = load_track("cross")
    xmin, ymin, xmax, ymax = track.bounds
    assert 4000 <= xmax - xmin <= 4200 and 3000 <= ymax - ymin <= 3200
    # Lane width along the whole track: about 300 units (the specified 300-400; the RAAHN map's
    # median is 294 and its quartiles 250-335), narrower at the waists, wider in the lobes.
    widths = lane_widths(track)
    assert 240 <= widths.min() and widths.max() <= 370
    assert 280 <= np.median(widths) <= 320
    assert np.percentile(widths, 75) - np.percentile(widths, 25) > 40
    # The start is on the centre line of the top waist's straight (as on the RAAHN map):
    # the nearest walls above and below it are straight for 300 units either way.
    x, y, heading = track.start
    assert heading == 0.0
    d = point_segment_distance(np.array([x, y]), track.walls)
    assert 240 <= np.sort(d)[:2].sum() <= 260
    for wall in track.walls[np.argsort(d)[:2]]:
        assert abs(wall[3] - wall[1]) < 0.05 * abs(wall[2] - wall[0])  # about horizontal
        assert min(wall[0], wall[2]) < x - 300 or max(wall[0], wall[2]) > x + 300


def test_cross_lane_width_resembles_the_reference_map():
    reference = lane_widths(load_track(str(REFERENCE_MAP)))
    ours = lane_widths(load_track("cross"))
    assert np.median(ours) == pytest.approx(np.median(reference), rel=0.1)
    assert ours.mean() == pytest.approx(reference.mean(), rel=0.1)


def test_cornered_ring_mirrors_the_quadrant_and_keeps_the_widths():
    quadrant = [[0, -800, 0, 300], [1200, -800, 400, 300], [1200, 0, 0, 300]]  # a rounded box
    data = cornered_ring("box", quadrant, centre=(0.0, 0.0))
    track = track_from_dict(data, "gen", "box")
    assert track.start == (0.0, -800.0, 0.0)
    xmin, ymin, xmax, ymax = track.bounds
    assert (xmin, ymin) == pytest.approx((-xmax, -ymax), abs=2.0)  # mirror symmetric
    assert xmax == pytest.approx(1350, abs=2) and ymax == pytest.approx(950, abs=2)
    # both walls are within the 15-unit simplification tolerance of the exact offsets
    np.testing.assert_allclose(lane_widths(track, step=50.0), 300.0, atol=30.0)


def test_builtin_yaml_matches_its_generator():
    # The packaged YAML is generated from BUILTIN_PARAMS; they must not drift apart.
    for name in BUILTIN_PARAMS:
        generated = track_from_dict(generate_builtin(name), "gen", name)
        np.testing.assert_allclose(generated.walls, load_track(name).walls, atol=1e-6)


def test_xml_loader_reads_walls_start_and_centre(tmp_path):
    path = tmp_path / "box.xml"
    path.write_text(xml_map(BOX_WALLS))
    track = load_track(str(path))
    assert track.name == "box" and track.start == (50.0, 50.0, 0.0)
    np.testing.assert_allclose(track.centre, [150, 150])
    # Wall = (X, Y) -> (X + RelX, Y + RelY), direction kept.
    np.testing.assert_allclose(track.walls[1], [300, 0, 300, 300])


def test_relative_paths_resolve_against_the_working_directory(tmp_path, monkeypatch):
    (tmp_path / "maps").mkdir()
    (tmp_path / "maps" / "box.xml").write_text(xml_map(BOX_WALLS))
    monkeypatch.chdir(tmp_path)
    assert load_track("maps/box.xml").walls.shape == (8, 4)


def test_zero_length_walls_are_dropped_with_one_plain_warning_per_track(tmp_path, caplog):
    path = tmp_path / "z.xml"
    path.write_text(xml_map(BOX_WALLS + [(10, 10, 0, 0)]))
    with caplog.at_level(logging.WARNING, logger="hebbrun"):
        track = load_track(str(path))
        again = load_track(str(path))
    assert track.walls.shape == (8, 4) and again is track
    assert [(r.name, r.levelno, r.getMessage()) for r in caplog.records] == [
        ("hebbrun", logging.WARNING, f"{path}: dropped 1 zero-length wall(s) (indices [8])")]


def test_the_zero_length_warning_is_one_plain_stderr_line_per_track():
    # Printed once however often the map is loaded, and without a source line (file:line),
    # as warnings.warn would print it.
    code = ("from hebbrun.envs.tracks import load_track, load_track_file\n"
            "for _ in range(3): load_track('raahn')\n"
            "load_track_file('raahn')\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True)
    assert done.stderr == ("builtin:raahn: dropped 3 zero-length wall(s) "
                           "(indices [10, 16, 108])\n")


@pytest.mark.parametrize(
    "text, message",
    [
        (xml_map([]), "no walls"),
        (xml_map(BOX_WALLS, centre=None), "missing centre"),
        (xml_map(BOX_WALLS, start=None), "missing start"),
        (xml_map(BOX_WALLS)[:-10], "malformed XML"),
        (xml_map(BOX_WALLS).replace("<X>200</X>", "<X>nan</X>"), "non-finite"),
        (xml_map(BOX_WALLS).replace("<X>200</X>", "<X>abc</X>"), "not a number"),
        (xml_map(BOX_WALLS, start=(100.0, 0.0, 0.0)), "on or inside wall 0"),
        (xml_map(BOX_WALLS, start=(1.0, 100.0, 0.0)), "on or inside wall 3"),
    ],
)
def test_bad_xml_maps_give_one_line_errors_naming_the_file(tmp_path, text, message):
    path = tmp_path / "bad.xml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=message) as err:
        load_track(str(path))
    assert str(path) in str(err.value) and "\n" not in str(err.value)


def test_a_map_of_only_zero_length_walls_is_empty(tmp_path):
    path = tmp_path / "zeros.xml"
    path.write_text(xml_map([(5, 5, 0, 0)]))
    with pytest.raises(ConfigError, match="no walls"):
        load_track(str(path))


@pytest.mark.parametrize("suffix", [".yaml", ".json"])
def test_plain_format_loops_walls_and_polylines(tmp_path, suffix):
    data = dict(SQUARE, walls=[[20, 20, 30, 20]], polylines=[[[150, 150], [160, 160], [170, 150]]])
    path = tmp_path / f"sq{suffix}"
    path.write_text(json.dumps(data) if suffix == ".json" else yaml.safe_dump(data))
    track = load_track(str(path))
    assert track.name == "square"
    assert track.walls.shape == (1 + 4 + 4 + 2, 4)
    np.testing.assert_allclose(track.walls[4], [0, 300, 0, 0])  # the loop closes
    assert track.start == (50.0, 50.0, 0.0)


@pytest.mark.parametrize(
    "data, message",
    [
        ({k: v for k, v in SQUARE.items() if k != "centre"}, "missing centre"),
        (dict(SQUARE, loops=[]), "no walls"),
        (dict(SQUARE, colour="red"), "unknown key"),
        (dict(SQUARE, walls=[[1, 2, 3]]), "x1, y1, x2, y2"),
        (dict(SQUARE, centre=[1, float("inf")]), "non-finite"),
        (dict(SQUARE, start={"x": 0, "y": 100}), "on or inside"),
        (dict(SQUARE, start={"y": 100}), "missing"),
    ],
)
def test_bad_plain_maps_give_one_line_errors(tmp_path, data, message):
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match=message) as err:
        load_track(str(path))
    assert str(path) in str(err.value) and "\n" not in str(err.value)


def test_malformed_yaml_and_json(tmp_path):
    for name, text in (("a.yaml", "walls: [1, 2\n"), ("b.json", "{not json")):
        path = tmp_path / name
        path.write_text(text)
        with pytest.raises(ConfigError, match="malformed") as err:
            load_track(str(path))
        assert "\n" not in str(err.value)


def test_unknown_names_and_missing_files(tmp_path):
    with pytest.raises(ConfigError, match="not a built-in"):
        load_track("no_such_track")
    with pytest.raises(ConfigError, match="not found"):
        load_track(str(tmp_path / "missing.xml"))


def test_reference_map_loads_with_its_three_zero_length_walls_dropped(caplog):
    clear_track_cache()
    with caplog.at_level(logging.WARNING, logger="hebbrun"):
        track = load_track(str(REFERENCE_MAP))
    assert caplog.messages == [
        f"{REFERENCE_MAP}: dropped 3 zero-length wall(s) (indices [10, 16, 108])"]
    assert track.walls.shape == (107, 4)
    assert track.start == (1561.9331742243444, 505.79080279525812, 0.0)
    np.testing.assert_allclose(track.centre, [1619.212410501194, 1275.6414521459071])
    xmin, ymin, xmax, ymax = track.bounds
    # Thesis 2-2-1: about 4120 x 3074 units.
    assert xmax - xmin == pytest.approx(4120, abs=5) and ymax - ymin == pytest.approx(3074, abs=5)
