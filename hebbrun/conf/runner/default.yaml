# How to run (hebbrun.engine.experiment.RunnerConfig documents every key and holds the defaults)
defaults:
  - default_schema
  - _self_
