# @package _global_
# The laps arm of versus_car (docs/versus.md): the same arms, each learning for the tick
# budget crash_count allows a repeat at most (max_episodes x success_ticks = 50 x 10,000 =
# 500,000 ticks) in one laps run without a stopping rule or a reset, a row of episodes.csv
# per 10,000 ticks (laps per 10,000 ticks along the run: a learning curve). PPO and SAC learn
# from the laps protocol's reward: lap progress (1,000 per lap, about 1 per tick at full speed)
# minus 10 per crash and 1 per blocked tick (tuned on `cross`, docs/versus.md).
# Like for like (the reward only): global_reward (controls 2), global_reward_steering
# (agent raahn with the global-reward modulation, controls 1), ppo (agent=ppo_car_tuned),
# ppo_linear (agent=ppo_car_linear), sac (agent=sac_car_tuned_small): the RL arms with the best
# settings of the studies tune_ppo_car / tune_sac_car, which searched with crash_count's
# reward, not this protocol's. SAC's is the first study's best (64-64 networks, a gradient
# step every 2 ticks), not the finished study's (agent=sac_car_tuned, versus_car's): at
# 500,000 ticks per run that one would cost about 32 CPU-hours for 20 runs (87 seed-ticks per
# CPU-second in versus_car, docs/versus.md), and on the original map it did not beat the first
# study's best in versus_car (60 runs each, docs/versus.md). Privileged information (the
# suffix _feeler): hebbian_feeler and raahn_feeler learn from wall avoidance (MSc eq. 2-13),
# which reads the feeler.
defaults:
  - /agent@arms.hebbian_feeler.agent: hebbian
  - /modulation@arms.hebbian_feeler.modulation: wall_avoidance
  - /agent@arms.raahn_feeler.agent: raahn
  - /modulation@arms.raahn_feeler.modulation: wall_avoidance
  - /agent@arms.global_reward.agent: global_reward
  - /modulation@arms.global_reward.modulation: global_reward
  - /agent@arms.global_reward_steering.agent: raahn
  - /modulation@arms.global_reward_steering.modulation: global_reward
  - /agent@arms.ppo.agent: ppo_car_tuned
  - /modulation@arms.ppo.modulation: none
  - /agent@arms.ppo_linear.agent: ppo_car_linear
  - /modulation@arms.ppo_linear.modulation: none
  - /agent@arms.sac.agent: sac_car_tuned_small
  - /modulation@arms.sac.modulation: none
  - override /protocol: laps

experiment_name: versus_car_laps
env:
  track: raahn
repeats: 20
protocol:
  ticks: 500000
  segment_ticks: 10000
  record_repeats: 0
  crash_penalty: 10
  blocked_penalty: 1
  # frozen-policy evaluation every 25,000 learning ticks (20 checkpoints in the 500,000-tick
  # budget; every 2,500 would drive 4x the learning ticks frozen): each seed's current policy
  # with learning and exploration noise off, 10,000 ticks on a separate simulator
  eval_every: 25000
arms:
  global_reward:
    env: {controls: 2}
  global_reward_steering:
    env: {controls: 1}
