# How to run (hebbrun.experiment.RunnerConfig documents every key and holds the defaults)
defaults:
  - default_schema
  - _self_
