# @package _global_
# MSc 5-1, Fig. 5-1: the global-reward agent (steering + acceleration) over 15 episodes of
# 1,200 ticks; the mean particular reward per episode converges to about 6.9 (optimum 7.063).
defaults:
  - /agent@arms.global_reward.agent: global_reward
  - /modulation@arms.global_reward.modulation: global_reward
  - override /protocol: convergence

experiment_name: convergence
# the original RAAHN map, where the published numbers were measured (env.track=cross: the look-alike)
env:
  track: raahn
repeats: 5
arms:
  global_reward:
    env: {controls: 2}
