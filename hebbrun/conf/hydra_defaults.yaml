# @package _global_
# hebbrun's default Hydra plugins. The multirun sweeper composes each point on its own, so a
# point that cannot be composed fails alone (hydra_plugins/hebbrun_sweeper); basic and
# optuna also work (hydra/sweeper=...). Kept out of config.yaml so that an experiment
# preset's `override /hydra/sweeper: ...` wins over it.
defaults:
  - override /hydra/sweeper: hebbrun
