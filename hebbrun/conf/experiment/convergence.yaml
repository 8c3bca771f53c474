# @package _global_
# MSc 5-1, Fig. 5-1: the global-reward agent (steering + acceleration) over 15 episodes of
# 1,200 ticks; the mean particular reward per episode converges to about 6.9 (optimum 7.063).
# One run's outcome is bimodal (crash-free final episodes converge to ~6.98, a third of the
# runs spend part of the last episode pinned against a wall), so 5 runs are a noisy mean:
# 30 runs take seconds. steering_only: the same modulation for raahn's single steering output
# at constant top speed (controls 1), as the thesis code's printed CarMazeEnv builds it.
defaults:
  - /agent@arms.global_reward.agent: global_reward
  - /modulation@arms.global_reward.modulation: global_reward
  - /agent@arms.steering_only.agent: raahn
  - /modulation@arms.steering_only.modulation: global_reward
  - override /protocol: convergence

experiment_name: convergence
# the original RAAHN map, where the published numbers were measured (env.track=cross: the look-alike)
env:
  track: raahn
repeats: 30
arms:
  global_reward:
    env: {controls: 2}
  steering_only:
    env: {controls: 1}
