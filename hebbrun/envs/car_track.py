"""The RAAHN car track: a batched simulation core and its gymnasium views.

A point car drives laps on a 2-D track of wall segments (units, y grows downwards, headings
in degrees, so a positive turn is clockwise on screen = to the right). The physics is that
of the RAAHN simulation as re-implemented in the MSc thesis appendix (``Car.py``,
``rangefinder.py``, ``lines.py``, ``CarEnv.step``, ``Performance.normlaps``).

## Action space

``Box(-0.1, 1.1, (controls,))``: an agent output in [0, 1] plus its output noise.

| index | control | effect per tick |
|-------|---------|-----------------|
| 0 | steering u_theta | heading += 2*max_turn*u_theta - max_turn (= 4u - 2 degrees) |
| 1 | acceleration u_speed (controls=2) | speed_x += 2*acc*u_speed - acc (= 0.16u - 0.08) |

Actions outside [-0.1, 1.1] are clipped. With ``controls=1`` u_speed is 0.5 (no change), so
the speed stays at its maximum (15, 12).

## Observation space

``Box(0, 1, (11,), float64)``: rangefinder activations *after* the move of this tick.

| index | sensor direction (relative to heading) |
|-------|----------------------------------------|
| 0 | -90 degrees (left, perpendicular) |
| i | -90 + 18*i degrees |
| 5 | 0 (straight ahead) |
| 10 | +90 degrees (right) |

Activation of a sensor = (350 - d) / 350 for the nearest wall hit at distance d along its
ray of length 350, 0 when none is hit.

Sensor degradation (issue 14; off by default, usable with every protocol):
``sensor_noise`` adds Gaussian noise of that SD to every activation, drawn from the car's
seed stream, and clips the result to [0, 1] (the observation space, and an activation is a
distance fraction; near 0 the clipping biases the mean upwards, by 0.4 SD with no wall in
range); ``dead_sensors`` lists rangefinders that always read 0. The observation (what the
agents learn from, and what the particular reward eq. 5-1 reads at index 5) is the degraded
one. The modulation feeler is not a rangefinder: it is never degraded.

## Info

| key | meaning |
|-----|---------|
| position, heading, speed | pose (x, y), degrees, (speed_x, speed_y) after this tick |
| laps, crashes, tick | progress of the episode |
| crashed, blocked | a crash happened this tick / the car did not move |
| feeler_wall | index of the wall the feeler sees, -1 when none within 400 |
| feeler_angle | beta in [0, 180] of that wall; -1 when none (``NO_WALL_ANGLE``) |
| feeler_distance | distance to that wall; 400 (the feeler length) when none |

## Physics of one tick (order as in ``CarEnv.step`` + ``Car.update``)

1. heading += 4*u_theta - 2; speed_x += 0.16*u_speed - 0.08, clipped to [10, 15];
   speed = (speed_x, 0.8*speed_x) (so speed_y is in [8, 12]).
2. velocity = (cos(h)*speed_x, sin(h)*speed_y). If the segment position -> position+velocity
   touches any wall (endpoints included) the car does not move ("blocked"). A crash is
   counted on each free -> blocked transition. With ``controls=2`` a crash also sets speed_x
   to its minimum (DESIGN.md; see the discrepancy note below).
3. Sensors at the new pose; the modulation feeler (a ray of length 400 along the heading)
   records the nearest wall it hits strictly closer than 400, its distance, and beta in
   [0, 180] = arccos of the normalised dot product of the feeler direction and the wall's
   direction (start -> end as stored).
4. Laps: the change of atan2 angle of the car around the track centre (a jump of more than
   90 degrees is a wrap: 360 - |diff| with the opposite sign) is accumulated; laps =
   |total| / 360.

## Reward (gymnasium views only)

The increase of ``laps`` this tick (lap progress; 1.0 = one lap). The thesis's own agents
use their own modulation signals and ignore it. Episodes never terminate (crashes are
counted, not fatal) unless ``terminate_on_crash``; they are truncated after ``max_ticks``.

## Discrepancies between thesis text, thesis code and DESIGN.md (we follow DESIGN/code)

- Eq. 4-1 writes speed_y = 4/3 * s_x and the text an increment of 1.16*u_a - 0.08; the code
  (and DESIGN) use speed_y = (12/15) * speed_x = 0.8 * speed_x and 0.16*u_a - 0.08.
- Thesis 2-2-1 says an output of 1 turns by -2 degrees "to the right"; the code adds
  +4u - 2, i.e. +2 degrees for u = 1, which in y-down coordinates is clockwise = right.
- Crash speed reset: the code (``Car.update``) sets the reported ``speed`` tuple to its
  minimum on *every* blocked tick but leaves ``speed_x`` (which drives the next tick)
  untouched, so it only affects the reward of that tick. DESIGN.md says a crash sets
  speed_x to its minimum, which we implement (``crash_resets_speed``, controls=2 only).
- Intersection uses the parametric form instead of slopes (see
  :mod:`hebbrun.envs.geometry`); collinear overlaps count as hits in both.
- The heading is kept in [0, 360) (the code lets it grow unbounded; cos/sin agree).
- ``CarEnv.reset`` in the code re-creates the car but neither clears the lap counter nor
  re-binds ``Performance`` to the new car (laps stop counting after a reset there); our
  ``reset`` clears laps, crashes and ticks of the reset cars, and protocols that want
  totals across episodes add them up themselves.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numba
import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from hebbrun.core.config import ConfigError, bounded, register_schema
from hebbrun.core.declarations import EnvDeclaration, config_value, register_env_declaration
from hebbrun.core.rng import box_muller_kernel, uniform01_scalar
from hebbrun.envs.geometry import feeler_wall_angle, segment_hit_t
from hebbrun.envs.tracks import (
    BUILTIN_TRACKS,
    Track,
    check_pose_clear,
    load_track,
    load_track_file,
)

ACTION_LOW = -0.1
ACTION_HIGH = 1.1
#: ``info["feeler_angle"]`` while no wall is within the feeler's length
NO_WALL_ANGLE = -1.0

# From this batch size on the prange kernel (both cores) beats the serial one (a parallel
# launch costs a few microseconds); measured with benchmarks/bench_env.py.
PARALLEL_MIN_BATCH = 16

# Threading layer preference for the prange kernel. numba picks OpenMP when available, and
# libgomp's spinning threads collapse when the cores are shared: on the 2-core dev machine
# under load, B=200 ran at 25-40k car-ticks/s with "omp" against ~1M with "workqueue" (and
# ~1M serial). Only a preference: an explicit NUMBA_THREADING_LAYER wins, and it has no
# effect if a parallel kernel was already launched in this process.
if "NUMBA_THREADING_LAYER" not in os.environ and numba.config.THREADING_LAYER == "default":
    numba.config.THREADING_LAYER = "workqueue"


@register_schema("env", "car_track")
@dataclass
class CarTrackConfig:
    """Config schema of ``conf/env/car_track.yaml`` (defaults = thesis/RAAHN simulation)."""

    name: str = "car_track"
    #: Built-in track (raahn = the original RAAHN map, cross, oval, clover) or a path to a
    #: RAAHN .xml or plain .yaml/.json map
    #: (relative paths resolve against the directory hebbrun was started in)
    track: str = "cross"
    #: 1 = steering only (speed stays at its maximum); 2 = steering + acceleration
    controls: int = bounded(1, min=1, max=2)
    #: Gymnasium views only: truncate an episode after this many ticks (0 = never)
    max_ticks: int = bounded(10000, min=0)
    #: Gymnasium views only: end the episode at the first crash
    terminate_on_crash: bool = False
    #: Number of rangefinders
    n_sensors: int = bounded(11, min=1)
    #: Rangefinder length (activation = (length - distance) / length)
    sensor_length: float = bounded(350.0, above=0.0)
    #: Direction of rangefinder 0 relative to the heading (-90 = left)
    sensor_offset: float = -90.0
    #: Angle between neighbouring rangefinders
    sensor_spacing: float = 18.0
    #: Additive Gaussian noise on every rangefinder activation: SD in activation units (0 =
    #: off). Drawn per car and observation from the seed's own stream; the noisy activation
    #: is clipped to [0, 1]. The agent observes (and the particular reward eq. 5-1 uses) the
    #: degraded activations; the modulation feeler is not a rangefinder and stays exact.
    sensor_noise: float = bounded(0.0, min=0.0)
    #: Dead rangefinders: indices (0 .. n_sensors-1) that always read 0, noise or not
    dead_sensors: list[int] = bounded(default_factory=list, min=0)
    #: Length of the modulation feeler (ray along the heading)
    feeler_length: float = bounded(400.0, above=0.0)
    #: Largest heading change per tick: heading += 2*max_turn*u - max_turn
    max_turn: float = 2.0
    #: Largest speed_x change per tick: speed_x += 2*acceleration*u - acceleration
    acceleration: float = 0.08
    #: Bounds of speed_x (speed_y = speed_y_ratio * speed_x)
    min_speed: float = bounded(10.0, min=0.0)
    max_speed: float = bounded(15.0, above=0.0)
    speed_y_ratio: float = 0.8
    #: controls=2: a crash sets speed_x to min_speed
    crash_resets_speed: bool = True
    #: Batched simulation on both cores: auto (from 16 cars on), true, or false (one core; use
    #: it when worker processes already occupy the cores)
    parallel: str = "auto"

    @staticmethod
    def prepare(node: Any, cwd: Any, where: str) -> dict[str, dict[str, str]]:
        """Load and check the track before anything runs (hebbrun.core.config.prepare_inputs):
        a relative path becomes absolute (against ``cwd``); the loaded track is cached by
        content, so the run uses this very object. Also checks ``dead_sensors`` against
        ``n_sensors``. Returns the track file's record (resolved path and sha256 of its
        content) under ``<where>.track``."""
        spec = str(node.track)
        _track, path, digest = load_track_file(spec, Path(cwd))  # ConfigError when broken
        if spec not in BUILTIN_TRACKS:
            node.track = str(path)
        check_dead_sensors(node.dead_sensors, int(node.n_sensors), f"{where}.dead_sensors")
        return {f"{where}.track": {"spec": spec, "path": str(path), "sha256": digest}}


PHYSICS_KEYS = (
    "n_sensors", "sensor_length", "sensor_offset", "sensor_spacing", "feeler_length",
    "max_turn", "acceleration", "min_speed", "max_speed", "speed_y_ratio", "crash_resets_speed",
)
#: Sensor degradation options (off by default), passed to the sim like the physics keys.
DEGRADATION_KEYS = ("sensor_noise", "dead_sensors")
SIM_KEYS = PHYSICS_KEYS + DEGRADATION_KEYS

#: Counter region of the sensor noise draws: counter 2**62 + 2k (and + 1) for a car's k-th
#: observation, with the car's seed key. The learners' lockstep counters start at 0 and
#: their per-episode draws live at 2**63 + ... (hebbrun.agents.networks.event_counter), so
#: the noise never reuses a number the learners draw, and depends only on the car's own
#: history (seed key, how many observations it has made).
SENSOR_NOISE_STREAM = np.uint64(1 << 62)


@register_env_declaration("car_track")
def car_track_declaration(cfg: Any) -> EnvDeclaration:
    """What the car track offers a learner: the rangefinders (``n_sensors``), ``controls``
    continuous controls in [0, 1] (clipped to [ACTION_LOW, ACTION_HIGH]); per-tick signals
    speed, heading and the modulation feeler's wall; the walls as static data; particular
    rewards eq. 5-1 (first: ``auto``) and eq. 3-5. The car protocols decide episode ends
    themselves and pass their own per-step reward to learners that read one."""
    return EnvDeclaration(name=str(config_value(cfg, "name", "car_track")),
                   observation_dim=int(config_value(cfg, "n_sensors", 11)), action="continuous",
                   action_dim=int(config_value(cfg, "controls", 1)),
                   signals=frozenset({"speed", "heading", "feeler_wall"}),
                   statics=frozenset({"walls"}), rewards=("distance_speed", "front_distance"),
                   episode_reward=True, action_bounds=(ACTION_LOW, ACTION_HIGH))


def check_dead_sensors(dead: Any, n_sensors: int, where: str = "env.dead_sensors") -> list[int]:
    """The dead rangefinder indices as a list; ConfigError for an index outside
    0 .. n_sensors-1 or one listed twice."""
    indices = [int(i) for i in (dead or [])]
    for i in indices:
        if not 0 <= i < n_sensors:
            raise ConfigError(f"{where}: index {i} is not a rangefinder "
                              f"(n_sensors={n_sensors}: indices 0 .. {n_sensors - 1})")
    if len(set(indices)) != len(indices):
        twice = sorted({i for i in indices if indices.count(i) > 1})
        raise ConfigError(f"{where}: index {twice[0]} is listed twice")
    return indices
_DEFAULTS = CarTrackConfig()

# Layout of the float64 parameter vector handed to the kernels.
_P_TURN, _P_ACC, _P_VMIN, _P_VMAX, _P_YRATIO, _P_SLEN, _P_SOFF, _P_SSPACE, _P_FLEN, _P_RESET = (
    range(10)
)


# --------------------------------------------------------------------------- kernels


@numba.njit(cache=True)
def _sense_car(b, walls, p, position, heading, activations, feeler_wall, feeler_angle,
               feeler_distance):
    """Rangefinders and feeler of car b at its current pose (writes the output rows)."""
    n_sensors = activations.shape[1]
    x = position[b, 0]
    y = position[b, 1]
    h = heading[b]
    slen = p[_P_SLEN]
    flen = p[_P_FLEN]
    reach = max(slen, flen)
    # Ray directions (unit vectors scaled by the ray length).
    dirs = np.empty((n_sensors + 1, 2))
    for i in range(n_sensors):
        a = math.radians(h + p[_P_SOFF] + p[_P_SSPACE] * i)
        dirs[i, 0] = math.cos(a) * slen
        dirs[i, 1] = math.sin(a) * slen
    a = math.radians(h)
    dirs[n_sensors, 0] = math.cos(a) * flen
    dirs[n_sensors, 1] = math.sin(a) * flen
    best = np.full(n_sensors + 1, np.inf)
    best_wall = -1
    for w in range(walls.shape[0]):
        wx1 = walls[w, 0]
        wy1 = walls[w, 1]
        wx2 = walls[w, 2]
        wy2 = walls[w, 3]
        # Cull: walls whose box misses the square of half-side ``reach`` around the car
        # cannot be hit by any ray (most walls, on a ring track).
        if min(wx1, wx2) > x + reach or max(wx1, wx2) < x - reach:
            continue
        if min(wy1, wy2) > y + reach or max(wy1, wy2) < y - reach:
            continue
        for i in range(n_sensors + 1):
            t = segment_hit_t(x, y, dirs[i, 0], dirs[i, 1], wx1, wy1, wx2, wy2)
            if t < best[i]:
                best[i] = t
                if i == n_sensors:
                    best_wall = w
    for i in range(n_sensors):
        d = min(best[i] * slen, slen)
        activations[b, i] = (slen - d) / slen
    fd = best[n_sensors] * flen
    # The feeler keeps a wall only when strictly closer than its length (as the original).
    if best_wall >= 0 and fd < flen:
        feeler_wall[b] = best_wall
        feeler_distance[b] = fd
        feeler_angle[b] = feeler_wall_angle(h, walls, best_wall)
    else:
        feeler_wall[b] = -1
        feeler_distance[b] = flen
        feeler_angle[b] = np.nan


@numba.njit(cache=True)
def _step_car(b, walls, centre, actions, p, position, heading, speed, lap_angle, laps,
              crashes, crashed, blocked, tick, activations, feeler_wall, feeler_angle,
              feeler_distance):
    """One tick of car b (see the module docstring for the order of operations)."""
    turn = p[_P_TURN]
    acc = p[_P_ACC]
    u_theta = min(max(actions[b, 0], -0.1), 1.1)
    u_speed = 0.5
    if actions.shape[1] > 1:
        u_speed = min(max(actions[b, 1], -0.1), 1.1)
    h = heading[b] + 2.0 * turn * u_theta - turn
    h = h % 360.0
    heading[b] = h
    sx = speed[b, 0] + 2.0 * acc * u_speed - acc
    sx = min(max(sx, p[_P_VMIN]), p[_P_VMAX])
    sy = p[_P_YRATIO] * sx
    rad = math.radians(h)
    vx = math.cos(rad) * sx
    vy = math.sin(rad) * sy
    x0 = position[b, 0]
    y0 = position[b, 1]
    x1 = x0 + vx
    y1 = y0 + vy
    hit = False
    for w in range(walls.shape[0]):
        wx1 = walls[w, 0]
        wy1 = walls[w, 1]
        wx2 = walls[w, 2]
        wy2 = walls[w, 3]
        if min(wx1, wx2) > max(x0, x1) or max(wx1, wx2) < min(x0, x1):
            continue
        if min(wy1, wy2) > max(y0, y1) or max(wy1, wy2) < min(y0, y1):
            continue
        if segment_hit_t(x0, y0, vx, vy, wx1, wy1, wx2, wy2) <= 1.0:
            hit = True
            break
    crash = hit and not blocked[b]
    crashed[b] = crash
    blocked[b] = hit
    if crash:
        crashes[b] += 1
        if p[_P_RESET] > 0.0:
            sx = p[_P_VMIN]
            sy = p[_P_YRATIO] * sx
    speed[b, 0] = sx
    speed[b, 1] = sy
    if not hit:
        position[b, 0] = x1
        position[b, 1] = y1
        # Lap progress (Performance.normlaps): signed angle change around the centre.
        a_last = math.atan2(y0 - centre[1], x0 - centre[0])
        a_cur = math.atan2(y1 - centre[1], x1 - centre[0])
        diff = math.degrees(a_cur - a_last)
        if abs(diff) > 90.0:
            change = 360.0 - abs(diff)
            diff = change if diff < 0.0 else -change
        lap_angle[b] += diff
        laps[b] = abs(lap_angle[b]) / 360.0
    tick[b] += 1
    _sense_car(b, walls, p, position, heading, activations, feeler_wall, feeler_angle,
               feeler_distance)


@numba.njit(cache=True)
def _step_serial(walls, centre, actions, p, position, heading, speed, lap_angle, laps,
                 crashes, crashed, blocked, tick, activations, feeler_wall, feeler_angle,
                 feeler_distance):
    for b in range(position.shape[0]):
        _step_car(b, walls, centre, actions, p, position, heading, speed, lap_angle, laps,
                  crashes, crashed, blocked, tick, activations, feeler_wall, feeler_angle,
                  feeler_distance)


@numba.njit(cache=True, parallel=True)
def _step_parallel(walls, centre, actions, p, position, heading, speed, lap_angle, laps,
                   crashes, crashed, blocked, tick, activations, feeler_wall, feeler_angle,
                   feeler_distance):
    for b in numba.prange(position.shape[0]):
        _step_car(b, walls, centre, actions, p, position, heading, speed, lap_angle, laps,
                  crashes, crashed, blocked, tick, activations, feeler_wall, feeler_angle,
                  feeler_distance)


@numba.njit(cache=True)
def _sense_masked(mask, walls, p, position, heading, activations, feeler_wall, feeler_angle,
                  feeler_distance):
    for b in range(position.shape[0]):
        if mask[b]:
            _sense_car(b, walls, p, position, heading, activations, feeler_wall,
                       feeler_angle, feeler_distance)


@numba.njit(cache=True)
def _degrade_sensors(mask, activations, keys, observations, noise_sd, dead):
    """Noise and dead rangefinders on the fresh activations of the masked cars (in place).

    Noise: a_i + noise_sd * z, z = sqrt(-2 ln(1 - u1)) cos(2 pi u2) (Box-Muller, as
    BatchRNG.normal) with u1, u2 element i of counters 2**62 + 2k and 2**62 + 2k + 1 of the
    car's key (k = its observation count), clipped to [0, 1]; then dead sensors read 0.
    """
    n_sensors = activations.shape[1]
    for b in range(activations.shape[0]):
        if not mask[b]:
            continue
        if noise_sd > 0.0:
            c1 = SENSOR_NOISE_STREAM + np.uint64(2) * observations[b]
            c2 = c1 + np.uint64(1)
            for i in range(n_sensors):
                u1 = uniform01_scalar(keys[b], c1, np.uint64(i))
                u2 = uniform01_scalar(keys[b], c2, np.uint64(i))
                z = box_muller_kernel(u1, u2)
                activations[b, i] = min(max(activations[b, i] + noise_sd * z, 0.0), 1.0)
        for i in dead:
            activations[b, i] = 0.0
        observations[b] += np.uint64(1)


# --------------------------------------------------------------------------- batched core


@numba.njit(cache=True)
def _wall_angles(heading, walls, wall_index):
    """beta of each car's feeler with wall ``wall_index[b]`` (NaN for -1)."""
    out = np.empty(heading.shape[0])
    for b in range(heading.shape[0]):
        w = wall_index[b]
        out[b] = feeler_wall_angle(heading[b], walls, w) if w >= 0 else np.nan
    return out


class CarTrackSim:
    """B independent cars on one track, advanced in lockstep by numba kernels.

    Args:
        track: the map.
        batch_size: number of cars B.
        controls: 1 (steering) or 2 (steering + acceleration).
        parallel: "auto" (both cores from ``PARALLEL_MIN_BATCH`` cars on), True/"true"
            (prange kernel), False/"false" (one core; use it when worker processes already
            occupy the cores).
        keys: (B,) uint64 per-car seed keys (``BatchRNG.keys``) for the sensor noise;
            needed only when ``sensor_noise > 0`` (see :meth:`seed_sensors`).
        **physics: overrides of :class:`CarTrackConfig` physics fields (``n_sensors``,
            ``sensor_length``, ``sensor_offset``, ``sensor_spacing``, ``feeler_length``,
            ``max_turn``, ``acceleration``, ``min_speed``, ``max_speed``, ``speed_y_ratio``,
            ``crash_resets_speed``) and the degradation options ``sensor_noise`` and
            ``dead_sensors``.

    Sensor degradation (off by default; then nothing below runs): after the rangefinders
    are cast, each car's activations get Gaussian noise (``sensor_noise``, clipped to
    [0, 1]) and the ``dead_sensors`` read 0. ``activations`` holds the degraded values,
    which is what agents observe. Noise numbers depend only on the car's key and its
    observation count (``observations``), not on its batch-mates.

    State attributes (leading batch axis B, updated in place): ``position`` (B,2),
    ``heading`` (B,) degrees, ``speed`` (B,2) (speed_x, speed_y), ``laps`` (B,),
    ``crashes`` (B,) int, ``crashed`` (B,) bool (a crash happened this tick), ``blocked``
    (B,) bool, ``tick`` (B,) int, ``activations`` (B, n_sensors), ``feeler_wall`` (B,)
    int (-1 = none), ``feeler_angle`` (B,) degrees (NaN when none), ``feeler_distance``
    (B,) (= feeler_length when none), ``lap_angle`` (B,) signed accumulated degrees,
    ``observations`` (B,) uint64 (sensor readings made, for the noise stream).
    """

    def __init__(self, track: Track, batch_size: int, controls: int = 1,
                 parallel: bool | str = "auto", keys: np.ndarray | None = None,
                 **physics: Any):
        unknown = sorted(set(physics) - set(SIM_KEYS))
        if unknown:
            raise ConfigError(f"env: unknown physics key(s) {unknown} (accepts: {SIM_KEYS})")
        if controls not in (1, 2):
            raise ConfigError(f"env.controls: must be 1 or 2, got {controls}")
        if int(batch_size) < 1:
            raise ValueError(f"batch_size must be >= 1, got {batch_size}")
        cfg = {k: getattr(_DEFAULTS, k) for k in SIM_KEYS}
        cfg.update(physics)
        for key in ("sensor_length", "feeler_length", "min_speed", "speed_y_ratio"):
            if not float(cfg[key]) > 0:
                raise ConfigError(f"env.{key}: must be > 0, got {cfg[key]}")
        if not float(cfg["min_speed"]) <= float(cfg["max_speed"]):
            raise ConfigError("env.min_speed: must be <= env.max_speed")
        if int(cfg["n_sensors"]) < 1:
            raise ConfigError(f"env.n_sensors: must be >= 1, got {cfg['n_sensors']}")
        noise = float(cfg["sensor_noise"])
        if not (math.isfinite(noise) and noise >= 0.0):
            raise ConfigError(f"env.sensor_noise: must be >= 0, got {cfg['sensor_noise']}")
        dead = check_dead_sensors(cfg["dead_sensors"], int(cfg["n_sensors"]))
        cfg["dead_sensors"] = dead
        self.track = track
        self.batch_size = int(batch_size)
        self.controls = int(controls)
        self.physics = cfg
        self.n_sensors = int(cfg["n_sensors"])
        # Only the acceleration control resets speed on a crash (controls=1 keeps max speed).
        reset_speed = bool(cfg["crash_resets_speed"]) and self.controls == 2
        self._params = np.array(
            [cfg["max_turn"], cfg["acceleration"], cfg["min_speed"], cfg["max_speed"],
             cfg["speed_y_ratio"], cfg["sensor_length"], cfg["sensor_offset"],
             cfg["sensor_spacing"], cfg["feeler_length"], 1.0 if reset_speed else 0.0],
            dtype=np.float64,
        )
        # Own (writable) copies: the track's arrays are read-only and shared via the cache.
        self._walls = np.array(track.walls, dtype=np.float64, order="C")
        self._centre = np.array(track.centre, dtype=np.float64, order="C")
        mode = str(parallel).lower()
        if mode not in ("auto", "true", "false"):
            raise ConfigError(f"env.parallel: must be auto, true or false, got {parallel!r}")
        use_parallel = mode == "true" or (
            mode == "auto" and self.batch_size >= PARALLEL_MIN_BATCH
            and numba.config.NUMBA_NUM_THREADS > 1
        )
        self._kernel = _step_parallel if use_parallel else _step_serial
        B = self.batch_size
        self.position = np.zeros((B, 2))
        self.heading = np.zeros(B)
        self.speed = np.zeros((B, 2))
        self.lap_angle = np.zeros(B)
        self.laps = np.zeros(B)
        self.crashes = np.zeros(B, dtype=np.int64)
        self.crashed = np.zeros(B, dtype=np.bool_)
        self.blocked = np.zeros(B, dtype=np.bool_)
        self.tick = np.zeros(B, dtype=np.int64)
        self.activations = np.zeros((B, self.n_sensors))
        self.feeler_wall = np.full(B, -1, dtype=np.int64)
        self.feeler_angle = np.full(B, np.nan)
        self.feeler_distance = np.zeros(B)
        self.sensor_noise = noise
        self.dead_sensors = np.array(dead, dtype=np.int64)
        self.degraded = noise > 0.0 or len(dead) > 0
        self.observations = np.zeros(B, dtype=np.uint64)
        self._all = np.ones(B, dtype=np.bool_)
        self.keys = np.zeros(B, dtype=np.uint64)
        if keys is not None:
            self.seed_sensors(keys)
        elif noise > 0.0:
            raise ValueError("sensor_noise > 0 needs per-car seed keys (keys=BatchRNG.keys)")
        self.reset()

    def seed_sensors(self, keys: np.ndarray) -> None:
        """Set the per-car seed keys of the sensor noise and restart its streams."""
        k = np.asarray(keys, dtype=np.uint64)
        if k.shape != (self.batch_size,):
            raise ValueError(f"keys must have shape ({self.batch_size},), got {k.shape}")
        self.keys = k.copy()
        self.observations[:] = 0

    def _degrade(self, mask: np.ndarray) -> None:
        if self.degraded:
            _degrade_sensors(mask, self.activations, self.keys, self.observations,
                             self.sensor_noise, self.dead_sensors)

    @property
    def sensor_angles(self) -> np.ndarray:
        """(n_sensors,) sensor directions relative to the heading, degrees."""
        p = self._params
        return p[_P_SOFF] + p[_P_SSPACE] * np.arange(self.n_sensors)

    def reset(self, mask: np.ndarray | None = None, pose: np.ndarray | None = None) -> None:
        """Put all (or the masked) cars at the start pose or at given poses.

        Resets their speed to the maximum, laps, crashes, blocked flag and tick counter, and
        recomputes their sensors and feeler.

        Args:
            mask: (B,) bool, which cars to reset; None = all.
            pose: (B, 3) or (3,) poses (x, y, heading degrees); rows of unmasked cars are
                ignored. None = the track's start pose.

        Raises:
            ConfigError: a given pose lies on or within 3 units of a wall.
        """
        B = self.batch_size
        m = np.ones(B, dtype=np.bool_) if mask is None else np.asarray(mask, dtype=np.bool_)
        if m.shape != (B,):
            raise ValueError(f"mask must have shape ({B},), got {m.shape}")
        if pose is None:
            poses = np.broadcast_to(np.asarray(self.track.start, dtype=np.float64), (B, 3))
        else:
            poses = np.broadcast_to(np.asarray(pose, dtype=np.float64), (B, 3))
            if not np.isfinite(poses[m]).all():
                raise ValueError("reset pose must be finite")
            for row in np.unique(poses[m], axis=0):
                check_pose_clear(self._walls, tuple(row), f"reset pose for {self.track.source}")
        self.position[m] = poses[m, :2]
        self.heading[m] = poses[m, 2] % 360.0
        self.speed[m, 0] = self._params[_P_VMAX]
        self.speed[m, 1] = self._params[_P_VMAX] * self._params[_P_YRATIO]
        self.lap_angle[m] = 0.0
        self.laps[m] = 0.0
        self.crashes[m] = 0
        self.crashed[m] = False
        self.blocked[m] = False  # Car.last_can_move starts True: the first block is a crash.
        self.tick[m] = 0
        _sense_masked(m, self._walls, self._params, self.position, self.heading,
                      self.activations, self.feeler_wall, self.feeler_angle,
                      self.feeler_distance)
        self._degrade(m)

    def step(self, actions: np.ndarray) -> None:
        """Advance every car by one tick.

        Args:
            actions: (B, controls) controls in [-0.1, 1.1] (clipped); a (B,) array is
                accepted for controls=1.
        """
        a = np.asarray(actions, dtype=np.float64)
        if a.ndim == 1 and self.controls == 1 and a.shape[0] == self.batch_size:
            a = a.reshape(-1, 1)
        if a.shape != (self.batch_size, self.controls):
            raise ValueError(
                f"actions must have shape ({self.batch_size}, {self.controls}), got {a.shape}"
            )
        if not np.isfinite(a).all():
            raise ValueError("actions must be finite")
        self._kernel(self._walls, self._centre, np.ascontiguousarray(a), self._params,
                     self.position, self.heading, self.speed, self.lap_angle, self.laps,
                     self.crashes, self.crashed, self.blocked, self.tick, self.activations,
                     self.feeler_wall, self.feeler_angle, self.feeler_distance)
        self._degrade(self._all)

    def wall_angle(self, wall_index: np.ndarray) -> np.ndarray:
        """Angle beta (degrees, [0, 180]) between each car's feeler and a given wall.

        The feeler angle depends only on the heading and the wall's direction, so this gives
        beta for "the wall seen at tick k" at tick k+1 (the wall_avoidance modulation).

        Args:
            wall_index: (B,) int wall indices; -1 gives NaN.
        """
        idx = np.ascontiguousarray(wall_index, dtype=np.int64)
        return _wall_angles(np.ascontiguousarray(self.heading, dtype=np.float64), self._walls,
                            idx)

    def info(self, b: int | None = None) -> dict[str, Any]:
        """The state as a dict (copies): of car b, or batched arrays when b is None.

        Unlike the ``feeler_angle`` array (NaN while no wall is within the feeler's
        length), ``info["feeler_angle"]`` is :data:`NO_WALL_ANGLE` (-1) then: infos are
        compared with ``==`` (gymnasium's determinism check) and NaN != NaN.
        """
        sel: Any = slice(None) if b is None else b
        out = {
            "position": self.position[sel].copy(),
            "heading": self.heading[sel].copy(),
            "speed": self.speed[sel].copy(),
            "laps": self.laps[sel].copy(),
            "crashes": self.crashes[sel].copy(),
            "crashed": self.crashed[sel].copy(),
            "blocked": self.blocked[sel].copy(),
            "tick": self.tick[sel].copy(),
            "feeler_wall": self.feeler_wall[sel].copy(),
            "feeler_angle": np.where(self.feeler_wall[sel] >= 0, self.feeler_angle[sel],
                                     NO_WALL_ANGLE),
            "feeler_distance": self.feeler_distance[sel].copy(),
        }
        if b is not None:  # plain Python scalars for the single-car view
            out = {k: (v.item() if np.ndim(v) == 0 else v) for k, v in out.items()}
        return out


def _physics_from_cfg(env_cfg: Any) -> dict[str, Any]:
    out = {k: env_cfg[k] for k in SIM_KEYS if k in env_cfg}
    if "dead_sensors" in out:
        out["dead_sensors"] = list(out["dead_sensors"])
    return out


def make_car_sim(env_cfg: Any, batch_size: int, keys: np.ndarray | None = None) -> CarTrackSim:
    """Build a :class:`CarTrackSim` from a (validated) ``env`` config node or mapping.

    ``keys``: the (B,) per-car seed keys (``BatchRNG.keys``) for ``sensor_noise``.
    """
    track = load_track(str(env_cfg["track"]))
    controls = int(env_cfg["controls"]) if "controls" in env_cfg else 1
    parallel = env_cfg["parallel"] if "parallel" in env_cfg else "auto"
    return CarTrackSim(track, batch_size, controls, parallel, keys=keys,
                       **_physics_from_cfg(env_cfg))


def _random_keys(generator: np.random.Generator, n: int) -> np.ndarray:
    """n uint64 sensor-noise keys from a gymnasium env's generator."""
    return generator.integers(0, np.iinfo(np.uint64).max, size=n, dtype=np.uint64,
                              endpoint=True)


def _resolve_track(track: str | Track) -> Track:
    return track if isinstance(track, Track) else load_track(track)


# --------------------------------------------------------------------------- gymnasium views


class CarTrackEnv(gym.Env):
    """``hebbrun/CarTrack-v0``: one car (the B=1 view of :class:`CarTrackSim`).

    Args:
        track: built-in name, map path, or a :class:`Track`.
        controls: 1 (steering) or 2 (steering + acceleration).
        render_mode: None or "rgb_array".
        max_ticks: truncate the episode after this many ticks (0 = never).
        terminate_on_crash: end the episode at the first crash.
        **physics: physics overrides (see :class:`CarTrackSim`).

    ``reset(options={"pose": (x, y, heading_deg)})`` starts from a given pose. The
    observation, action and info are described in the module docstring; info holds
    position, heading, speed, laps, crashes, crashed, blocked, tick and the feeler.
    With ``sensor_noise`` the noise stream is keyed by ``reset(seed=...)`` (a fresh
    random key when the env was never seeded).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(self, track: str | Track = "cross", controls: int = 1,
                 render_mode: str | None = None, max_ticks: int = _DEFAULTS.max_ticks,
                 terminate_on_crash: bool = False, **physics: Any):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']}")
        self.sim = CarTrackSim(_resolve_track(track), 1, controls,
                               keys=np.zeros(1, dtype=np.uint64), **physics)
        self._sensors_seeded = False
        self.track = self.sim.track
        self.render_mode = render_mode
        self.max_ticks = int(max_ticks)
        self.terminate_on_crash = bool(terminate_on_crash)
        self.observation_space = spaces.Box(0.0, 1.0, (self.sim.n_sensors,), dtype=np.float64)
        self.action_space = spaces.Box(ACTION_LOW, ACTION_HIGH, (self.sim.controls,),
                                       dtype=np.float32)
        self._action = np.zeros((1, self.sim.controls))

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Reset to the track's start pose, or to ``options["pose"]`` (x, y, heading)."""
        super().reset(seed=seed)
        if seed is not None or not self._sensors_seeded:
            self.sim.seed_sensors(_random_keys(self.np_random, 1))
            self._sensors_seeded = True
        pose = None if not options or options.get("pose") is None else options["pose"]
        self.sim.reset(pose=None if pose is None else np.asarray(pose, dtype=np.float64))
        return self.sim.activations[0].copy(), self.sim.info(0)

    def step(self, action: Any):
        """Advance one tick; reward = lap progress of this tick."""
        self._action[0] = np.asarray(action, dtype=np.float64).reshape(self.sim.controls)
        laps_before = self.sim.laps[0]
        self.sim.step(self._action)
        reward = float(self.sim.laps[0] - laps_before)
        terminated = bool(self.terminate_on_crash and self.sim.crashed[0])
        truncated = bool(self.max_ticks > 0 and self.sim.tick[0] >= self.max_ticks)
        return self.sim.activations[0].copy(), reward, terminated, truncated, self.sim.info(0)

    def render(self):
        """An RGB frame (H, W, 3) uint8 of the track, the car and its sensor rays."""
        if self.render_mode != "rgb_array":
            return None
        from hebbrun.envs.render import render_frame

        return render_frame(
            self.track, self.sim.position[0], float(self.sim.heading[0]),
            activations=self.sim.activations[0], sensor_angles=self.sim.sensor_angles,
            sensor_length=float(self.sim.physics["sensor_length"]),
        )


class CarTrackVectorEnv(VectorEnv):
    """B cars on one track as a gymnasium ``VectorEnv`` over one batched :class:`CarTrackSim`.

    Autoreset follows gymnasium's default NEXT_STEP mode: the step after a car's episode
    ended resets that car (its action is ignored, reward 0) and returns its first
    observation.

    Args:
        num_envs: number of cars B.
        track, controls, max_ticks, terminate_on_crash, **physics: as :class:`CarTrackEnv`.
    """

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int, track: str | Track = "cross", controls: int = 1,
                 max_ticks: int = _DEFAULTS.max_ticks, terminate_on_crash: bool = False,
                 **physics: Any):
        self.sim = CarTrackSim(_resolve_track(track), num_envs, controls,
                               keys=np.zeros(num_envs, dtype=np.uint64), **physics)
        self._sensors_seeded = False
        self.track = self.sim.track
        self.num_envs = int(num_envs)
        self.max_ticks = int(max_ticks)
        self.terminate_on_crash = bool(terminate_on_crash)
        self.render_mode = None
        self.single_observation_space = spaces.Box(0.0, 1.0, (self.sim.n_sensors,),
                                                   dtype=np.float64)
        self.single_action_space = spaces.Box(ACTION_LOW, ACTION_HIGH, (self.sim.controls,),
                                              dtype=np.float32)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._needs_reset = np.zeros(self.num_envs, dtype=np.bool_)

    def reset(self, *, seed: int | list[int] | None = None,
              options: dict[str, Any] | None = None):
        """Reset all cars (``options["pose"]``: (3,) or (B, 3) poses; ``options["mask"]``)."""
        if seed is not None:
            self._np_random, self._np_random_seed = seeding.np_random(
                seed if isinstance(seed, int) else seed[0])
        if seed is not None or not self._sensors_seeded:
            self.sim.seed_sensors(_random_keys(self.np_random, self.num_envs))
            self._sensors_seeded = True
        options = options or {}
        mask = options.get("mask")
        self.sim.reset(mask=mask, pose=options.get("pose"))
        self._needs_reset[:] = False if mask is None else self._needs_reset & ~np.asarray(mask)
        return self.sim.activations.copy(), self.sim.info()

    def step(self, actions: Any):
        """Advance every car one tick (NEXT_STEP autoreset for finished cars)."""
        laps_before = self.sim.laps.copy()
        self.sim.step(np.asarray(actions, dtype=np.float64).reshape(self.num_envs, -1))
        rewards = self.sim.laps - laps_before
        if self._needs_reset.any():
            self.sim.reset(mask=self._needs_reset)
            rewards[self._needs_reset] = 0.0
        terminated = (self.sim.crashed & self.terminate_on_crash) & ~self._needs_reset
        truncated = ((self.sim.tick >= self.max_ticks) if self.max_ticks > 0
                     else np.zeros(self.num_envs, dtype=np.bool_)) & ~self._needs_reset
        self._needs_reset = terminated | truncated
        return (self.sim.activations.copy(), rewards, terminated, truncated, self.sim.info())
