# The RAAHN car track (hebbrun/envs/car_track/: config.py has the schema). Defaults reproduce
# the thesis/RAAHN simulation. Units; y grows downwards; angles in degrees.
# Every key, its meaning and its default: the schema in that config.py (CarTrackConfig);
# this file only selects it.
defaults:
  - car_track_schema
  - _self_
name: car_track
