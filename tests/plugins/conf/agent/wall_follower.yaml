# The plugin agent of tests/plugins/wall_follower.py (loaded with HEBBRUN_PLUGINS)
defaults:
  - wall_follower_schema
  - _self_
name: wall_follower
