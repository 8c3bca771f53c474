# @package _global_
# The laps arm of versus_car (docs/versus.md): the same four agents, each learning for the
# tick budget crash_count allows a repeat at most (max_episodes x success_ticks = 50 x 10,000
# = 500,000 ticks) in one laps run without a stopping rule or a reset, a row of episodes.csv
# per 10,000 ticks (laps per 10,000 ticks along the run: a learning curve). PPO learns from
# the laps protocol's reward: lap progress (1,000 per lap, about 1 per tick at full speed)
# minus 10 per crash and 1 per blocked tick (tuned on `cross`, docs/versus.md).
defaults:
  - /agent@arms.hebbian.agent: hebbian
  - /modulation@arms.hebbian.modulation: wall_avoidance
  - /agent@arms.raahn.agent: raahn
  - /modulation@arms.raahn.modulation: wall_avoidance
  - /agent@arms.global_reward.agent: global_reward
  - /modulation@arms.global_reward.modulation: global_reward
  - /agent@arms.ppo.agent: ppo_car
  - /modulation@arms.ppo.modulation: none
  - override /protocol: laps

experiment_name: versus_car_laps
env:
  track: raahn
repeats: 5
protocol:
  ticks: 500000
  segment_ticks: 10000
  record_repeats: 0
  crash_penalty: 10
  blocked_penalty: 1
arms:
  global_reward:
    env: {controls: 2}
