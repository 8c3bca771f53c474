# @package _global_
# MSc 2-2-4 after Bowren et al.: 200 runs x 10,000 ticks, learning on.
# Published: Hebbian 9.2 laps, novelty-RAAHN 8.8 laps (mean over runs).
defaults:
  - /agent@arms.hebbian.agent: hebbian
  - /modulation@arms.hebbian.modulation: wall_avoidance
  - /agent@arms.raahn.agent: raahn
  - /modulation@arms.raahn.modulation: wall_avoidance
  - override /protocol: laps

experiment_name: laps_original
# the original RAAHN map, where the published numbers were measured (env.track=cross: the look-alike)
env:
  track: raahn
repeats: 200
