# @package _global_
# MSc 5-2, Figs. 5-2 and 5-3: episodes until 10,000 crash-free ticks, 5 runs per algorithm.
# Published: final laps 9.64 (Hebbian / novelty-RAAHN threshold), global reward 9.73.
defaults:
  - /agent@arms.hebbian.agent: hebbian
  - /modulation@arms.hebbian.modulation: wall_avoidance
  - /agent@arms.raahn.agent: raahn
  - /modulation@arms.raahn.modulation: wall_avoidance
  - /agent@arms.global_reward.agent: global_reward
  - /modulation@arms.global_reward.modulation: global_reward
  - override /protocol: crash_count

experiment_name: crash_count
# the original RAAHN map, where the published numbers were measured (env.track=cross: the look-alike)
env:
  track: raahn
repeats: 5
arms:
  global_reward:
    env: {controls: 2}
