# hebbrun: compose env x agent x modulation x protocol; an experiment preset overrides them
# and may declare several arms. The top-level keys (experiment_name, seed, repeats, arms)
# and their defaults are the schema hebbrun.engine.experiment.TopLevelConfig (hebbrun_schema).
# See README.md and docs/model.md.
defaults:
  - hebbrun_schema
  - _self_
  - env: car_track
  - agent: raahn
  - modulation: wall_avoidance
  - protocol: laps
  - runner: default
  # the sweeper (hydra_plugins/hebbrun_sweeper), in a nested config so that an experiment
  # preset can still choose another one (hydra/sweeper: optuna)
  - hydra_defaults
  - experiment: null
  - override hydra/job_logging: hebbrun

hydra:
  job:
    chdir: false
  # A single run writes nothing outside its run folder: no Hydra output folder, no Hydra
  # log file (the run folder has config.yaml and run.log), so bad input creates nothing.
  output_subdir: null
  run:
    dir: .
  sweep:
    dir: ${runner.results_dir}/.hydra/multirun_${now:%Y-%m-%d_%H-%M-%S-%f}
    subdir: ${hydra.job.num}
  callbacks:
    sweep_summary:
      _target_: hebbrun.engine.multirun.SweepSummary
