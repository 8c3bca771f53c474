# The RAAHN car track (hebbrun/envs/car_track.py; DESIGN.md section 2). Defaults reproduce
# the thesis/RAAHN simulation. Units; y grows downwards; angles in degrees.
# Every key, its meaning and its default: the schema in the module above (CarTrackConfig);
# this file only selects it.
defaults:
  - car_track_schema
  - _self_
name: car_track
