# The plugin modulation of tests/plugins/speed_change.py (loaded with HEBBRUN_PLUGINS)
defaults:
  - speed_change_schema
  - _self_
name: speed_change
