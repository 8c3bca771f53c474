# hebbrun: compose env x agent x modulation x protocol; an experiment preset overrides them
# and may declare several arms. See README.md and ../shared/DESIGN.md.
defaults:
  - _self_
  - env: car_track
  - agent: raahn
  - modulation: wall_avoidance
  - protocol: laps
  - runner: default
  - experiment: null

# Name of the results folder: results/<experiment_name>/<run id>/
experiment_name: ${protocol.name}
# Root seed: spawns one independent stream per (arm, repeat) (numpy SeedSequence)
seed: 0
# Repeats (independent seeds) per arm
repeats: 10
# Arms compared by the experiment: name -> {agent, modulation, env overrides}. Empty: one arm
# from the top-level agent/modulation/env, named after the agent.
arms: {}

hydra:
  job:
    chdir: false
  run:
    dir: ${runner.results_dir}/.hydra/${now:%Y-%m-%d_%H-%M-%S-%f}
  sweep:
    dir: ${runner.results_dir}/.hydra/multirun_${now:%Y-%m-%d_%H-%M-%S-%f}
    subdir: ${hydra.job.num}
