# Wall-avoidance modulation of novelty-RAAHN (MSc thesis, sec. 2-2-3, eqs. 2-13, 2-14; hebbrun/modulation/wall_avoidance.py)
# Every key, its meaning and its default: the schema in the module above (WallAvoidanceConfig);
# this file only selects it.
defaults:
  - wall_avoidance_schema
  - _self_
name: wall_avoidance
