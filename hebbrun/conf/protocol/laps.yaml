# Fresh agent per run, learning on for `ticks` ticks; laps and crashes per run (MSc 2-2-4)
# Every key, its meaning and its default: the schema in the module above (LapsConfig);
# this file only selects it.
defaults:
  - laps_schema
  - _self_
name: laps
