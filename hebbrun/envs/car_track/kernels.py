"""The car track's numba kernels: one tick of B cars (move, crash, laps, sensors, feeler) and
the sensor degradation, on the plain arrays of :class:`~hebbrun.envs.car_track.sim.CarTrackSim`.

The physics of one tick is described in :mod:`hebbrun.envs.car_track` (MSc appendix:
``Car.py``, ``rangefinder.py``, ``lines.py``, ``CarEnv.step``, ``Performance.normlaps``).
"""

from __future__ import annotations

import math
import os

import numba
import numpy as np

from hebbrun.core.rng import box_muller_kernel, uniform01_scalar
from hebbrun.envs.geometry import feeler_wall_angle, segment_hit_t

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

#: Counter region of the sensor noise draws: counter 2**62 + 2k (and + 1) for a car's k-th
#: observation, with the car's seed key. The learners' lockstep counters start at 0 and
#: their per-episode draws live at 2**63 + ... (hebbrun.agents.networks.event_counter), so
#: the noise never reuses a number the learners draw, and depends only on the car's own
#: history (seed key, how many observations it has made).
SENSOR_NOISE_STREAM = np.uint64(1 << 62)
#: Layout of the float64 parameter vector handed to the kernels (CarTrackSim builds it).
P_TURN, P_ACC, P_VMIN, P_VMAX, P_YRATIO, P_SLEN, P_SOFF, P_SSPACE, P_FLEN, P_RESET = (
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
    slen = p[P_SLEN]
    flen = p[P_FLEN]
    reach = max(slen, flen)
    # Ray directions (unit vectors scaled by the ray length).
    dirs = np.empty((n_sensors + 1, 2))
    for i in range(n_sensors):
        a = math.radians(h + p[P_SOFF] + p[P_SSPACE] * i)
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
    turn = p[P_TURN]
    acc = p[P_ACC]
    u_theta = min(max(actions[b, 0], -0.1), 1.1)
    u_speed = 0.5
    if actions.shape[1] > 1:
        u_speed = min(max(actions[b, 1], -0.1), 1.1)
    h = heading[b] + 2.0 * turn * u_theta - turn
    h = h % 360.0
    heading[b] = h
    sx = speed[b, 0] + 2.0 * acc * u_speed - acc
    sx = min(max(sx, p[P_VMIN]), p[P_VMAX])
    sy = p[P_YRATIO] * sx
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
        if p[P_RESET] > 0.0:
            sx = p[P_VMIN]
            sy = p[P_YRATIO] * sx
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
def step_serial(walls, centre, actions, p, position, heading, speed, lap_angle, laps,
                 crashes, crashed, blocked, tick, activations, feeler_wall, feeler_angle,
                 feeler_distance):
    for b in range(position.shape[0]):
        _step_car(b, walls, centre, actions, p, position, heading, speed, lap_angle, laps,
                  crashes, crashed, blocked, tick, activations, feeler_wall, feeler_angle,
                  feeler_distance)


@numba.njit(cache=True, parallel=True)
def step_parallel(walls, centre, actions, p, position, heading, speed, lap_angle, laps,
                   crashes, crashed, blocked, tick, activations, feeler_wall, feeler_angle,
                   feeler_distance):
    for b in numba.prange(position.shape[0]):
        _step_car(b, walls, centre, actions, p, position, heading, speed, lap_angle, laps,
                  crashes, crashed, blocked, tick, activations, feeler_wall, feeler_angle,
                  feeler_distance)


@numba.njit(cache=True)
def sense_masked(mask, walls, p, position, heading, activations, feeler_wall, feeler_angle,
                  feeler_distance):
    for b in range(position.shape[0]):
        if mask[b]:
            _sense_car(b, walls, p, position, heading, activations, feeler_wall,
                       feeler_angle, feeler_distance)


@numba.njit(cache=True)
def degrade_sensors(mask, activations, keys, observations, noise_sd, dead):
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
