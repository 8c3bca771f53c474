"""Sensor degradation (MSc sec. 2-2-4):
rangefinder noise from the seed stream, dead rangefinders."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from hebbrun.core.config import ConfigError, validate_node
from hebbrun.core.rng import BatchRNG, uniform01_scalar
from hebbrun.engine.cli import CONFIG_DIR, run_config
from hebbrun.envs.car_track import (
    SENSOR_NOISE_STREAM,
    CarTrackConfig,
    CarTrackEnv,
    CarTrackSim,
    make_car_sim,
)
from hebbrun.envs.tracks import Track, load_track

KEYS = np.array([11, 22, 33], dtype=np.uint64)


def facing_a_wall() -> Track:
    """The car at (0, 0) heading east, 5 units before a long vertical wall: every move is
    blocked, so the car and its clean activations never change. A second wall 175 units
    above it: rangefinder 0 (pointing up) reads 0.5; rangefinder 10 (down) sees nothing."""
    walls = np.array([[5.0, -1000.0, 5.0, 1000.0], [-1000.0, -175.0, 1000.0, -175.0]])
    return Track("wall", walls, np.array([0.0, 2000.0]), (0.0, 0.0, 0.0), "test:wall")


def expected_noise(key, k: int, n: int, sd: float) -> np.ndarray:
    """sd * z for a car's k-th observation, by hand from the documented stream."""
    c1 = SENSOR_NOISE_STREAM + np.uint64(2 * k)
    z = [math.sqrt(-2.0 * math.log1p(-uniform01_scalar(np.uint64(key), c1, np.uint64(i))))
         * math.cos(2.0 * math.pi * uniform01_scalar(np.uint64(key), c1 + np.uint64(1),
                                                     np.uint64(i)))
         for i in range(n)]
    return sd * np.array(z)


def drive(sim: CarTrackSim, ticks: int, reset_at: int | None = None) -> list[np.ndarray]:
    """Fixed steering (so the path does not depend on the noise); the observations."""
    seen = [sim.activations.copy()]
    actions = np.linspace(0.3, 0.7, sim.batch_size)[:, None]
    for t in range(ticks):
        sim.step(actions)
        if t == reset_at:
            sim.reset(mask=np.arange(sim.batch_size) == 0)
        seen.append(sim.activations.copy())
    return seen


def test_defaults_change_nothing():
    track = load_track("cross")
    plain = drive(CarTrackSim(track, 3), 200)
    off = CarTrackSim(track, 3, keys=KEYS, sensor_noise=0.0, dead_sensors=[])
    assert not off.degraded
    np.testing.assert_array_equal(np.array(drive(off, 200)), np.array(plain))
    assert CarTrackConfig().sensor_noise == 0.0 and CarTrackConfig().dead_sensors == []


def test_noise_is_the_documented_stream_clipped_to_0_1():
    track = load_track("cross")
    clean = CarTrackSim(track, 3)
    noisy = CarTrackSim(track, 3, keys=KEYS, sensor_noise=0.2)
    seen_clean, seen_noisy = drive(clean, 30, reset_at=10), drive(noisy, 30, reset_at=10)
    np.testing.assert_array_equal(noisy.position, clean.position)  # same path
    # Car 0 was reset once more (one more observation); the others observed once per tick.
    assert noisy.observations.tolist() == [32, 31, 31]
    for t in (0, 5, 11, 12, 30):
        for b in range(3):
            # car 0's 11th step was overwritten by its reset: one more observation since
            k = t + 1 if b == 0 and t >= 11 else t
            want = np.clip(seen_clean[t][b] + expected_noise(KEYS[b], k, 11, 0.2), 0.0, 1.0)
            np.testing.assert_allclose(seen_noisy[t][b], want, rtol=0, atol=1e-15)
    values = np.array(seen_noisy)
    assert values.min() == 0.0 and values.max() <= 1.0 and (values == 0.0).any()


def test_a_cars_noise_does_not_depend_on_its_batch_mates_or_the_kernel():
    track = load_track("cross")
    alone = CarTrackSim(track, 1, keys=KEYS[1:2], sensor_noise=0.1)
    crowd = CarTrackSim(track, 20, parallel="true", sensor_noise=0.1,
                        keys=np.r_[np.uint64(7), KEYS[1], np.arange(18, dtype=np.uint64)])
    for _ in range(50):
        alone.step(np.full((1, 1), 0.55))
        crowd.step(np.full((20, 1), 0.55))
        crowd.reset(mask=np.arange(20) == 0)  # a batch-mate resets every tick
    np.testing.assert_array_equal(crowd.activations[1], alone.activations[0])
    assert crowd.observations[1] == alone.observations[0] == 51


def test_noise_has_the_configured_sd_and_clipping_biases_zero_readings_upwards():
    sim = CarTrackSim(facing_a_wall(), 1, keys=KEYS[:1], sensor_noise=0.01)
    clean = CarTrackSim(facing_a_wall(), 1).activations[0]
    samples = []
    for _ in range(4000):
        sim.step([0.5])
        samples.append(sim.activations[0].copy())
    samples = np.array(samples)
    assert sim.blocked[0] and clean[0] == pytest.approx(0.5) and clean[10] == 0.0
    # Rangefinder 0 reads 0.5 (far from the clipping): noise of mean 0 and SD 0.01.
    error = samples[:, 0] - clean[0]
    assert abs(error.mean()) < 4 * 0.01 / math.sqrt(error.size)
    assert error.std() == pytest.approx(0.01, rel=0.05)
    # Rangefinder 10 sees nothing (0): half the noisy readings clip to 0, and the mean is
    # biased upwards to 0.01 / sqrt(2 pi) (the documented cost of clipping).
    zero = samples[:, 10]
    assert (zero >= 0).all() and (zero == 0).mean() == pytest.approx(0.5, abs=0.03)
    assert zero.mean() == pytest.approx(0.01 / math.sqrt(2 * math.pi), rel=0.08)


def test_dead_sensors_read_zero_and_the_feeler_is_unaffected():
    track = load_track("cross")
    clean = CarTrackSim(track, 3)
    dead = CarTrackSim(track, 3, dead_sensors=[0, 5])
    noisy_dead = CarTrackSim(track, 3, keys=KEYS, sensor_noise=0.3, dead_sensors=[5])
    seen_clean, seen_dead = np.array(drive(clean, 100)), np.array(drive(dead, 100))
    seen_noisy = np.array(drive(noisy_dead, 100))
    assert (seen_dead[:, :, [0, 5]] == 0).all() and (seen_noisy[:, :, 5] == 0).all()
    np.testing.assert_array_equal(seen_dead[:, :, 1:5], seen_clean[:, :, 1:5])
    np.testing.assert_array_equal(seen_dead[:, :, 6:], seen_clean[:, :, 6:])
    assert (seen_clean[:, :, 5] > 0).any()
    for sim in (dead, noisy_dead):  # the modulation feeler is not a rangefinder
        np.testing.assert_array_equal(sim.feeler_wall, clean.feeler_wall)
        np.testing.assert_array_equal(sim.feeler_distance, clean.feeler_distance)


def test_bad_degradation_options_are_refused():
    def env(**values):
        node = validate_node("env", OmegaConf.create({"name": "car_track", **values}))
        CarTrackConfig.prepare(node, Path.cwd(), "env")
        return node

    with pytest.raises(ConfigError, match=r"^env.dead_sensors: index 11 is not a rangefinder "
                                          r"\(n_sensors=11: indices 0 .. 10\)$"):
        env(dead_sensors=[4, 11])
    with pytest.raises(ConfigError, match=r"^arms.x.env.dead_sensors: index 3 is not a"):
        CarTrackConfig.prepare(validate_node("env", OmegaConf.create(
            {"name": "car_track", "n_sensors": 3, "dead_sensors": [3]})), Path.cwd(),
            "arms.x.env")
    with pytest.raises(ConfigError, match=r"^env.dead_sensors: index 5 is listed twice$"):
        env(dead_sensors=[5, 5])
    with pytest.raises(ConfigError, match=r"^env.dead_sensors: must be >= 0"):
        env(dead_sensors=[-1])
    with pytest.raises(ConfigError, match=r"^env.sensor_noise: must be >= 0"):
        env(sensor_noise=-0.1)
    with pytest.raises(ConfigError, match="dead_sensors"):
        CarTrackSim(load_track("cross"), 1, dead_sensors=[20])
    with pytest.raises(ValueError, match="needs per-car seed keys"):
        CarTrackSim(load_track("cross"), 2, sensor_noise=0.1)
    assert env(dead_sensors=[0, 10], sensor_noise=0.3).dead_sensors == [0, 10]


def test_make_car_sim_passes_the_options_and_keys():
    node = validate_node("env", OmegaConf.create(
        {"name": "car_track", "sensor_noise": 0.05, "dead_sensors": [4, 6]}))
    rng = BatchRNG(KEYS)
    sim = make_car_sim(node, 3, keys=rng.keys)
    assert sim.sensor_noise == 0.05 and sim.dead_sensors.tolist() == [4, 6]
    np.testing.assert_array_equal(sim.keys, KEYS)
    assert rng.counter == 0  # the learners' stream is untouched


@pytest.mark.filterwarnings("ignore:.*symmetric and normalized space")
def test_gymnasium_env_noise_is_keyed_by_the_reset_seed():
    from gymnasium.utils.env_checker import check_env

    env = CarTrackEnv(track="raahn", sensor_noise=0.1, dead_sensors=[5])
    check_env(env, skip_render_check=True)
    first, _ = env.reset(seed=3)
    again, _ = env.reset(seed=3)
    other, _ = env.reset(seed=4)
    np.testing.assert_array_equal(first, again)
    assert not np.array_equal(first, other) and first[5] == 0.0


# ---------------------------------------------------------------- through the protocols


def run_csv(tmp_path: Path, overrides: list[str], name: str = "runs.csv") -> bytes:
    with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
        cfg = compose(config_name="config", overrides=[
            *overrides, f"runner.results_dir={tmp_path}", "runner.progress=false"])
    return (run_config(cfg) / name).read_bytes()


NOISY_LAPS = ["experiment=laps_original", "repeats=3", "protocol.ticks=150",
              "env.sensor_noise=0.1"]


def test_noisy_runs_are_deterministic_and_independent_of_batching(tmp_path):
    together = run_csv(tmp_path, NOISY_LAPS, "episodes.csv")
    assert run_csv(tmp_path, [*NOISY_LAPS, "runner.batch_size=1"], "episodes.csv") == together
    clean = run_csv(tmp_path, NOISY_LAPS[:-1], "episodes.csv")
    assert clean != together


def test_mean_reward_reads_the_observed_front_sensor(tmp_path):
    # Eq. 5-1 r = 1.3 (1 - y[5]) + 0.3 |speed| with the dead front rangefinder (y[5] = 0 as
    # observed) and controls=1 (speed stays (15, 12)): r = 1.3 + 0.3 * sqrt(369) every tick.
    episodes = pd.read_csv(pd.io.common.BytesIO(run_csv(
        tmp_path, ["experiment=laps_original", "repeats=2", "protocol.ticks=100",
                   "env.dead_sensors=[5]"], "episodes.csv")))
    assert episodes.mean_reward.tolist() == pytest.approx(
        [1.3 + 0.3 * math.hypot(15.0, 12.0)] * 4, abs=1e-12)
