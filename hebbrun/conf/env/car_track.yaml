# The RAAHN car track (hebbrun/envs/car_track.py; DESIGN.md section 2). Defaults reproduce
# the thesis/RAAHN simulation. Units; y grows downwards; angles in degrees.
name: car_track
# Built-in track (raahn = the original RAAHN map, cross, oval, clover) or a path to a
# RAAHN .xml or plain .yaml/.json map
# (relative paths resolve against the directory hebbrun was started in)
track: cross
# 1 = steering only (speed stays at its maximum); 2 = steering + acceleration
controls: 1
# Gymnasium views only: truncate an episode after this many ticks (0 = never)
max_ticks: 10000
# Gymnasium views only: end the episode at the first crash
terminate_on_crash: false
# Number of rangefinders
n_sensors: 11
# Rangefinder length (activation = (length - distance) / length)
sensor_length: 350.0
# Direction of rangefinder 0 relative to the heading (-90 = left)
sensor_offset: -90.0
# Angle between neighbouring rangefinders
sensor_spacing: 18.0
# Length of the modulation feeler (ray along the heading)
feeler_length: 400.0
# Largest heading change per tick: heading += 2*max_turn*u - max_turn
max_turn: 2.0
# Largest speed_x change per tick: speed_x += 2*acceleration*u - acceleration
acceleration: 0.08
# Bounds of speed_x (speed_y = speed_y_ratio * speed_x)
min_speed: 10.0
max_speed: 15.0
speed_y_ratio: 0.8
# controls=2: a crash sets speed_x to min_speed
crash_resets_speed: true
# Batched simulation on both cores: auto (from 16 cars on), true, or false (one core; use
# it when worker processes already occupy the cores)
parallel: auto
