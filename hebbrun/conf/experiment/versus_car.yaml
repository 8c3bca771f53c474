# @package _global_
# Hebbian learning vs PPO on the car (docs/versus.md): crash_count on the
# original map, 5 repeats each. Every agent learns online during the protocol's ticks: the
# Hebbian agents from their modulation, PPO (one SB3 model per seed, steering only like
# hebbian/raahn) from the protocol's reward, eq. 5-1 of the state after each move, minus 100
# per crash and 7 per blocked tick (a blocked tick then earns about 0: with controls=1 the
# speed term stays; tuned on `cross`, docs/versus.md; the Hebbian agents ignore the reward).
# The laps arm at the same tick budget is the preset versus_car_laps; versus_generalise
# drives the agents saved here on other tracks.
defaults:
  - /agent@arms.hebbian.agent: hebbian
  - /modulation@arms.hebbian.modulation: wall_avoidance
  - /agent@arms.raahn.agent: raahn
  - /modulation@arms.raahn.modulation: wall_avoidance
  - /agent@arms.global_reward.agent: global_reward
  - /modulation@arms.global_reward.modulation: global_reward
  - /agent@arms.ppo.agent: ppo_car
  - /modulation@arms.ppo.modulation: none
  - override /protocol: crash_count

experiment_name: versus_car
env:
  track: raahn
repeats: 5
protocol:
  record_repeats: 0
  crash_penalty: 100
  blocked_penalty: 7
arms:
  global_reward:
    env: {controls: 2}
