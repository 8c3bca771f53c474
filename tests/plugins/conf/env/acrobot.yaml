# The plugin env of tests/plugins/acrobot.py (loaded with HEBBRUN_PLUGINS=plugins.acrobot):
# gymnasium's Acrobot-v1. Every key and its default: the schema in that file (AcrobotConfig).
defaults:
  - acrobot_schema
  - _self_
name: acrobot
