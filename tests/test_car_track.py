"""The batched car simulation, its gymnasium views, and the reference-map acceptance checks."""

from __future__ import annotations

import math
from pathlib import Path

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from hypothesis import given, settings
from hypothesis import strategies as st
from omegaconf import OmegaConf

import hebbrun  # noqa: F401  (registers the gymnasium ids)
from hebbrun.core.config import ConfigError, validate_node
from hebbrun.envs import car_track
from hebbrun.envs.car_track import (
    CarTrackConfig,
    CarTrackEnv,
    CarTrackSim,
    CarTrackVectorEnv,
    kernels,
    make_car_sim,
)
from hebbrun.envs.geometry import feeler_wall_angle, point_segment_distance
from hebbrun.envs.tracks import Track, load_track

ROOT = Path(__file__).resolve().parents[1]
from conftest import REFERENCE_MAP  # noqa: E402  (the built-in raahn map file)


def open_field(walls=None, start=(0.0, 0.0, 0.0), centre=(0.0, 1000.0)) -> Track:
    """A track with one far-away wall (or given walls): free driving."""
    w = np.array(walls if walls is not None else [[1e5, -1e5, 1e5, 1e5]], dtype=np.float64)
    return Track("field", w, np.array(centre, float), start, "test:field")


def braitenberg(activations: np.ndarray, gain: float = 0.5) -> np.ndarray:
    """More activation on the left (sensors 0-4) -> steer right (u > 0.5).

    u = 0.5 + gain * (sum of left activations - sum of right activations); the env clips it
    to the action range [-0.1, 1.1] (at most 2.4 degrees of turn per tick).
    """
    left = activations[:, :5].sum(axis=1)
    right = activations[:, 6:].sum(axis=1)
    return (0.5 + gain * (left - right))[:, None]


def drive_braitenberg(track: Track, ticks: int = 10_000, batch: int = 1):
    sim = CarTrackSim(track, batch)
    for _ in range(ticks):
        sim.step(braitenberg(sim.activations))
    return sim


# ---------------------------------------------------------------- physics


def test_steering_changes_heading_by_4u_minus_2_and_clips_actions():
    sim = CarTrackSim(open_field(), 5)
    sim.step(np.array([[0.0], [0.5], [1.0], [1.1], [7.0]]))
    np.testing.assert_allclose(sim.heading, [358.0, 0.0, 2.0, 2.4, 2.4])


def test_constant_speed_move_uses_anisotropic_velocity():
    sim = CarTrackSim(open_field(start=(0.0, 0.0, 30.0)), 1)
    sim.step(np.array([[0.5]]))
    h = math.radians(30.0)
    np.testing.assert_allclose(sim.position[0], [15 * math.cos(h), 12 * math.sin(h)])
    np.testing.assert_allclose(sim.speed[0], [15.0, 12.0])
    assert sim.tick[0] == 1 and not sim.blocked[0]


def test_acceleration_control_and_speed_bounds():
    sim = CarTrackSim(open_field(), 3, controls=2)
    sim.step(np.array([[0.5, 0.0], [0.5, 1.0], [0.5, 0.5]]))
    np.testing.assert_allclose(sim.speed[:, 0], [14.92, 15.0, 15.0])
    np.testing.assert_allclose(sim.speed[:, 1], 0.8 * sim.speed[:, 0])
    for _ in range(200):
        sim.step(np.array([[0.5, -0.1], [0.5, 1.1], [0.5, 0.0]]))
    np.testing.assert_allclose(sim.speed, [[10.0, 8.0], [15.0, 12.0], [10.0, 8.0]])


def test_blocked_moves_and_crash_counting():
    # A vertical wall 10 units ahead: the 15-unit move touches it, so the car stays put.
    sim = CarTrackSim(open_field(walls=[[10, -5, 10, 5]]), 1)
    for _ in range(3):
        sim.step(np.array([[0.5]]))
        assert sim.blocked[0]
        np.testing.assert_allclose(sim.position[0], [0, 0])
    # One crash for the free -> blocked transition, not one per blocked tick.
    assert sim.crashes[0] == 1
    assert sim.tick[0] == 3
    # Turn right by 2 degrees a tick: the move (15 cos h, 12 sin h) passes the wall's end
    # (y = 5 at x = 10, i.e. 8 tan h > 5) from h = 34 degrees on; no new crash meanwhile.
    crashed_ticks = []
    for k in range(17):
        sim.step(np.array([[1.0]]))
        assert sim.blocked[0] == (k < 16)
    for _ in range(20):
        sim.step(np.array([[1.0]]))
        crashed_ticks.append(bool(sim.crashed[0]))
    assert not sim.blocked[0] and sim.position[0, 1] > 0
    assert sim.crashes[0] == 1 and not any(crashed_ticks)


def test_second_crash_after_freeing_is_counted():
    sim = CarTrackSim(open_field(walls=[[10, -50, 10, 50]]), 1)
    sim.step(np.array([[0.5]]))
    # Back away (heading 180 after 90 ticks of -2 degrees) and drive back into the wall.
    sim.reset(pose=np.array([-100.0, 0.0, 0.0]))
    flags = []
    for _ in range(10):
        sim.step(np.array([[0.5]]))
        flags.append(bool(sim.crashed[0]))
    assert sim.crashes[0] == 1 and flags.count(True) == 1
    assert sim.position[0, 0] < 10.0


def test_a_move_ending_exactly_on_a_wall_is_blocked():
    sim = CarTrackSim(open_field(walls=[[15, -5, 15, 5]]), 1)
    sim.step(np.array([[0.5]]))
    assert sim.blocked[0] and sim.crashes[0] == 1


def test_crash_resets_speed_only_with_acceleration_control():
    walls = [[10, -50, 10, 50]]
    two = CarTrackSim(open_field(walls=walls), 1, controls=2)
    two.step(np.array([[0.5, 1.0]]))
    np.testing.assert_allclose(two.speed[0], [10.0, 8.0])
    one = CarTrackSim(open_field(walls=walls), 1, controls=1)
    one.step(np.array([[0.5]]))
    np.testing.assert_allclose(one.speed[0], [15.0, 12.0])
    off = CarTrackSim(open_field(walls=walls), 1, controls=2, crash_resets_speed=False)
    off.step(np.array([[0.5, 0.5]]))
    np.testing.assert_allclose(off.speed[0], [15.0, 12.0])


def test_rangefinder_activations_hand_computed():
    # Vertical wall at x = 100 (from y=-500 to 500), car at the origin facing +x.
    # Sensor i looks at -90 + 18 i degrees; it reaches x=100 at d = 100 / cos(angle) when
    # that is <= 350, i.e. for |angle| <= 73.4 degrees: i = 1..9 (angle -72..72).
    sim = CarTrackSim(open_field(walls=[[100, -500, 100, 500]]), 1)
    angles = np.radians(-90 + 18 * np.arange(11))
    with np.errstate(divide="ignore"):
        d = np.where(np.cos(angles) > 1e-9, 100 / np.cos(angles), np.inf)
    expected = np.where(d <= 350, (350 - d) / 350, 0.0)
    np.testing.assert_allclose(sim.activations[0], expected, atol=1e-12)
    assert sim.activations[0, 5] == pytest.approx(250 / 350)
    assert sim.activations[0, 0] == 0.0 and sim.activations[0, 10] == 0.0


def test_feeler_reports_nearest_wall_distance_and_angle():
    # Two walls ahead: x = 300 (vertical, stored downwards) and x = 200 (at 45 degrees).
    walls = [[300, -500, 300, 500], [150, -50, 250, 50]]
    sim = CarTrackSim(open_field(walls=walls), 1)
    assert sim.feeler_wall[0] == 1
    assert sim.feeler_distance[0] == pytest.approx(200.0)
    assert sim.feeler_angle[0] == pytest.approx(45.0)
    # Same wall stored the other way round: the angle is measured to its direction.
    sim2 = CarTrackSim(open_field(walls=[[300, -500, 300, 500], [250, 50, 150, -50]]), 1)
    assert sim2.feeler_angle[0] == pytest.approx(135.0)
    # Beyond reach (400): nothing.
    far = CarTrackSim(open_field(walls=[[450, -500, 450, 500]]), 1)
    assert far.feeler_wall[0] == -1 and math.isnan(far.feeler_angle[0])
    assert far.feeler_distance[0] == 400.0
    # the angle to any wall from the current heading is geometry.feeler_wall_angle
    assert feeler_wall_angle(float(sim.heading[0]), sim.track.walls, 0) == pytest.approx(90.0)


def test_laps_accumulate_signed_angle_around_the_centre():
    # Steering u=1 turns 2 degrees per tick: 180 ticks close a loop (the anisotropic speed
    # stretches it, but sum(cos h) = sum(sin h) = 0 over a full turn, so it closes exactly).
    probe = CarTrackSim(open_field(), 1)
    path = []
    for _ in range(180):
        probe.step(np.array([[1.0]]))
        path.append(probe.position[0].copy())
    np.testing.assert_allclose(probe.position[0], [0, 0], atol=1e-9)
    centre = np.mean(path, axis=0)
    sim = CarTrackSim(open_field(centre=tuple(centre)), 1)
    for _ in range(360):
        sim.step(np.array([[1.0]]))
    assert sim.laps[0] == pytest.approx(2.0, abs=1e-9)
    assert sim.lap_angle[0] == pytest.approx(720.0, abs=1e-6)  # clockwise on screen = +
    # Going the other way round counts laps too (|total|), with a negative angle.
    left = CarTrackSim(open_field(centre=(centre[0], -centre[1])), 1)
    for _ in range(180):
        left.step(np.array([[0.0]]))
    assert left.laps[0] == pytest.approx(1.0, abs=1e-9) and left.lap_angle[0] < 0


def test_masked_reset_touches_only_the_masked_cars():
    track = load_track("cross")
    sim = CarTrackSim(track, 3)
    for _ in range(50):
        sim.step(braitenberg(sim.activations))
    before = sim.position.copy(), sim.laps.copy(), sim.tick.copy()
    sim.reset(mask=np.array([False, True, False]))
    np.testing.assert_array_equal(sim.position[[0, 2]], before[0][[0, 2]])
    np.testing.assert_array_equal(sim.position[1], track.start[:2])
    assert sim.tick.tolist() == [50, 0, 50] and sim.laps[1] == 0.0 and sim.laps[0] > 0
    pose = np.array([[0, 0, 0], [track.start[0] + 20, track.start[1], 90.0], [0, 0, 0]])
    sim.reset(mask=np.array([False, True, False]), pose=pose)
    assert sim.heading[1] == 90.0 and sim.position[1, 0] == track.start[0] + 20


def test_reset_pose_on_a_wall_is_rejected():
    sim = CarTrackSim(open_field(walls=[[10, -50, 10, 50]]), 1)
    with pytest.raises(ConfigError, match="on or inside wall 0"):
        sim.reset(pose=np.array([10.0, 0.0, 0.0]))


def test_cars_in_a_batch_are_independent_and_kernels_agree():
    # B=20 uses the parallel kernel; each car must match its own B=1 run bit for bit.
    track = load_track("cross")
    rng = np.random.default_rng(0)
    actions = rng.uniform(-0.1, 1.1, size=(120, 20, 1))
    batch = CarTrackSim(track, 20)
    assert batch._kernel is kernels.step_parallel
    for a in actions:
        batch.step(a)
    for b in (0, 7, 19):
        single = CarTrackSim(track, 1)
        for a in actions:
            single.step(a[b:b + 1])
        np.testing.assert_array_equal(single.position[0], batch.position[b])
        np.testing.assert_array_equal(single.activations[0], batch.activations[b])
        assert single.crashes[0] == batch.crashes[b]
    serial = CarTrackSim(track, 20, parallel=False)
    assert serial._kernel is kernels.step_serial
    for a in actions:
        serial.step(a)
    np.testing.assert_array_equal(serial.position, batch.position)
    np.testing.assert_array_equal(serial.laps, batch.laps)
    with pytest.raises(ConfigError, match="parallel"):
        CarTrackSim(track, 2, parallel="sometimes")


def test_bad_actions_and_physics_are_rejected():
    sim = CarTrackSim(open_field(), 2)
    with pytest.raises(ValueError, match="shape"):
        sim.step(np.zeros((3, 1)))
    with pytest.raises(ValueError, match="finite"):
        sim.step(np.array([[np.nan], [0.5]]))
    with pytest.raises(ConfigError, match="controls"):
        CarTrackSim(open_field(), 1, controls=3)
    with pytest.raises(ConfigError, match=r"^env.wheels: unknown key"):
        CarTrackSim(open_field(), 1, wheels=4)
    with pytest.raises(ConfigError, match=r"^env.min_speed: must be <= env.max_speed"):
        CarTrackSim(open_field(), 1, min_speed=16.0)
    with pytest.raises(ConfigError, match=r"^env.speed_y_ratio: must be > 0"):
        CarTrackSim(open_field(), 1, speed_y_ratio=0.0)


# ---------------------------------------------------------------- properties


@settings(max_examples=25, deadline=None)
@given(
    st.sampled_from(["cross", "clover", "oval"]),
    st.lists(st.floats(-0.1, 1.1), min_size=1, max_size=8),
    st.integers(0, 2**31 - 1),
)
def test_random_driving_invariants(name, pattern, seed):
    track = load_track(name)
    rng = np.random.default_rng(seed)
    sim = CarTrackSim(track, 4)
    walls = track.walls
    for k in range(150):
        base = pattern[k % len(pattern)]
        actions = np.clip(base + rng.normal(0, 0.3, size=(4, 1)), -0.1, 1.1)
        old = sim.position.copy()
        sim.step(actions)
        act = sim.activations
        assert ((act >= 0) & (act <= 1)).all()
        for b in range(4):
            moved = not np.array_equal(old[b], sim.position[b])
            assert moved != sim.blocked[b]
            if moved:
                # Never crosses (or touches) a wall: every wall keeps both endpoints of
                # the move strictly on one side, or lies off its line span.
                p, q = old[b], sim.position[b]
                d = walls[:, 2:] - walls[:, :2]
                s1 = d[:, 0] * (p[1] - walls[:, 1]) - d[:, 1] * (p[0] - walls[:, 0])
                s2 = d[:, 0] * (q[1] - walls[:, 1]) - d[:, 1] * (q[0] - walls[:, 0])
                r = q - p
                s3 = r[0] * (walls[:, 1] - p[1]) - r[1] * (walls[:, 0] - p[0])
                s4 = r[0] * (walls[:, 3] - p[1]) - r[1] * (walls[:, 2] - p[0])
                assert not ((s1 * s2 < 0) & (s3 * s4 < 0)).any()
            # A sensor never reports a wall farther than its length, and a reported wall
            # really is there: the point at distance d along the ray lies on a wall.
            for i in np.flatnonzero(act[b] > 0):
                d_i = 350.0 * (1.0 - act[b, i])
                assert d_i <= 350.0
                a = math.radians(sim.heading[b] - 90 + 18 * i)
                hit = sim.position[b] + d_i * np.array([math.cos(a), math.sin(a)])
                assert point_segment_distance(hit, walls).min() < 1e-6
        if sim.feeler_wall[0] >= 0:
            assert 0.0 <= sim.feeler_angle[0] <= 180.0 and sim.feeler_distance[0] < 400.0


# ---------------------------------------------------------------- config


def test_composed_env_config_is_the_schema_defaults_and_builds_a_sim():
    from hydra import compose, initialize_config_dir

    from hebbrun.engine.cli import CONFIG_DIR

    with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
        composed = compose("config", overrides=["env=car_track"]).env
    fields = set(CarTrackConfig.__dataclass_fields__)
    assert set(composed.keys()) == fields
    defaults = CarTrackConfig()
    for key in fields:
        assert composed[key] == getattr(defaults, key), key
    node = validate_node("env", composed)
    sim = make_car_sim(node, 4)
    assert sim.batch_size == 4 and sim.controls == 1 and sim.track.name == "cross"
    with pytest.raises(ConfigError, match="unknown key"):
        validate_node("env", OmegaConf.create({"name": "car_track", "wheels": 4}))


# ---------------------------------------------------------------- gymnasium views


# The action range [-0.1, 1.1] (agent output + noise) is the thesis's, not [-1, 1]: the
# checker's advice about normalised Box spaces does not apply.
@pytest.mark.filterwarnings("ignore:.*symmetric and normalized space")
@pytest.mark.parametrize("controls", [1, 2])
def test_gymnasium_make_passes_check_env_on_the_original_map(controls):
    # At the original map's start no wall is within the feeler's 400 units: info reports
    # feeler_angle -1 there (the sim's array keeps NaN), so infos compare equal.
    env = gymnasium.make("hebbrun/CarTrack-v0", track="raahn", controls=controls,
                         render_mode="rgb_array")
    check_env(env.unwrapped)
    obs, info = env.reset(seed=1)
    assert info["feeler_wall"] == -1 and info["feeler_angle"] == car_track.NO_WALL_ANGLE
    assert np.isnan(env.unwrapped.sim.feeler_angle[0])
    assert obs.shape == (11,) and env.action_space.shape == (controls,)
    for key in ("position", "heading", "speed", "laps", "crashes", "blocked", "tick"):
        assert key in info
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
    assert info["tick"] == 1 and not terminated and not truncated and reward >= 0
    env.close()


def test_env_reset_pose_option_and_truncation():
    env = CarTrackEnv(track="cross", max_ticks=5)
    start = env.track.start
    _, info = env.reset(options={"pose": (start[0] + 10, start[1], 45.0)})
    assert info["heading"] == 45.0 and info["position"][0] == pytest.approx(start[0] + 10)
    for _ in range(5):
        *_, truncated, info = env.step(np.array([0.5], dtype=np.float32))
    assert truncated and info["tick"] == 5


def test_env_rgb_array_render():
    env = CarTrackEnv(track="cross", render_mode="rgb_array")
    env.reset()
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert (frame < 255).any()


def test_make_vec_builds_the_native_vector_env():
    """``gymnasium.make_vec`` with the vector entry point builds CarTrackVectorEnv over one
    batched sim, autoreset declared in its metadata (gymnasium 1.x)."""
    venv = gymnasium.make_vec("hebbrun/CarTrack-v0", 3, vectorization_mode="vector_entry_point",
                              track="oval", max_ticks=4)
    assert isinstance(venv, CarTrackVectorEnv) and venv.num_envs == 3
    assert venv.metadata["autoreset_mode"] == gymnasium.vector.AutoresetMode.NEXT_STEP
    assert venv.sim.batch_size == 3 and venv.track.name == "oval"
    obs, _ = venv.reset(seed=0)
    assert obs.shape == (3, 11)
    import hebbrun.envs

    assert hebbrun.envs.CarTrackVectorEnv is CarTrackVectorEnv  # the public classes, lazily


def test_disabled_autoreset_waits_for_the_reset_mask():
    venv = CarTrackVectorEnv(2, track="cross", max_ticks=3, autoreset_mode="Disabled")
    venv.reset(seed=0)
    for _ in range(3):
        _, _, _, truncated, _ = venv.step(np.full((2, 1), 0.5))
    assert truncated.all()
    venv.step(np.full((2, 1), 0.5))  # no autoreset: the cars drive on
    assert (venv.sim.tick == 4).all()
    venv.reset(options={"reset_mask": np.array([True, False])})
    assert venv.sim.tick.tolist() == [0, 4]
    with pytest.raises(ValueError, match="autoreset_mode"):
        CarTrackVectorEnv(2, autoreset_mode="SameStep")


def test_the_declaration_names_what_protocols_need():
    """The car protocols read the declared tick simulation, signals and walls, not the
    env's name; the sim built by the declaration is the config's."""
    from hebbrun.core.declarations import TICK_SIM, env_declaration

    env = env_declaration(validate_node("env", OmegaConf.create(
        {"name": "car_track", "track": "oval", "controls": 2})))
    assert TICK_SIM in env.capabilities and env.make_vector_env is None
    assert {"speed", "heading", "feeler_wall"} <= env.signals and env.statics == {"walls"}
    assert env.label == "oval" and env.variant_keys == ("track",)
    sim = env.make_sim(3, np.arange(3, dtype=np.uint64))
    assert sim.batch_size == 3 and sim.controls == 2 and sim.track.name == "oval"
    np.testing.assert_array_equal(sim.walls, sim.track.walls)


def test_vector_env_matches_single_envs_and_autoresets():
    venv = CarTrackVectorEnv(3, track="cross", max_ticks=4)
    assert isinstance(venv, gymnasium.vector.VectorEnv)
    obs, infos = venv.reset(seed=0)
    assert obs.shape == (3, 11) and infos["laps"].shape == (3,)
    single = CarTrackEnv(track="cross", max_ticks=4)
    single.reset()
    actions = np.array([[0.2], [0.5], [0.9]], dtype=np.float32)
    for _ in range(4):
        obs, rewards, term, trunc, infos = venv.step(actions)
        s_obs, s_rew, *_ = single.step(actions[0])
        np.testing.assert_array_equal(obs[0], s_obs)
        assert rewards[0] == pytest.approx(s_rew)
    assert trunc.all() and not term.any()
    # NEXT_STEP autoreset: the following step returns first observations, reward 0.
    obs, rewards, term, trunc, infos = venv.step(actions)
    assert (infos["tick"] == 0).all() and (rewards == 0).all() and not trunc.any()
    obs, rewards, term, trunc, infos = venv.step(actions)
    assert (infos["tick"] == 1).all()


# ---------------------------------------------------------------- acceptance on the maps


def test_reference_map_start_activations_hand_computed():
    """Activations of the car at the RAAHN map's start pose, derived from the XML by hand.

    Start S = (1561.9331742243444, 505.79080279525812), heading 0 (east, y down).
    Sensor i points at a_i = -90 + 18 i degrees: i = 0..4 look up-ish, 5 ahead, 6..10 down.

    Bottom wall (XML entity 1): from (1301.3842482100238, 675.13128038897889) with
    RelX = 769.83293556080639, RelY = 1.44e-11 -> horizontal at y_b = 675.13128038897889
    for x in [1301.38, 2071.22]. A downward ray reaches it at d = (y_b - S_y) / sin(a) =
    169.34047759372077 / sin(a): i=10 (90 deg) d = 169.3405, i=9 (72) 178.0551, i=8 (54)
    209.3163, i=7 (36) 288.0992 (x = S_x + d cos a = 1795.0, inside the wall), i=6 (18)
    d = 548.0 > 350 -> 0 (and the next wall, entity 2, starts at x = 2071.2, beyond reach).

    Top wall (XML entity 57): A = (1397.8854415274473, 462.13495863941552) to
    A + (535.21718377084085, -7.5740259740153988), slope m = RelY/RelX = -0.0141513...
    A ray S + d (cos a, sin a) meets the line y = A_y + m (x - A_x) at
    d = (A_y + m (S_x - A_x) - S_y) / (sin a - m cos a): i=0 (-90) d = 45.9773,
    i=1 (-72) 48.5667, i=2 (-54) 57.4215, i=3 (-36) 79.7751, i=4 (-18) 155.5610
    (x = 1709.9, inside [1397.9, 1933.1]).

    Straight ahead (i=5): the ray ends at x = 1911.9, y = 505.8; the nearest wall ahead
    (entity 58, from (1933.10, 454.56)) starts at x = 1933.1 -> nothing, activation 0.
    Activation = (350 - d) / 350.
    """
    track = load_track(str(REFERENCE_MAP))
    sx, sy = 1561.9331742243444, 505.79080279525812
    ax, ay = 1397.8854415274473, 462.13495863941552
    m = -7.5740259740153988 / 535.21718377084085
    y_bottom = 675.13128038897889
    expected = np.zeros(11)
    for i in range(11):
        a = math.radians(-90 + 18 * i)
        if i < 5:
            d = (ay + m * (sx - ax) - sy) / (math.sin(a) - m * math.cos(a))
        elif i == 5:
            d = 350.0
        else:
            d = min((y_bottom - sy) / math.sin(a), 350.0)
        expected[i] = (350.0 - d) / 350.0
    sim = CarTrackSim(track, 1)
    np.testing.assert_allclose(sim.activations[0], expected, atol=1e-9)
    # The same numbers, written out (rounded to 1e-9):
    np.testing.assert_allclose(
        sim.activations[0],
        [0.868636186, 0.861237878, 0.835938593, 0.772071018, 0.555540088, 0.0, 0.0,
         0.176859348, 0.401953310, 0.491271099, 0.516170064],
        atol=1e-9,
    )
    assert sim.feeler_wall[0] == -1  # nothing within 400 straight ahead


def test_braitenberg_rule_laps_the_reference_map_without_crashing():
    # Measured: 9.6996 laps, 0 crashes in 10,000 ticks (gain 0.5); the thesis's trained
    # agents reach 9.8-9.9 laps, and "a good agent" 0.9-1.0 laps per 1,000 ticks.
    track = load_track(str(REFERENCE_MAP))
    sim = drive_braitenberg(track)
    assert sim.crashes[0] == 0
    assert sim.laps[0] == pytest.approx(9.6996, abs=2e-3)


@pytest.mark.parametrize(
    "name, gain, laps, crashes",
    # Measured over 10,000 ticks. cross resembles the reference map (9.6996 laps with gain
    # 0.5, 9.8795 with gain 1.0) in geometry and lap rate; clover defeats the gentle rule but a
    # stronger one drives it cleanly (so it is hard, not impossible).
    [
        ("cross", 0.5, 9.6020, 0),
        ("cross", 1.0, 9.7484, 0),
        ("oval", 0.5, 16.2580, 0),
        ("clover", 0.5, 9.8797, 22),
        ("clover", 1.0, 10.1813, 0),
    ],
)
def test_braitenberg_rule_on_builtin_tracks(name, gain, laps, crashes):
    track = load_track(name)
    sim = CarTrackSim(track, 1)
    for _ in range(10_000):
        sim.step(braitenberg(sim.activations, gain))
    assert sim.crashes[0] == crashes
    assert sim.laps[0] == pytest.approx(laps, abs=2e-3)
