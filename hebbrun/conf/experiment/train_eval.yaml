# @package _global_
# MSc 2-2-4: 12,000 training ticks, car reset, 10,000 evaluation ticks with learning off; 10 runs.
# Published: Hebbian 9.86 laps, novelty-RAAHN 9.91 (range 9.81-10.04) in the evaluation phase.
defaults:
  - /agent@arms.hebbian.agent: hebbian
  - /modulation@arms.hebbian.modulation: wall_avoidance
  - /agent@arms.raahn.agent: raahn
  - /modulation@arms.raahn.modulation: wall_avoidance
  - override /protocol: train_eval

experiment_name: train_eval
# the original RAAHN map, where the published numbers were measured (env.track=cross: the look-alike)
env:
  track: raahn
repeats: 10
