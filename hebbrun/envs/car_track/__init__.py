"""The RAAHN car track: a batched simulation core and its gymnasium views.

The package: :mod:`~hebbrun.envs.car_track.config` (the schema ``conf/env/car_track.yaml``
selects), :mod:`~hebbrun.envs.car_track.declaration` (what the env declares to protocols and
learners), :mod:`~hebbrun.envs.car_track.kernels` (the numba
kernels of one tick), :mod:`~hebbrun.envs.car_track.sim` (:class:`CarTrackSim`, B cars in
lockstep) and :mod:`~hebbrun.envs.car_track.gym` (:class:`CarTrackEnv`, one car, and
:class:`CarTrackVectorEnv`, the native vector env).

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

Sensor degradation (off by default, usable with every protocol):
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
   to its minimum (see the discrepancy notes below).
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

## Discrepancies between thesis text, thesis code and the design (we follow the design/code)

- Eq. 4-1 writes speed_y = 4/3 * s_x and the text an increment of 1.16*u_a - 0.08; the code
  (and the design) use speed_y = (12/15) * speed_x = 0.8 * speed_x and 0.16*u_a - 0.08.
- Thesis 2-2-1 says an output of 1 turns by -2 degrees "to the right"; the code adds
  +4u - 2, i.e. +2 degrees for u = 1, which in y-down coordinates is clockwise = right.
- Crash speed reset: the code (``Car.update``) sets the reported ``speed`` tuple to its
  minimum on *every* blocked tick but leaves ``speed_x`` (which drives the next tick)
  untouched, so it only affects the reward of that tick. The design says a crash sets
  speed_x to its minimum, which we implement (``crash_resets_speed``, controls=2 only).
- Intersection uses the parametric form instead of slopes (see
  :mod:`hebbrun.envs.geometry`); collinear overlaps count as hits in both.
- The heading is kept in [0, 360) (the code lets it grow unbounded; cos/sin agree).
- ``CarEnv.reset`` in the code re-creates the car but neither clears the lap counter nor
  re-binds ``Performance`` to the new car (laps stop counting after a reset there); our
  ``reset`` clears laps, crashes and ticks of the reset cars, and protocols that want
  totals across episodes add them up themselves.
"""

from hebbrun.envs.car_track.config import (
    ACTION_HIGH,
    ACTION_LOW,
    CarTrackConfig,
    car_track_config,
    check_dead_sensors,
)
from hebbrun.envs.car_track.declaration import car_track_declaration
from hebbrun.envs.car_track.gym import CarTrackEnv, CarTrackVectorEnv
from hebbrun.envs.car_track.kernels import PARALLEL_MIN_BATCH, SENSOR_NOISE_STREAM
from hebbrun.envs.car_track.sim import NO_WALL_ANGLE, CarTrackSim, make_car_sim

__all__ = [
    "ACTION_HIGH", "ACTION_LOW", "NO_WALL_ANGLE", "PARALLEL_MIN_BATCH", "SENSOR_NOISE_STREAM",
    "CarTrackConfig", "CarTrackEnv", "CarTrackSim", "CarTrackVectorEnv", "car_track_config",
    "car_track_declaration", "check_dead_sensors", "make_car_sim",
]
